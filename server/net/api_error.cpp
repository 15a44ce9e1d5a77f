#include "server/net/api_error.hpp"

namespace amsim::net {

using nlohmann::json;

int httpStatus(const Error& e) {
  if (const auto* http = dynamic_cast<const HttpError*>(&e)) return http->status();
  switch (e.kind()) {
    case ErrorKind::kInvalidInput: return 400;
    case ErrorKind::kNotFound: return 404;
    case ErrorKind::kConflict: return 409;
    case ErrorKind::kLimitReached: return 429;
    case ErrorKind::kUnavailable: return 503;
  }
  return 500;
}

nlohmann::json errorJson(const std::string& code, const std::string& message, const std::string& path) {
  return {{"error", {{"code", code}, {"message", message}, {"path", path}}}};
}

ErrorReply errorReplyForCurrentException() {
  try {
    throw;
  } catch (const Error& e) {
    return {httpStatus(e), errorJson(e)};
  } catch (const nlohmann::json::exception& e) {
    return {400, errorJson("invalid_type", std::string("wrong JSON type: ") + e.what(), "")};
  } catch (const std::exception& e) {
    return {500, errorJson("internal_error", e.what(), "")};
  } catch (...) {
    return {500, errorJson("internal_error", "unknown error", "")};
  }
}

json errorFrame(ErrorReply reply) {
  json frame = std::move(reply.body);
  frame["type"] = "error";
  frame["status"] = reply.status;
  return frame;
}

}  // namespace amsim::net
