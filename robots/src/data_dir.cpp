#include "aacher/robots/data_dir.hpp"

#include <filesystem>
#include <vector>

namespace fs = std::filesystem;

namespace aacher::robots {

namespace {

// `dir` without the trailing components `tail` ("lib/aacher/plugins"), or "" when it does not end with them.
fs::path strip_tail(fs::path dir, const fs::path &tail) {
  std::vector<fs::path> parts(tail.begin(), tail.end());
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    if (dir.filename() != *it) return {};
    dir = dir.parent_path();
  }
  return dir;
}

}  // namespace

std::string data_dir(const std::string &module_file) {
  const fs::path dir = fs::path(module_file).parent_path();
  for (const char *installed : {AACHER_INSTALL_PLUGINDIR, AACHER_INSTALL_BINDIR}) {
    const fs::path prefix = strip_tail(dir, installed);
    std::error_code ec;
    if (!prefix.empty() && fs::is_directory(prefix / AACHER_INSTALL_DATADIR / "robots", ec))
      return (prefix / AACHER_INSTALL_DATADIR).string();
  }
  return AACHER_SOURCE_DIR;  // a build tree: compiled in, never used by an installed tree
}

std::string data_file(const std::string &path, const std::string &module_file) {
  const fs::path p(path);
  std::error_code ec;
  if (path.empty() || p.is_absolute() || fs::exists(p, ec)) return path;
  const fs::path installed = fs::path(data_dir(module_file)) / p;
  return fs::exists(installed, ec) ? installed.string() : path;
}

}  // namespace aacher::robots
