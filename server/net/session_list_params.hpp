// The query parameters of GET /api/sessions (limit, cursor, offset, order, state,
// controller, scenario, archived, q) as an engine::SessionListQuery. Each bad parameter is
// a 400 whose path names it ("query.limit").
#pragma once

#include "server/engine/session_list.hpp"

#include <map>
#include <string>

namespace amsim::net {

inline constexpr std::size_t kMaxListLimit = 1000;

// `query`: the decoded parameters of the request target (Target::query). Throws HttpError.
engine::SessionListQuery parseSessionListParams(const std::map<std::string, std::string>& query);

}  // namespace amsim::net
