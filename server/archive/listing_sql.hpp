// A listing query (engine/session_list.hpp) as SQL over the runs table: its filter and
// cursor as WHERE terms with their parameters, and its order, so the database reads only
// the rows of one page (runs_by_creation indexes created_at) and counts the rest without
// handing them over.
#pragma once

#include "server/engine/session_list.hpp"

#include <SQLiteCpp/Statement.h>

#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace amsim::archive {

struct ListingSql {
  std::string where;  // " WHERE ..." (always: the excluded ids are a term)
  std::vector<std::variant<double, std::string>> parameters;  // for the ?s of `where`, in order

  // Binds the parameters from index 1.
  void bind(SQLite::Statement& statement) const;
};

// The filter's terms, and the cursor's when `after` is given. `excluded_ids` is a JSON
// array of ids that are left out.
ListingSql listingWhere(const engine::SessionFilter& filter, const std::optional<engine::ListPosition>& after,
                        bool newest_first, const std::string& excluded_ids, bool server_running);

// " ORDER BY created_at ..., id ...".
std::string listingOrder(bool newest_first);

}  // namespace amsim::archive
