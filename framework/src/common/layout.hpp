// Where this host's own files are: the plugin folders it searches, the data folder (robots/, configs/) and the MPI
// library. An installed tree is found from the file that holds the host's code, bin/aacher or the Python
// extension in <python dir>/aacher/, so it works wherever it was installed; anything else is a build tree.
#pragma once

#include <string>
#include <vector>

namespace aacher::host {

struct Layout {
  std::string prefix;                    // the installation prefix; "" in a build tree
  std::vector<std::string> plugin_dirs;  // searched after AACHER_PLUGIN_PATH, in order
  std::string data_dir;                  // holds robots/ and configs/
  std::string mpi_library;               // libaacher_mpi.so
};

// The layout of the tree whose host code lies in `host_file`. Installed: `host_file` in <prefix>/bin or in
// <prefix>/lib/python3/dist-packages/aacher, beside <prefix>/lib/aacher/plugins: that folder,
// <prefix>/share/aacher and <prefix>/lib/aacher/libaacher_mpi.so. A build tree: its plugins folder and the source
// tree's plugins/ drop-in folder, the source tree, <folder of host_file>/../lib/libaacher_mpi.so.
Layout layout_of(const std::string &host_file);

// layout_of() this process's host code (the aacher program, a test program or the Python extension), found once.
const Layout &layout();

}  // namespace aacher::host
