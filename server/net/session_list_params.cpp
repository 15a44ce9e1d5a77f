#include "server/net/session_list_params.hpp"

#include "server/io/comma_list.hpp"
#include "server/net/api_error.hpp"

#include <algorithm>
#include <iterator>
#include <set>

namespace amsim::net {

namespace {

HttpError badParameter(const std::string& name, const std::string& message) {
  return HttpError(400, "invalid_query", name + " " + message, "query." + name);
}

// A whole non-negative decimal integer no larger than `max` (no sign, no spaces).
std::size_t countParameter(const std::string& name, const std::string& text, std::size_t min, std::size_t max) {
  const std::string range = "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
  if (text.empty() || text.size() > 12 || !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
    throw badParameter(name, "must be " + range + ", got '" + text + "'");
  const std::size_t value = std::stoull(text);
  if (value < min || value > max) throw badParameter(name, "must be " + range + ", got " + text);
  return value;
}

std::string nonEmpty(const std::string& name, const std::string& text) {
  if (text.empty()) throw badParameter(name, "must not be empty (leave it out to list every " + name + ")");
  return text;
}

std::vector<std::string> stateList(const std::string& text) {
  std::vector<std::string> states;
  for (const std::string_view item : io::splitCommaList(text)) {
    const std::string state(item);
    if (std::find(std::begin(engine::kListedStates), std::end(engine::kListedStates), state) ==
        std::end(engine::kListedStates)) {
      std::string known;
      for (const char* s : engine::kListedStates) known += (known.empty() ? "" : ", ") + std::string(s);
      throw badParameter("state", "must be one or a comma list of " + known + "; got '" + state + "'");
    }
    states.push_back(state);
  }
  return states;
}

}  // namespace

engine::SessionListQuery parseSessionListParams(const std::map<std::string, std::string>& query) {
  static const std::set<std::string> known = {"limit", "cursor", "offset", "order", "state",
                                              "controller", "scenario", "archived", "q"};
  for (const auto& [name, value] : query)
    if (name != "token" && !known.count(name))
      throw HttpError(400, "unknown_query",
                      "unknown query parameter '" + name +
                          "' (GET /api/sessions takes limit, cursor, offset, order, state, controller, scenario, archived, q)",
                      "query." + name);
  const auto given = [&](const char* name) -> const std::string* {
    auto it = query.find(name);
    return it == query.end() ? nullptr : &it->second;
  };

  engine::SessionListQuery q;
  if (auto* v = given("limit")) q.limit = countParameter("limit", *v, 1, kMaxListLimit);
  if (auto* v = given("offset")) q.offset = countParameter("offset", *v, 0, 1'000'000'000);
  if (auto* v = given("cursor")) {
    q.after = engine::decodeCursor(*v);
    if (!q.after) throw badParameter("cursor", "is not a cursor of this server (use next_cursor of the previous page)");
  }
  // Pages are newest first unless asked otherwise; the unpaged listing keeps its order.
  q.newest_first = q.limit.has_value() || q.after.has_value();
  if (auto* v = given("order")) {
    if (*v != "newest" && *v != "oldest") throw badParameter("order", "must be newest or oldest, got '" + *v + "'");
    q.newest_first = *v == "newest";
  }
  if (auto* v = given("state")) q.filter.states = stateList(*v);
  if (auto* v = given("controller")) q.filter.controller = nonEmpty("controller", *v);
  if (auto* v = given("scenario")) q.filter.scenario = nonEmpty("scenario", *v);
  if (auto* v = given("archived")) {
    if (*v != "true" && *v != "false") throw badParameter("archived", "must be true or false, got '" + *v + "'");
    q.filter.archived = *v == "true";
  }
  if (auto* v = given("q")) q.filter.text = engine::lowerAscii(*v);  // empty: no search, as an empty search box
  return q;
}

}  // namespace amsim::net
