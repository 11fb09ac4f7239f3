// The sweep's plan: a sweep file read and checked (docs/sweeps.md), expanded to one run per base config, setting
// and seed; and what a run folder already holds (start, resume or done).
#include <algorithm>
#include <filesystem>
#include <set>

#include <yaml-cpp/yaml.h>

#include "common/config_error.hpp"
#include "common/layout.hpp"
#include "common/suggest.hpp"
#include "run/checkpoint.hpp"
#include "run/progress.hpp"
#include "sweep/reference.hpp"
#include "sweep/sweep.hpp"

namespace fs = std::filesystem;

namespace aacher::host {
namespace {

const std::vector<std::string> kSweepKeys = {"name", "out_dir", "bases", "settings", "seeds", "set", "reference"};

std::string scalar_text(const YAML::Node &node) {
  YAML::Emitter e;
  e << YAML::Flow << node;
  return e.c_str();
}

// `ranks: N`: the MPI ranks of each run (under srun with --slurm); not a config key.
int read_ranks(const std::string &file, const YAML::Node &node, const std::string &field) {
  try {
    if (node.IsScalar()) {
      const long long n = node.as<long long>();
      if (n >= 1 && n <= 4096) return int(n);
    }
  } catch (const YAML::Exception &) {
  }
  throw ConfigError(where_in(file, node, field + ".ranks") + ": expected a whole number of MPI ranks from 1 to 4096, got '" +
                    scalar_text(node) + "'");
}

// A setting's overrides: a map whose keys are dotted ("agent.ensemble: A10C10") or nested ("agent: {ensemble:
// A10C10}"); both give --set agent.ensemble=A10C10. A key already in `out` (from `set:`) takes the new value.
// A top-level `ranks` goes to `ranks` instead.
void flatten(const YAML::Node &node, const std::string &prefix, const std::string &file, const std::string &field,
             std::vector<SweepOverride> &out, int &ranks) {
  for (const auto &kv : node) {
    const std::string key = prefix.empty() ? kv.first.Scalar() : prefix + "." + kv.first.Scalar();
    if (key == "ranks") {
      ranks = read_ranks(file, kv.second, field);
      continue;
    }
    if (kv.second.IsMap()) {
      flatten(kv.second, key, file, field, out, ranks);
      continue;
    }
    if (key == "seed" || key == "run_dir")
      throw ConfigError(where_in(file, kv.first, field) + ": '" + key +
                        "' is set by the sweep itself (use `seeds:` and `out_dir:`)");
    if (!kv.second.IsScalar() && !kv.second.IsSequence())
      throw ConfigError(where_in(file, kv.second, field + "." + key) + ": expected a value, got nothing");
    auto same = std::find_if(out.begin(), out.end(), [&](const SweepOverride &o) { return o.key == key; });
    if (same != out.end())
      same->value = scalar_text(kv.second);
    else
      out.push_back({key, scalar_text(kv.second)});
  }
}

bool valid_setting_name(const std::string &s) {
  if (s.empty() || s == "." || s == ".." || s[0] == '-') return false;
  for (unsigned char c : s)
    if (c < 0x20 || c == '/' || c == '\\' || c == ',' || c == '"' || c == '\'' || c == 0x7f) return false;
  return true;
}

// A file named in the sweep file: relative to the sweep file's folder, then to the data folder (an installed
// tree's share/aacher, a build tree's source tree: both hold configs/).
std::string resolve_file(const std::string &file, const YAML::Node &node, const std::string &field,
                         const char *what) {
  if (!node.IsScalar() || node.Scalar().empty())
    throw ConfigError(where_in(file, node, field) + ": expected a " + what + " path");
  const fs::path p = node.Scalar();
  std::vector<fs::path> tried;
  if (p.is_absolute()) {
    tried.push_back(p);
  } else {
    tried.push_back(fs::absolute(file).parent_path() / p);
    tried.push_back(fs::path(layout().data_dir) / p);
  }
  for (const fs::path &t : tried)
    if (fs::is_regular_file(t)) return fs::weakly_canonical(t).string();
  std::vector<std::string> list;
  for (const fs::path &t : tried) list.push_back(t.string());
  throw ConfigError(where_in(file, node, field) + ": no such " + what + " '" + p.string() + "' (looked for " + join(list) +
                    ")");
}

long long seed_value(const std::string &file, const YAML::Node &node) {
  try {
    if (node.IsScalar()) return node.as<long long>();
  } catch (const YAML::Exception &) {
  }
  throw ConfigError(where_in(file, node, "seeds") + ": expected a whole number, got '" + scalar_text(node) + "'");
}

YAML::Node read_root(const std::string &file) {
  const YAML::Node root = load_yaml_file(file, "sweep file");
  if (!root.IsMap())
    throw ConfigError(file + ": the top level must be a map with name, out_dir, bases, settings, seeds (and set)");
  for (const auto &kv : root) {
    const std::string k = kv.first.Scalar();
    if (std::find(kSweepKeys.begin(), kSweepKeys.end(), k) == kSweepKeys.end()) {
      const std::string best = closest_match(k, kSweepKeys);
      throw ConfigError(where_in(file, kv.first, k) + ": unknown key" +
                        (best.empty() ? "" : " (did you mean '" + best + "'?)") + "; known: " + join(kSweepKeys));
    }
  }
  return root;
}

void read_name_and_out_dir(const YAML::Node &root, const std::string &out_dir, SweepPlan &plan) {
  const std::string &file = plan.file;
  plan.name = fs::path(file).stem().string();
  if (const YAML::Node n = root["name"]; n.IsDefined()) {
    if (!n.IsScalar() || !valid_setting_name(n.Scalar()))
      throw ConfigError(where_in(file, n, "name") + ": expected a name without '/', ',' or quotes");
    plan.name = n.Scalar();
  }
  plan.out_dir = (fs::path("runs") / "sweeps" / plan.name).string();
  if (const YAML::Node n = root["out_dir"]; n.IsDefined()) {
    if (!n.IsScalar() || n.Scalar().empty()) throw ConfigError(where_in(file, n, "out_dir") + ": expected a folder path");
    plan.out_dir = n.Scalar();
  }
  if (!out_dir.empty()) plan.out_dir = out_dir;
}

struct Base {
  std::string file, folder;  // the config file (absolute) and the folder name of its runs
};

// Each base: a path (its stem names its folder) or {config: PATH, name: FOLDER}.
Base read_base(const std::string &file, const YAML::Node &n, const std::string &field) {
  if (!n.IsMap()) {
    const std::string path = resolve_file(file, n, field, "config file");
    return {path, fs::path(path).stem().string()};
  }
  for (const auto &kv : n)
    if (kv.first.Scalar() != "config" && kv.first.Scalar() != "name")
      throw ConfigError(where_in(file, kv.first, field) + ": unknown key '" + kv.first.Scalar() +
                        "' (a base is a path or {config: PATH, name: FOLDER})");
  const std::string path = resolve_file(file, n["config"], field + ".config", "config file");
  const YAML::Node name = n["name"];
  if (name.IsDefined() && (!name.IsScalar() || !valid_setting_name(name.Scalar())))
    throw ConfigError(where_in(file, name, field + ".name") + ": expected a folder name without '/', ',' or quotes");
  return {path, name.IsDefined() ? name.Scalar() : fs::path(path).stem().string()};
}

std::vector<Base> read_bases(const YAML::Node &root, const std::string &file) {
  const YAML::Node bases = root["bases"];
  if (!bases.IsDefined()) throw ConfigError(file + ": bases: missing (a list of config files)");
  std::vector<Base> out;
  if (bases.IsScalar() || bases.IsMap()) {
    out.push_back(read_base(file, bases, "bases"));
  } else if (bases.IsSequence() && bases.size() > 0) {
    for (size_t k = 0; k < bases.size(); ++k) out.push_back(read_base(file, bases[k], "bases[" + std::to_string(k) + "]"));
  } else {
    throw ConfigError(where_in(file, bases, "bases") + ": expected a non-empty list of config files");
  }
  std::set<std::string> folders;
  for (const Base &b : out)
    if (!folders.insert(b.folder).second)
      throw ConfigError(where_in(file, bases, "bases") + ": two base configs have the folder name '" + b.folder +
                        "' (their file stem or name:)");
  return out;
}

struct Setting {
  std::string name;
  std::vector<SweepOverride> overrides;
  int ranks = 1;
};
using Grid = std::vector<Setting>;

// The named settings, each with the common `set:` overrides first; without `settings:` one named "default".
Grid read_settings(const YAML::Node &root, const std::string &file) {
  std::vector<SweepOverride> common;
  int common_ranks = 1;
  if (const YAML::Node n = root["set"]; n.IsDefined() && !n.IsNull()) {
    if (!n.IsMap()) throw ConfigError(where_in(file, n, "set") + ": expected a map of overrides, e.g. {train.epochs: 5}");
    flatten(n, "", file, "set", common, common_ranks);
  }
  const YAML::Node settings = root["settings"];
  if (!settings.IsDefined()) return {{"default", common, common_ranks}};  // no grid: each base config as it is
  if (!settings.IsMap() || settings.size() == 0)
    throw ConfigError(where_in(file, settings, "settings") +
                      ": expected a map of named settings, e.g. {A10C10: {agent.id: aacher, agent.ensemble: A10C10}}");
  Grid grid;
  for (const auto &kv : settings) {
    const std::string name = kv.first.Scalar();
    if (!valid_setting_name(name))
      throw ConfigError(where_in(file, kv.first, "settings") + ": '" + name +
                        "' cannot name a folder (no '/', ',', quotes, leading '-')");
    for (const Setting &g : grid)
      if (g.name == name) throw ConfigError(where_in(file, kv.first, "settings") + ": '" + name + "' appears twice");
    Setting g{name, common, common_ranks};
    if (!kv.second.IsNull()) {
      if (!kv.second.IsMap())
        throw ConfigError(where_in(file, kv.second, "settings." + name) + ": expected a map of overrides");
      flatten(kv.second, "", file, "settings." + name, g.overrides, g.ranks);
    }
    grid.push_back(g);
  }
  return grid;
}

// `seeds:` a count N (1..N) or a list; seeds > 0 takes the count, or the list's first entries, instead.
std::vector<long long> read_seeds(const YAML::Node &root, const std::string &file, int seeds) {
  std::vector<long long> out;
  const YAML::Node sn = root["seeds"];
  if (!sn.IsDefined()) throw ConfigError(file + ": seeds: missing (a count, e.g. 20, or a list, e.g. [1, 2, 3])");
  if (sn.IsSequence()) {
    if (sn.size() == 0) throw ConfigError(where_in(file, sn, "seeds") + ": the list is empty");
    for (const auto &s : sn) {
      const long long v = seed_value(file, s);
      if (std::find(out.begin(), out.end(), v) != out.end())
        throw ConfigError(where_in(file, s, "seeds") + ": seed " + std::to_string(v) + " appears twice");
      out.push_back(v);
    }
    if (seeds > 0) {
      if (size_t(seeds) > out.size())
        throw ConfigError("--seeds " + std::to_string(seeds) + ": " + file + " lists only " +
                          std::to_string(out.size()) + " seeds");
      out.resize(size_t(seeds));
    }
  } else {
    const long long count = seed_value(file, sn);
    if (count < 1) throw ConfigError(where_in(file, sn, "seeds") + ": expected a count >= 1, got " + std::to_string(count));
    for (long long s = 1; s <= (seeds > 0 ? seeds : count); ++s) out.push_back(s);
  }
  if (seeds < 0) throw ConfigError("--seeds " + std::to_string(seeds) + ": expected a count >= 1");
  return out;
}

}  // namespace

SweepPlan load_sweep(const std::string &file, int seeds, const std::string &out_dir) {
  const YAML::Node root = read_root(file);
  SweepPlan plan;
  plan.file = file;
  read_name_and_out_dir(root, out_dir, plan);
  const std::vector<Base> bases = read_bases(root, file);
  const Grid grid = read_settings(root, file);
  for (const Setting &g : grid) plan.settings.push_back(g.name);
  for (const Base &b : bases) plan.bases.push_back(b.folder);
  const std::vector<long long> seed_list = read_seeds(root, file, seeds);
  if (const YAML::Node n = root["reference"]; n.IsDefined()) {
    plan.reference = resolve_file(file, n, "reference", "reference table");
    (void)load_reference(plan.reference);  // a bad table is the sweep file's error, before any run starts
  }
  for (const Base &b : bases)
    for (const Setting &g : grid)
      for (long long s : seed_list) {
        SweepRun r;
        r.base = b.file;
        r.base_stem = b.folder;
        r.setting = g.name;
        r.seed = s;
        r.dir = (fs::path(plan.out_dir) / r.base_stem / g.name / ("seed_" + std::to_string(s))).string();
        r.overrides = g.overrides;
        r.ranks = g.ranks;
        plan.runs.push_back(std::move(r));
      }
  return plan;
}

SweepPlan load_sweep(const SweepOptions &o) {
  SweepPlan plan = load_sweep(o.file, o.seeds, o.out_dir);
  auto check = [&](const std::vector<std::string> &names, const std::vector<std::string> &known, const char *option,
                   const char *what, const char *whats) {
    for (const std::string &n : names)
      if (std::find(known.begin(), known.end(), n) == known.end())
        throw ConfigError(std::string(option) + " " + n + ": " + o.file + " has no " + what + " '" + n + "'" +
                          suggestion(n, known, whats));
  };
  check(o.settings, plan.settings, "--settings", "setting", "settings");
  check(o.bases, plan.bases, "--bases", "base", "bases");
  auto selected = [](const std::vector<std::string> &names, const std::string &n) {
    return names.empty() || std::find(names.begin(), names.end(), n) != names.end();
  };
  std::erase_if(plan.runs,
                [&](const SweepRun &r) { return !selected(o.settings, r.setting) || !selected(o.bases, r.base_stem); });
  return plan;
}

RunEpochs run_epochs(const std::string &dir) {
  const fs::path d = dir;
  RunEpochs e;
  try {
    if (!fs::is_regular_file(d / "config.yaml")) return e;
    e.total = size_t(std::max(0LL, YAML::LoadFile((d / "config.yaml").string())["train"]["epochs"].as<long long>()));
    if (fs::is_regular_file(d / "progress.csv")) e.done = read_csv((d / "progress.csv").string()).rows.size();
  } catch (const std::exception &) {
    // An unreadable config or CSV: what was read so far.
  }
  return e;
}

RunState run_state(const std::string &dir) {
  if (!fs::is_regular_file(fs::path(dir) / "config.yaml")) return RunState::start;
  if (run_epochs(dir).complete()) return RunState::done;
  std::string note;  // a damaged `latest` is --resume's to report
  return resume_candidates(dir, note).empty() ? RunState::start : RunState::resume;
}

const char *action_name(RunState s) {
  switch (s) {
    case RunState::start: return "start";
    case RunState::resume: return "resume";
    case RunState::done: return "skip";
  }
  return "?";
}

std::vector<std::string> train_args(const SweepRun &r, RunState state) {
  if (state == RunState::resume) return {"train", "--resume", r.dir};
  std::vector<std::string> a = {"train", r.base};
  for (const auto &o : r.overrides) {
    a.push_back("--set");
    a.push_back(o.key + "=" + o.value);
  }
  a.push_back("--set");
  a.push_back("seed=" + std::to_string(r.seed));
  a.push_back("--run-dir");
  a.push_back(r.dir);
  return a;
}

}  // namespace aacher::host
