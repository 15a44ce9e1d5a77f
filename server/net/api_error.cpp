#include "server/net/api_error.hpp"

namespace amsim::net {

int httpStatus(const Error& e) {
  if (const auto* http = dynamic_cast<const HttpError*>(&e)) return http->status();
  switch (e.kind()) {
    case ErrorKind::kInvalidInput: return 400;
    case ErrorKind::kNotFound: return 404;
    case ErrorKind::kConflict: return 409;
    case ErrorKind::kLimitReached: return 429;
  }
  return 500;
}

nlohmann::json errorJson(const std::string& code, const std::string& message, const std::string& path) {
  return {{"error", {{"code", code}, {"message", message}, {"path", path}}}};
}

}  // namespace amsim::net
