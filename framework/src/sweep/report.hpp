// `aacher report DIR`: every progress.csv under DIR (a run or a sweep) aggregated per env, setting and epoch into
// summary.csv, summary.md and plot_<env>.png (format and naming: docs/sweeps.md).
#pragma once

#include <string>
#include <vector>

#include "common/text.hpp"

namespace aacher::host {

struct ReportOptions {
  std::string dir;        // a run folder or a sweep folder (searched recursively for progress.csv)
  long long epoch = -1;   // the table's epoch as progress.csv counts it (from 0); -1: the last
  std::string out_dir;    // "": dir
  bool plots = true;      // false: tables only (no gnuplot needed)
  std::string reference;  // a reference table to show beside the cells; "": the one the sweeps name, if any
  std::vector<double> reach = {0.5, 0.9};  // a table per rate: each cell's first epoch at that test success or more
  std::vector<std::string> windows;  // "FIRST-LAST" each: a table of test success averaged over those epochs
  std::vector<long long> budgets;  // a table per number: each seed's test success after that many training episodes
  std::string baseline;   // a setting: the update time's ratio to its, per env; "": no ratio
  bool per_env = false;    // also one table per env: a column per setting, a row per measure
  bool per_run = false;    // also one table with a row per run: epochs, windows, best, first at each rate, times
  bool per_epoch = false;  // also a table per metric with a row per run and a column per epoch
};

// Returns the exit code (0). Throws ConfigError for a bad folder, epoch or reference table, std::runtime_error
// when gnuplot is missing or fails (summary.csv and summary.md are written first).
int run_report(const ReportOptions &options);

}  // namespace aacher::host
