// A request target (path and query) as the router and the WebSocket upgrades read it: the
// decoded path and query parameters, the path's segments and the query's typed readers.
// Every reader throws HttpError 400 naming the parameter at fault.
#pragma once

#include <map>
#include <set>
#include <string>
#include <vector>

namespace amsim::net {

// The path and decoded query parameters of a request target.
struct Target {
  std::string path;
  std::map<std::string, std::string> query;
};
// Throws HttpError 400 on a malformed target.
Target parseTarget(const std::string& target);

// "/api/sessions/x/" -> {"api", "sessions", "x"}: the non-empty segments.
std::vector<std::string> splitPath(const std::string& path);

// The query parameter `key` as a finite number, or `fallback` when it is absent.
double queryNumber(const Target& t, const std::string& key, double fallback);

// Refuses any query parameter but `known` and "token" (the access check's).
void rejectUnknownQuery(const Target& t, const std::set<std::string>& known);

}  // namespace amsim::net
