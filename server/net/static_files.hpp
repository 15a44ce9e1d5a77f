// The dashboard's files from the web root: index.html at "/", MIME types by extension,
// nothing outside the root (no "..", no symlink escapes).
#pragma once

#include "server/net/http_types.hpp"

#include <filesystem>
#include <optional>
#include <string>

namespace amsim::net {

class StaticFiles {
 public:
  explicit StaticFiles(std::filesystem::path root);
  const std::filesystem::path& root() const { return root_; }
  // The file for a GET of `path` (percent-decoded, without the query), or nullopt when there is
  // none or the path tries to leave the root.
  std::optional<HttpResponse> serve(const std::string& path) const;

  static std::string mimeType(const std::filesystem::path& file);
  // The default web root: web/ next to the binary's parent directory (build/amsim ->
  // web/), else ./web.
  static std::filesystem::path defaultRoot();

 private:
  std::filesystem::path root_;
};

}  // namespace amsim::net
