#include "server/net/static_files.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>
#include <system_error>
#include <unistd.h>

namespace amsim::net {

namespace fs = std::filesystem;


StaticFiles::StaticFiles(fs::path root) {
  std::error_code ec;
  root_ = fs::weakly_canonical(root, ec);
  if (ec) root_ = root;
}

std::string StaticFiles::mimeType(const fs::path& file) {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"}, {".htm", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"}, {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},    {".json", "application/json"},
      {".map", "application/json"},           {".svg", "image/svg+xml"},
      {".png", "image/png"},                  {".jpg", "image/jpeg"},
      {".jpeg", "image/jpeg"},                {".gif", "image/gif"},
      {".ico", "image/x-icon"},               {".wasm", "application/wasm"},
      {".txt", "text/plain; charset=utf-8"},  {".csv", "text/csv; charset=utf-8"},
      {".woff", "font/woff"},                 {".woff2", "font/woff2"},
      {".glb", "model/gltf-binary"},          {".gltf", "model/gltf+json"}};
  auto it = types.find(file.extension().string());
  return it == types.end() ? "application/octet-stream" : it->second;
}

fs::path StaticFiles::defaultRoot() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path candidate = exe.parent_path().parent_path() / "web";
    if (fs::is_regular_file(candidate / "index.html", ec)) return candidate;
  }
  return fs::current_path(ec) / "web";
}

std::optional<HttpResponse> StaticFiles::serve(const std::string& raw_path) const {
  std::string path = raw_path;  // already percent-decoded by the router
  if (path.empty() || path[0] != '/' || path.find('\0') != std::string::npos) return std::nullopt;
  // Refuse any ".." segment outright, then check the resolved file is still inside.
  for (std::size_t start = 0; start <= path.size();) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    if (path.compare(start, end - start, "..") == 0) return std::nullopt;
    start = end + 1;
  }
  if (path.back() == '/') path += "index.html";
  std::error_code ec;
  fs::path file = fs::weakly_canonical(root_ / fs::path(path.substr(1)), ec);
  if (ec) return std::nullopt;
  const auto rel = file.lexically_relative(root_);
  if (rel.empty() || *rel.begin() == "..") return std::nullopt;
  if (fs::is_directory(file, ec)) file /= "index.html";
  if (!fs::is_regular_file(file, ec)) return std::nullopt;
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream content;
  content << in.rdbuf();
  HttpResponse r;
  r.content_type = mimeType(file);
  r.body = content.str();
  r.headers.emplace_back("Cache-Control", "no-cache");
  return r;
}

}  // namespace amsim::net
