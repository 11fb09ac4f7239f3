// `aacher check-plugin FILE`: the conformance checks (docs/design.md, Plugin ABI) on real instances, one line per
// check: "PASS name", "SKIP name: why" or "FAIL name: what is wrong and how to fix it".
#pragma once

#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "plugins/settings_store.hpp"

namespace aacher::host {

struct CheckResult {
  enum Status { Pass, Fail, Skip };
  std::string name;     // e.g. "load", "PointMass/determinism"
  Status status = Pass;
  std::string message;  // empty for a plain pass
};

// The settings each checked descriptor is created with, in the order given (e.g. its defaults changed by
// `--set`). May throw ConfigError, before any descriptor is checked.
using SettingsFor = std::function<std::vector<SettingsStore>(const std::vector<const aacher_descriptor *> &)>;

struct CheckOptions {
  std::string only_id;   // check only this descriptor ("" = all)
  SettingsFor settings;  // empty: every descriptor's defaults
  bool scanned = false;  // the file was found in a folder: a library that is not a plugin is a SKIP, saying why
  unsigned timeout_s = 120;  // per descriptor: checks still running then are a hang, a FAIL
};

// Loads `file` alone (no discovery) and checks every descriptor in it, or only `o.only_id`. Each descriptor's
// checks run in a child process, so a crash or a hang in the plugin is reported as a FAIL ("ID/no_crash",
// "ID/finished") and the other descriptors are still checked. Each line is written to `out` as soon as its
// check finishes.
std::vector<CheckResult> check_plugin(const std::string &file, const CheckOptions &o, std::ostream &out);

// True when no check failed.
bool all_passed(const std::vector<CheckResult> &results);

}  // namespace aacher::host
