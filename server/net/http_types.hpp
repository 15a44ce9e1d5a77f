// Plain request/response values between the Beast sockets and the pure request handler,
// so routing, validation and the fuzz target never see Beast types.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace amsim::net {

struct HttpRequest {
  std::string method;  // "GET", "POST", ...
  std::string target;  // path and query, as sent ("/api/sessions?x=1")
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;

  const std::string* header(const std::string& lower_name) const {
    auto it = headers.find(lower_name);
    return it == headers.end() ? nullptr : &it->second;
  }
};

struct HttpResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
};

}  // namespace amsim::net
