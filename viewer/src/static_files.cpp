#include "hannibal/viewer/static_files.hpp"

#include <string>
#include <system_error>

namespace hannibal::viewer {

namespace fs = std::filesystem;

std::optional<fs::path> resolve_static(const fs::path& root, std::string_view relative) {
  if (relative.find('\0') != std::string_view::npos) return std::nullopt;
  if (relative.find('\\') != std::string_view::npos) return std::nullopt;
  if (!relative.empty() && relative.front() == '/') return std::nullopt;  // absolute
  std::string rel(relative);
  if (rel.empty() || rel.back() == '/') rel += "index.html";
  // Every segment must be a plain name: "", "." and ".." are refused before the file
  // system sees them (the real-path check below is the second line, for symlinks).
  fs::path joined = root;
  std::size_t start = 0;
  while (start <= rel.size()) {
    std::size_t slash = rel.find('/', start);
    if (slash == std::string::npos) slash = rel.size();
    const std::string_view seg(rel.data() + start, slash - start);
    if (seg.empty() || seg == "." || seg == "..") return std::nullopt;
    joined /= std::string(seg);
    start = slash + 1;
  }
  std::error_code ec;
  const fs::path real_root = fs::canonical(root, ec);
  if (ec) return std::nullopt;
  const fs::path real = fs::canonical(joined, ec);
  if (ec) return std::nullopt;
  // Inside the root: the root's components are a prefix of the file's.
  auto r = real_root.begin();
  auto f = real.begin();
  for (; r != real_root.end(); ++r, ++f) {
    if (f == real.end() || *r != *f) return std::nullopt;
  }
  if (f == real.end()) return std::nullopt;  // the root itself
  if (!fs::is_regular_file(real, ec)) return std::nullopt;
  return real;
}

std::string_view content_type(const fs::path& file) noexcept {
  const std::string ext = file.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".json") return "application/json";
  return "application/octet-stream";
}

fs::path default_web_root(const fs::path& bin_dir) {
  return bin_dir.parent_path() / "share" / "hannibal" / "web";
}

}  // namespace hannibal::viewer
