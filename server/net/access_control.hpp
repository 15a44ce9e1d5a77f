// Who may use the API and the WebSockets: the token (when the server has one) and the
// browser's Origin (the server's own, or one configured).
#pragma once

#include "server/net/http_types.hpp"
#include "server/net/request_target.hpp"

#include <string>
#include <vector>

namespace amsim::net {

struct AccessConfig {
  std::string token;                         // empty: no token required
  std::vector<std::string> allowed_origins;  // besides the server's own origin
};

// Throws HttpError 401 for a missing or wrong token ('Authorization: Bearer' or ?token=),
// 403 for an Origin that is not allowed.
void checkAccess(const AccessConfig& access, const HttpRequest& request, const Target& target);

}  // namespace amsim::net
