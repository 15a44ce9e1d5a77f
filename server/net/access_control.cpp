#include "server/net/access_control.hpp"

#include "server/net/api_error.hpp"

#include <cctype>

namespace amsim::net {

namespace {

bool equalConstantTime(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

// "http://host:port" -> "host:port" (lower case); "" when it is not of that form.
std::string originHost(const std::string& origin) {
  const auto scheme_end = origin.find("://");
  if (scheme_end == std::string::npos) return "";
  std::string host = origin.substr(scheme_end + 3);
  for (auto& c : host) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return host;
}

}  // namespace

void checkAccess(const AccessConfig& access, const HttpRequest& request, const Target& target) {
  if (!access.token.empty()) {
    std::string given;
    if (const std::string* auth = request.header("authorization")) {
      if (auth->rfind("Bearer ", 0) == 0) given = auth->substr(7);
    }
    if (given.empty()) {
      auto it = target.query.find("token");
      if (it != target.query.end()) given = it->second;
    }
    if (given.empty())
      throw HttpError(401, "unauthorized",
                      "this server requires a token: send 'Authorization: Bearer <token>' or ?token=<token>", "token");
    if (!equalConstantTime(given, access.token))
      throw HttpError(401, "unauthorized", "the token is not valid", "token");
  }
  // Browsers send Origin; only the server's own origin (and configured ones) may drive it.
  if (const std::string* origin = request.header("origin")) {
    bool allowed = false;
    for (const auto& o : access.allowed_origins) allowed = allowed || o == *origin || o == "*";
    const std::string* host = request.header("host");
    if (!allowed && host) {
      std::string h = *host;
      for (auto& c : h) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      allowed = originHost(*origin) == h;
    }
    if (!allowed)
      throw HttpError(403, "forbidden_origin", "requests from origin '" + *origin + "' are not allowed", "origin");
  }
}

}  // namespace amsim::net
