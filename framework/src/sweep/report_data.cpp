// `aacher report`'s first two steps: collect the runs (progress.csv, config.yaml, the sweeps' settings and
// reference table) and aggregate them per env, setting and epoch.
#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "aacher/file_io.hpp"
#include "common/config_error.hpp"
#include "common/text.hpp"
#include "run/progress.hpp"
#include "sweep/report_data.hpp"

namespace fs = std::filesystem;

namespace aacher::host {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// What the sweep.json files under the folder say: each run folder's setting, the settings' order, the reference.
struct Sweeps {
  std::map<std::string, std::string> setting;  // canonical run folder -> setting
  std::vector<std::string> order;
  std::set<std::string> references;  // reference table files named
};

Sweeps read_sweeps(const std::vector<fs::path> &files) {
  Sweeps s;
  for (const fs::path &p : files) {
    try {
      const nlohmann::json j = nlohmann::json::parse(read_file(p.string()));
      for (const auto &r : j.at("runs")) {
        const std::string setting = r.at("setting").get<std::string>();
        s.setting[fs::weakly_canonical(p.parent_path() / r.at("dir").get<std::string>()).string()] = setting;
        if (std::find(s.order.begin(), s.order.end(), setting) == s.order.end()) s.order.push_back(setting);
      }
      if (j.contains("reference")) s.references.insert(j.at("reference").get<std::string>());
    } catch (const std::exception &e) {
      throw ConfigError("report: " + p.string() + ": not a sweep.json of `aacher sweep`: " + e.what());
    }
  }
  return s;
}

std::optional<Reference> pick_reference(const std::string &given, const Sweeps &sweeps) {
  if (!given.empty()) return load_reference(given);
  if (sweeps.references.empty()) return std::nullopt;
  if (sweeps.references.size() > 1)
    throw ConfigError("report: the sweeps name different reference tables (" + *sweeps.references.begin() + ", " +
                      *std::next(sweeps.references.begin()) + "): choose one with --reference FILE");
  return load_reference(*sweeps.references.begin());
}

double parse_number(const std::string &field) {
  if (field.empty()) return kNaN;
  char *end = nullptr;
  const double v = std::strtod(field.c_str(), &end);
  return end && *end == '\0' ? v : kNaN;
}

YAML::Node read_config(const fs::path &dir) {
  const fs::path path = dir / "config.yaml";
  if (!fs::is_regular_file(path)) return YAML::Node();
  try {
    return YAML::LoadFile(path.string());
  } catch (const YAML::Exception &e) {
    throw ConfigError("report: " + path.string() + ": not valid YAML: " + e.what());
  }
}

// The config's section.key as written ("" when it has none or it is not a scalar).
std::string config_scalar(const YAML::Node &cfg, const char *section, const char *key) {
  try {
    const YAML::Node n = cfg[section][key];
    if (n.IsDefined() && n.IsScalar()) return n.Scalar();
  } catch (const YAML::Exception &) {
  }
  return "";
}

// The setting a sweep named for the run; else, for a folder named seed_<S> (a sweep's layout), its parent's name;
// else the run folder's own name.
std::string setting_of(const fs::path &dir, const Sweeps &sweeps) {
  const auto named = sweeps.setting.find(fs::weakly_canonical(dir).string());
  if (named != sweeps.setting.end()) return named->second;
  const fs::path canonical = fs::weakly_canonical(dir);
  const std::string name = canonical.filename().string();
  const bool seed_folder = name.size() > 5 && name.rfind("seed_", 0) == 0 &&
                           std::all_of(name.begin() + 5, name.end(), [](unsigned char c) { return std::isdigit(c); });
  return seed_folder && canonical.has_parent_path() ? canonical.parent_path().filename().string() : name;
}

// A run's folder relative to the report's folder; the folder's own name when the report is of that one run.
std::string run_label(const fs::path &run_dir, const std::string &dir) {
  const fs::path relative = run_dir.lexically_normal().lexically_relative(fs::path(dir).lexically_normal());
  if (!relative.empty() && relative != ".") return relative.string();
  const fs::path canonical = fs::weakly_canonical(run_dir);
  return (canonical.has_filename() ? canonical : canonical.parent_path()).filename().string();
}

// The metric columns of one progress.csv into r.epochs (rows without a finite epoch are skipped).
void read_progress(const fs::path &csv_path, Run &r) {
  const CsvTable t = read_csv(csv_path.string());
  auto column = [&](const std::string &name) -> long {
    const auto it = std::find(t.header.begin(), t.header.end(), name);
    return it == t.header.end() ? -1 : long(it - t.header.begin());
  };
  const long epoch_col = column("epoch"), time_col = column("time/total_s"), episode_col = column("train/episode");
  const long epoch_time_col = column("time/epoch_s"), update_col = column("time/agent_update_s");
  const long env_col = column("time/env_s");
  long cols[kMetricCount];
  for (int m = 0; m < kMetricCount; ++m) cols[m] = column(kMetrics[m].column);
  if (!t.rows.empty() && std::all_of(cols, cols + kMetricCount, [](long c) { return c < 0; }))
    throw ConfigError("report: " + csv_path.string() + ": has none of the columns test/success_rate, test/reward, "
                      "test/mean_Q");
  for (size_t k = 0; k < t.rows.size(); ++k) {
    const auto &row = t.rows[k];
    auto field = [&](long c) { return c >= 0 && size_t(c) < row.size() ? parse_number(row[size_t(c)]) : kNaN; };
    const double e = epoch_col >= 0 ? field(epoch_col) : double(k);
    if (!std::isfinite(e)) continue;
    auto &values = r.epochs[std::llround(e)];
    for (int m = 0; m < kMetricCount; ++m) values[size_t(m)] = field(cols[m]);
    r.wall_s[std::llround(e)] = field(time_col);
    r.episodes[std::llround(e)] = field(episode_col);
    r.epoch_s[std::llround(e)] = field(epoch_time_col);
    r.update_s[std::llround(e)] = field(update_col);
    r.env_s[std::llround(e)] = field(env_col);
  }
}

// machine.txt ("epoch E: <machine>" per start or resume of the run): its machines, each once, in order.
std::vector<std::string> read_machines(const fs::path &dir) {
  const fs::path path = dir / "machine.txt";
  std::vector<std::string> machines;
  if (!fs::is_regular_file(path)) return machines;
  std::istringstream in(read_file(path.string()));
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.empty()) continue;
    const size_t colon = line.find(": ");
    const auto digit = [](unsigned char c) { return std::isdigit(c) != 0; };
    const bool epoch = line.rfind("epoch ", 0) == 0 && colon != std::string::npos && colon > 6 &&
                       std::all_of(line.begin() + 6, line.begin() + long(colon), digit);
    if (!epoch || colon + 2 == line.size())
      throw ConfigError("report: " + path.string() + " line " + std::to_string(n) +
                        ": expected 'epoch E: <machine>', got '" + line + "'");
    const std::string machine = line.substr(colon + 2);
    if (std::find(machines.begin(), machines.end(), machine) == machines.end()) machines.push_back(machine);
  }
  return machines;
}

}  // namespace

Stats stats(const std::vector<double> &xs) {
  Stats s;
  std::vector<double> v;
  for (double x : xs)
    if (std::isfinite(x)) v.push_back(x);
  s.n = v.size();
  if (v.empty()) return s;
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / double(v.size());
  s.min = *std::min_element(v.begin(), v.end());
  s.max = *std::max_element(v.begin(), v.end());
  if (v.size() >= 2) {
    double ss = 0;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    s.stderr_ = std::sqrt(ss / double(v.size() - 1)) / std::sqrt(double(v.size()));
  }
  return s;
}

Table collect(const std::string &dir, const std::string &reference) {
  std::vector<fs::path> csvs, sweep_files;
  for (auto it = fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied);
       it != fs::recursive_directory_iterator(); ++it) {
    if (!it->is_regular_file()) continue;
    const std::string name = it->path().filename().string();
    if (name == "progress.csv") csvs.push_back(it->path());
    if (name == "sweep.json") sweep_files.push_back(it->path());
  }
  if (csvs.empty()) throw ConfigError("report: no progress.csv under '" + dir + "'");
  std::sort(csvs.begin(), csvs.end());
  std::sort(sweep_files.begin(), sweep_files.end());
  const Sweeps sweeps = read_sweeps(sweep_files);
  Table table;
  table.sweep_order = sweeps.order;
  table.reference = pick_reference(reference, sweeps);
  for (const fs::path &csv_path : csvs) {
    Run r;
    r.dir = csv_path.parent_path().string();
    r.label = run_label(csv_path.parent_path(), dir);
    r.config = read_config(csv_path.parent_path());
    const std::string env_id = config_scalar(r.config, "env", "id");
    const std::string column = table.reference && !env_id.empty() ? table.reference->column_of(env_id) : "";
    r.env = env_id.empty() ? "unknown" : column.empty() ? env_id : column;
    r.setting = setting_of(csv_path.parent_path(), sweeps);
    read_progress(csv_path, r);
    r.machines = read_machines(csv_path.parent_path());
    if (!r.epochs.empty()) table.runs.push_back(std::move(r));  // an empty one stopped before its first epoch
  }
  if (table.runs.empty()) throw ConfigError("report: every progress.csv under '" + dir + "' is empty");
  return table;
}

namespace {

// "A3C1" < "A10C10": runs of digits compare as numbers.
bool natural_less(const std::string &a, const std::string &b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit((unsigned char)a[i]) && std::isdigit((unsigned char)b[j])) {
      size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit((unsigned char)a[i2])) ++i2;
      while (j2 < b.size() && std::isdigit((unsigned char)b[j2])) ++j2;
      const std::string x = a.substr(i, i2 - i), y = b.substr(j, j2 - j);
      const std::string xs = x.substr(std::min(x.find_first_not_of('0'), x.size()));
      const std::string ys = y.substr(std::min(y.find_first_not_of('0'), y.size()));
      if (xs.size() != ys.size()) return xs.size() < ys.size();
      if (xs != ys) return xs < ys;
      i = i2, j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i, ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

void add_unique(std::vector<std::string> &out, const std::string &s) {
  if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
}

void order_columns_and_rows(Table &t) {
  std::vector<std::string> envs, settings, rest;
  for (const auto &[key, g] : t.groups) envs.push_back(key.first), settings.push_back(key.second);
  if (t.reference)
    for (const auto &[column, ids] : t.reference->columns)
      if (std::find(envs.begin(), envs.end(), column) != envs.end()) add_unique(t.envs, column);
  for (const std::string &e : envs) add_unique(t.envs, e);  // the groups' map order: by name
  for (const std::string &s : t.sweep_order)
    if (std::find(settings.begin(), settings.end(), s) != settings.end()) add_unique(t.settings, s);
  if (t.reference)
    for (const std::string &row : t.reference->rows)
      for (const std::string &s : settings)
        if (setting_key(s) == setting_key(row)) add_unique(t.settings, s);
  for (const std::string &s : settings)
    if (std::find(t.settings.begin(), t.settings.end(), s) == t.settings.end()) add_unique(rest, s);
  std::sort(rest.begin(), rest.end(), natural_less);
  t.settings.insert(t.settings.end(), rest.begin(), rest.end());
}

}  // namespace

void aggregate(Table &t) {
  for (const Run &r : t.runs) t.groups[{r.env, r.setting}].runs.push_back(&r);
  for (auto &[key, g] : t.groups) {
    std::map<long long, std::array<std::vector<double>, kMetricCount>> values;
    for (const Run *r : g.runs) {
      for (const auto &[e, v] : r->epochs) {
        for (int m = 0; m < kMetricCount; ++m) values[e][size_t(m)].push_back(v[size_t(m)]);
        ++g.runs_at[e];
      }
      const long long last = r->epochs.rbegin()->first;
      g.last_common = g.last_common < 0 ? last : std::min(g.last_common, last);
    }
    for (const auto &[e, v] : values)
      for (int m = 0; m < kMetricCount; ++m) g.epochs[e][size_t(m)] = stats(v[size_t(m)]);
    std::sort(g.runs.begin(), g.runs.end(),
              [](const Run *a, const Run *b) { return natural_less(a->label, b->label); });
  }
  order_columns_and_rows(t);
}

namespace {

// A run's training episodes per epoch (train/episode's steps): one number when every epoch ran as many, else nan.
double episodes_per_epoch(const Run &r) {
  double per = NAN, before = 0;
  long long previous = -1;
  for (const auto &[e, n] : r.episodes) {
    if (!std::isfinite(n) || e != previous + 1) return NAN;
    if (std::isfinite(per) && n - before != per) return NAN;
    per = n - before, before = n, previous = e;
  }
  return per;
}

}  // namespace

std::map<std::string, double> set_time_axis(Table &t, bool sim) {
  std::map<std::string, double> reference;
  for (Run &r : t.runs) r.time_s = r.wall_s;
  if (!sim) return reference;
  // The simulator's work per epoch must be the same in every run of an env for its time to measure the machine.
  std::map<std::string, const Run *> first;
  for (const Run &r : t.runs) {
    for (const auto &[e, v] : r.epochs) {
      const double env = r.env_s.at(e), epoch = r.epoch_s.at(e);
      if (!(env > 0) || !(epoch > 0))
        throw ConfigError("--time sim: " + r.dir + "/progress.csv epoch " + std::to_string(e) +
                          " has no positive time/env_s and time/epoch_s (got " + format_value(env) + " and " +
                          format_value(epoch) + "): its sim time cannot normalise its time");
      const auto [it, fresh] = reference.try_emplace(r.env, env);
      if (!fresh) it->second = std::min(it->second, env);
    }
    const double per = episodes_per_epoch(r);
    if (!std::isfinite(per))
      throw ConfigError("--time sim: " + r.dir + "/progress.csv: its epochs do not all run the same number of "
                        "training episodes (train/episode), so its sim time per epoch does not measure its machine");
    const auto [other, fresh] = first.try_emplace(r.env, &r);
    if (fresh) continue;
    const std::string tests = config_scalar(r.config, "train", "test_episodes");
    const std::string other_tests = config_scalar(other->second->config, "train", "test_episodes");
    if (episodes_per_epoch(*other->second) != per || other_tests != tests)
      throw ConfigError("--time sim: " + other->second->dir + " and " + r.dir + " (both " + r.env +
                        ") run different episodes per epoch (" + format_value(episodes_per_epoch(*other->second)) +
                        " and " + format_value(per) + " training, train.test_episodes '" + other_tests + "' and '" +
                        tests + "'): their sim times do not compare");
  }
  for (Run &r : t.runs) {
    double sum = 0;
    for (auto &[e, s] : r.time_s) s = sum += r.epoch_s.at(e) * reference.at(r.env) / r.env_s.at(e);
  }
  return reference;
}

double success_by(const Run &r, std::map<long long, double> Run::*axis, double x) {
  const std::map<long long, double> &at = r.*axis;
  double last = NAN, value = NAN;
  for (const auto &[e, v] : r.epochs) {
    const auto a = at.find(e);
    if (a == at.end() || !std::isfinite(a->second)) continue;
    last = a->second;
    if (a->second <= x && std::isfinite(v[0])) value = v[0];  // v[0]: test/success_rate
  }
  return last >= x ? value : NAN;
}

std::vector<CurvePoint> success_curve(const Group &group, std::map<long long, double> Run::*axis) {
  std::set<double> xs;
  for (const Run *r : group.runs)
    for (const auto &[e, x] : r->*axis)
      if (std::isfinite(x) && r->epochs.count(e)) xs.insert(x);
  std::vector<CurvePoint> curve;
  for (double x : xs) {
    std::vector<double> values;
    for (const Run *r : group.runs) values.push_back(success_by(*r, axis, x));
    const Stats st = stats(values);
    if (st.n > 0) curve.push_back({x, st});
  }
  return curve;
}

}  // namespace aacher::host
