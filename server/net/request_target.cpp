#include "server/net/request_target.hpp"

#include "server/net/api_error.hpp"

#include <cctype>
#include <cmath>
#include <stdexcept>

namespace amsim::net {

namespace {

std::string percentDecode(const std::string& in) {
  std::string out;
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] == '+') {
      out += ' ';
    } else if (in[i] == '%') {
      if (i + 2 >= in.size() || !std::isxdigit(static_cast<unsigned char>(in[i + 1])) ||
          !std::isxdigit(static_cast<unsigned char>(in[i + 2])))
        throw HttpError(400, "invalid_query", "malformed percent-encoding in the request target", "");
      out += static_cast<char>(std::stoi(in.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += in[i];
    }
  }
  return out;
}

}  // namespace

Target parseTarget(const std::string& target) {
  Target t;
  const auto q = target.find('?');
  t.path = percentDecode(target.substr(0, q));
  if (t.path.empty() || t.path[0] != '/')
    throw HttpError(400, "invalid_target", "the request target must be an absolute path", "");
  if (q == std::string::npos) return t;
  const std::string query = target.substr(q + 1);
  std::size_t start = 0;
  while (start <= query.size()) {
    std::size_t end = query.find('&', start);
    if (end == std::string::npos) end = query.size();
    const std::string pair = query.substr(start, end - start);
    if (!pair.empty()) {
      const auto eq = pair.find('=');
      t.query[percentDecode(pair.substr(0, eq))] = eq == std::string::npos ? "" : percentDecode(pair.substr(eq + 1));
    }
    start = end + 1;
  }
  return t;
}

std::vector<std::string> splitPath(const std::string& path) {
  std::vector<std::string> parts;
  std::size_t start = 1;
  while (start <= path.size()) {
    std::size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    if (end > start) parts.push_back(path.substr(start, end - start));
    start = end + 1;
  }
  return parts;
}

double queryNumber(const Target& t, const std::string& key, double fallback) {
  auto it = t.query.find(key);
  if (it == t.query.end()) return fallback;
  try {
    std::size_t used = 0;
    const double v = std::stod(it->second, &used);
    if (used != it->second.size() || !std::isfinite(v)) throw std::invalid_argument(key);
    return v;
  } catch (const std::exception&) {
    throw HttpError(400, "invalid_query", key + " must be a finite number, got '" + it->second + "'", key);
  }
}

void rejectUnknownQuery(const Target& t, const std::set<std::string>& known) {
  for (const auto& [k, v] : t.query)
    if (k != "token" && !known.count(k))
      throw HttpError(400, "unknown_query", "unknown query parameter '" + k + "'", k);
}

}  // namespace amsim::net
