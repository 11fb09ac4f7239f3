// `aacher sweep --slurm`: the batch script of a sweep's runs, and what Slurm says about a sweep's array tasks
// (which runs are still queued, and for --status).
#pragma once

#include <map>
#include <set>
#include <string>
#include <vector>

#include "sweep/sweep.hpp"

namespace aacher::host {

// The batch script of the runs `indices` of the plan (docs/sweeps.md): #SBATCH lines with every value quoted for
// sbatch, then a bash case over the array task id with each run's folder and `aacher train` arguments quoted for
// bash. Throws ConfigError, naming the field and the value, when a name, path or option it would hold has a
// control character (a newline would start a command of its own on the cluster) or an option is malformed.
std::string batch_script(const SweepPlan &plan, const SlurmOptions &options, const std::string &binary,
                         const std::vector<size_t> &indices, const std::string &cwd);

struct SlurmTask {
  std::string state;   // PENDING, RUNNING, COMPLETING, ...; from sacct also CANCELLED, TIMEOUT, FAILED, ...
  std::string detail;  // squeue's reason (Resources, BeginTime), or sacct's exit code (0:15)
};

// squeue's list of this user's array tasks, by "JOB_TASK". False, with `why`, when squeue is missing or fails.
bool queued_tasks(std::map<std::string, SlurmTask> &out, std::string &why);

// sacct's records of the tasks of `jobs` (array job ids), by "JOB_TASK". False, with `why`, when sacct is missing
// or cannot answer (a cluster without accounting storage).
bool accounted_tasks(const std::set<std::string> &jobs, std::map<std::string, SlurmTask> &out, std::string &why);

// "12_3" -> "12".
std::string array_job_of(const std::string &task);

}  // namespace aacher::host
