#include "common/layout.hpp"

#include <filesystem>

#include "aacher/plugin.hpp"

namespace fs = std::filesystem;

namespace aacher::host {

namespace {

// `dir` without the trailing components `tail` ("lib/python3/dist-packages/aacher"), or "" when it does not end
// with them.
fs::path strip_tail(fs::path dir, const fs::path &tail) {
  std::vector<fs::path> parts(tail.begin(), tail.end());
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    if (dir.filename() != *it) return {};
    dir = dir.parent_path();
  }
  return dir;
}

}  // namespace

Layout layout_of(const std::string &host_file) {
  const fs::path dir = fs::path(host_file).parent_path();
  for (const fs::path &installed : {fs::path(AACHER_INSTALL_BINDIR), fs::path(AACHER_INSTALL_PYTHONDIR) / "aacher"}) {
    const fs::path prefix = strip_tail(dir, installed);
    std::error_code ec;
    if (prefix.empty() || !fs::is_directory(prefix / AACHER_INSTALL_PLUGINDIR, ec)) continue;
    return {prefix.string(),
            {(prefix / AACHER_INSTALL_PLUGINDIR).string()},
            (prefix / AACHER_INSTALL_DATADIR).string(),
            (prefix / AACHER_INSTALL_MPI_LIBRARY).string()};
  }
  // A build tree. These paths are compiled in; an installed tree never uses them.
  return {"",
          {AACHER_BUILD_PLUGIN_DIR, AACHER_SOURCE_PLUGIN_DIR},
          AACHER_SOURCE_DIR,
          (dir.parent_path() / "lib" / "libaacher_mpi.so").lexically_normal().string()};
}

const Layout &layout() {
  static const Layout l = layout_of(sdk::this_library_file());
  return l;
}

}  // namespace aacher::host
