#include "server/archive/listing_sql.hpp"

namespace amsim::archive {

namespace {

// The state a listing shows: without a server, a run stored as live was interrupted (as
// run_views overlays it).
std::string stateColumn(bool server_running) {
  return server_running ? "state" : "(CASE WHEN state IN ('running', 'paused') THEN 'interrupted' ELSE state END)";
}

// A field of the stored brief; runs archived before schema version 3 have none, and their
// description holds the same fields.
std::string briefField(const char* name) {
  return std::string("json_extract(CASE WHEN brief <> '' THEN brief ELSE describe END, '$.") + name + "')";
}

}  // namespace

void ListingSql::bind(SQLite::Statement& statement) const {
  int index = 1;
  for (const auto& p : parameters) {
    if (const double* number = std::get_if<double>(&p)) statement.bind(index++, *number);
    else statement.bind(index++, std::get<std::string>(p));
  }
}

ListingSql listingWhere(const engine::SessionFilter& filter, const std::optional<engine::ListPosition>& after,
                        bool newest_first, const std::string& excluded_ids, bool server_running) {
  ListingSql sql;
  sql.where = " WHERE id NOT IN (SELECT value FROM json_each(?))";
  sql.parameters.emplace_back(excluded_ids);
  if (!filter.states.empty()) {
    sql.where += " AND " + stateColumn(server_running) + " IN (";
    for (std::size_t i = 0; i < filter.states.size(); ++i) {
      sql.where += i ? ", ?" : "?";
      sql.parameters.emplace_back(filter.states[i]);
    }
    sql.where += ")";
  }
  if (!filter.controller.empty()) {
    sql.where += " AND " + briefField("controller") + " = ?";
    sql.parameters.emplace_back(filter.controller);
  }
  if (!filter.scenario.empty()) {
    sql.where += " AND " + briefField("scenario_name") + " = ?";
    sql.parameters.emplace_back(filter.scenario);
  }
  if (!filter.text.empty()) {
    // instr, not LIKE: the text needs no escaping of % and _.
    sql.where += " AND (instr(lower(id), ?) > 0 OR instr(lower(COALESCE(" + briefField("scenario_name") + ", '')), ?) > 0)";
    sql.parameters.emplace_back(filter.text);
    sql.parameters.emplace_back(filter.text);
  }
  if (after) {
    const char* beyond = newest_first ? "<" : ">";
    sql.where += std::string(" AND (created_at ") + beyond + " ? OR (created_at = ? AND id " + beyond + " ?))";
    sql.parameters.emplace_back(after->created_at);
    sql.parameters.emplace_back(after->created_at);
    sql.parameters.emplace_back(after->id);
  }
  return sql;
}

std::string listingOrder(bool newest_first) {
  return newest_first ? " ORDER BY created_at DESC, id DESC" : " ORDER BY created_at ASC, id ASC";
}

}  // namespace amsim::archive
