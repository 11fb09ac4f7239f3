// OUT/sweep.lock: held by the process that runs or submits a sweep's runs.
// OUT/sweep.json: the sweep and each of its runs (setting, base, seed, folder, log, overrides, action, status),
// written by the local scheduler after every change and by each Slurm submission (with the array task of every
// run). `aacher report` reads the settings and the reference table from it, `--status` the states and jobs.
#pragma once

#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "sweep/sweep.hpp"

namespace aacher::host {

std::string log_path(const SweepRun &r);  // RUN_DIR/stdout.log

// The sweep's own fields (name, file, out_dir, settings, updated, reference), without "runs".
nlohmann::json sweep_record(const SweepPlan &plan);

// A run's fields that do not change while it runs: setting, base, base_stem, seed, dir and log (relative to
// out_dir), action, ranks (when > 1) and overrides.
nlohmann::json run_record(const SweepPlan &plan, const SweepRun &r, RunState action);

std::string sweep_json_path(const SweepPlan &plan);  // OUT/sweep.json

// The runs of an existing OUT/sweep.json by their folder (as "dir" names it, relative to out_dir), and the
// top level in `sweep` when given; nothing when the file does not exist. Throws when it exists but cannot be read.
std::map<std::string, nlohmann::json> read_run_records(const SweepPlan &plan, nlohmann::json *sweep = nullptr);

// The records of runs the plan leaves out (--settings, --bases, --seeds), to keep in the sweep.json it writes.
nlohmann::json records_left_out(const SweepPlan &plan, const std::map<std::string, nlohmann::json> &records);

// A run folder relative to out_dir, as "dir" in sweep.json.
std::string relative_dir(const SweepPlan &plan, const SweepRun &r);

// One process at a time runs or submits a folder's runs: two would start the same runs twice, into the same run
// folders. Creates OUT, then holds an flock() on OUT/sweep.lock, which ends with the process however it ends, so
// a killed sweep leaves no stale lock. Throws, naming the holder's pid, when another process holds it.
class FolderLock {
 public:
  explicit FolderLock(const std::string &out_dir);
  ~FolderLock();
  FolderLock(const FolderLock &) = delete;
  FolderLock &operator=(const FolderLock &) = delete;

 private:
  int fd_ = -1;
};

}  // namespace aacher::host
