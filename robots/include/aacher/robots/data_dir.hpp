// Where the robot descriptions are, for the plugins and programs that load them. Each passes its own file
// (aacher::sdk::this_library_file()), so an installed tree works wherever it was installed.
#pragma once

#include <string>

namespace aacher::robots {

// The folder that holds robots/ for code in `module_file`: <prefix>/share/aacher when that file lies in an
// installed tree (<prefix>/lib/aacher/plugins/X.so or <prefix>/bin/X) beside one; else the source tree, where
// a build tree's plugins and programs find them.
std::string data_dir(const std::string &module_file);

// A data file named by a setting: an absolute path as it is; a relative one from the working directory when it
// is there, else from data_dir(module_file), so `robots/fetch/fetch_roll100.urdf` names the same file from any
// folder.
std::string data_file(const std::string &path, const std::string &module_file);

}  // namespace aacher::robots
