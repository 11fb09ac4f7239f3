// What `aacher report` reads and aggregates: every run's test metrics per epoch, grouped by env (column) and
// setting (row), with the statistics over seeds. Internal to sweep/ (report.cpp, plots.cpp).
#pragma once

#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "sweep/reference.hpp"

namespace aacher::host {

struct Metric {
  const char *column;  // progress.csv column
  const char *title;   // panel / table title
  int decimals;        // in the Markdown table
  const char *name;    // in a table's header
};
inline constexpr int kMetricCount = 3;
inline constexpr Metric kMetrics[kMetricCount] = {{"test/success_rate", "Success rate", 3, "test success"},
                                                  {"test/reward", "Reward", 2, "test reward"},
                                                  {"test/mean_Q", "Mean Q", 3, "test mean Q"}};

struct Run {
  std::string dir, env, setting;
  std::string label;                                             // its folder relative to the report's DIR
  YAML::Node config;                                             // its config.yaml (null when it has none)
  std::map<long long, std::array<double, kMetricCount>> epochs;  // epoch -> metric values (nan when missing)
  std::map<long long, double> wall_s;                            // epoch -> time/total_s (nan when missing)
  std::map<long long, double> episodes;                          // epoch -> train/episode (nan when missing)
  std::map<long long, double> epoch_s;                           // epoch -> time/epoch_s (nan when missing)
  std::map<long long, double> update_s;                          // epoch -> time/agent_update_s (nan when missing)
  std::vector<std::string> machines;  // machine.txt's machines, each once, in order (empty: none recorded)
};

struct Stats {
  size_t n = 0;  // finite values
  double mean = NAN, min = NAN, max = NAN, stderr_ = NAN;  // stderr: sample standard deviation / sqrt(n), n >= 2
};
Stats stats(const std::vector<double> &xs);

struct Group {
  std::vector<const Run *> runs;        // in their labels' natural order (seed_2 before seed_10)
  std::map<long long, std::array<Stats, kMetricCount>> epochs;
  std::map<long long, size_t> runs_at;  // epoch -> runs that have a row for it
  long long last_common = -1;           // the last epoch every run reached
};

using GroupKey = std::pair<std::string, std::string>;  // env label, setting

struct Table {
  std::vector<Run> runs;
  std::map<GroupKey, Group> groups;     // (pointers into runs)
  std::vector<std::string> envs;        // column order: the reference's columns, then the rest by name
  std::vector<std::string> settings;    // row order: the sweeps', then the reference's rows, then the rest
  std::vector<std::string> sweep_order; // the settings the sweep.json files name, in their order
  std::optional<Reference> reference;   // --reference, or the one the sweeps name
};

// Every run under `dir` (a run folder or a sweep folder) and the reference table: `reference` when not empty,
// else the one the sweep.json files name. Throws ConfigError for a folder without runs, a bad sweep.json or
// config.yaml, a progress.csv without test columns, or sweeps that name different reference tables.
Table collect(const std::string &dir, const std::string &reference);

// Groups the runs, computes the statistics per epoch, and the column and row order.
void aggregate(Table &table);

// The plots (plots.cpp): per env, plot_<env>.dat and .gp in out_dir, then gnuplot draws plot_<env>.png. Throws
// std::runtime_error when gnuplot is missing or fails.
void write_plots(const Table &table, const std::string &out_dir);

}  // namespace aacher::host
