// Static files of the viewer: the page (viewer/web, copied to share/hannibal/web beside
// build/bin) and three.js from Debian's libjs-three. A request path is mapped into one fixed
// root and nowhere else: no "." or ".." segment (after percent-decoding, which the HTTP
// library has done), no backslash or NUL, no absolute path, and the file's real path (every
// symlink resolved) must still lie inside the root's real path.
#pragma once

#include <filesystem>
#include <optional>
#include <string_view>

namespace hannibal::viewer {

// The file `relative` (a decoded URL path below the root's mount point, without a leading
// '/') names inside `root`, or nullopt if it escapes the root, is not a regular file or does
// not exist. An empty path or one ending in '/' names "index.html" there.
std::optional<std::filesystem::path> resolve_static(const std::filesystem::path& root,
                                                    std::string_view relative);

// The Content-Type of a file by its extension (text/html, text/javascript, text/css, ...).
std::string_view content_type(const std::filesystem::path& file) noexcept;

// Where the page of this build lives: <bin>/../share/hannibal/web.
std::filesystem::path default_web_root(const std::filesystem::path& bin_dir);
// Debian's three.js (libjs-three).
inline const std::filesystem::path kThreeJsRoot = "/usr/share/javascript/three";

}  // namespace hannibal::viewer
