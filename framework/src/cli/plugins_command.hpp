// `aacher plugins` (every library on the search path, its descriptors and their settings schemas, as text or
// JSON) and `aacher check-plugin` (the conformance checks, one PASS/SKIP/FAIL line each).
#pragma once

#include <string>
#include <vector>

namespace aacher::host {

// Prints the plugins; returns the exit code (0).
int cmd_plugins(bool json);

// Checks one library file (every descriptor, or only `id` when not empty, with `sets` (KEY=VALUE) changing
// their defaults), or every .so in a folder (one that is not a plugin is a SKIP saying why); 1 when a check
// failed. Throws ConfigError for a missing file, a bad --set, or --id/--set with a folder.
int cmd_check_plugin(const std::string &file, const std::string &id, const std::vector<std::string> &sets,
                     unsigned timeout_s);

}  // namespace aacher::host
