// `aacher sweep SWEEP.yaml --status`: where each run of a sweep stands, local or on Slurm. A run folder with every
// epoch is done whatever else says so; for the rest the Slurm queue (squeue), then Slurm's accounting (sacct),
// then the state sweep.json last recorded decide.
#include <cstdio>
#include <filesystem>

#include "common/text.hpp"
#include "sweep/record.hpp"
#include "sweep/slurm.hpp"
#include "sweep/sweep.hpp"

namespace fs = std::filesystem;

namespace aacher::host {
namespace {

// "2/5 epochs" from the run folder ("-" before it started).
std::string epochs_text(const std::string &dir) {
  if (!fs::is_regular_file(fs::path(dir) / "config.yaml")) return "-";
  const RunEpochs e = run_epochs(dir);
  return std::to_string(e.done) + "/" + (e.total ? std::to_string(e.total) : "?") + " epochs";
}

struct RunStatus {
  std::string state;   // done, running, failed, pending
  std::string detail;  // where it comes from
};

struct Slurm {
  bool queue_ok = false, acct_ok = false;
  std::string queue_why;
  std::map<std::string, SlurmTask> queue, acct;
};

RunStatus slurm_status(const std::string &task, const Slurm &slurm, bool started) {
  const std::string job = "Slurm job " + task;
  if (const auto q = slurm.queue.find(task); q != slurm.queue.end()) {
    const std::string &st = q->second.state;
    const bool runs = st == "RUNNING" || st == "COMPLETING" || st == "CONFIGURING";
    return {runs ? "running" : "pending", job + " " + st + (runs || q->second.detail.empty() ? "" : " (" + q->second.detail + ")")};
  }
  if (const auto a = slurm.acct.find(task); a != slurm.acct.end()) {
    const std::string &st = a->second.state;
    if (st == "RUNNING" || st == "PENDING" || st == "REQUEUED") return {st == "RUNNING" ? "running" : "pending", job + " " + st};
    return {"failed", job + " " + st + " (exit " + a->second.detail + "), not done: submit the sweep again to resume it"};
  }
  if (slurm.queue_ok)
    return {"failed", job + " is no longer queued and the run is not done: submit the sweep again to resume it"};
  return {started ? "running" : "pending", job + " (" + slurm.queue_why + ": guessed from the run folder)"};
}

RunStatus run_status(const SweepRun &r, const nlohmann::json *rec, const Slurm &slurm) {
  if (run_state(r.dir) == RunState::done) return {"done", ""};
  const bool started = fs::exists(log_path(r));
  if (rec && rec->contains("slurm_job")) return slurm_status((*rec)["slurm_job"].get<std::string>(), slurm, started);
  const std::string recorded = rec ? rec->value("status", "") : "";
  if (recorded == "running" || recorded == "pending") return {recorded, "local sweep"};
  if (recorded == "failed" || recorded == "interrupted")
    return {"failed", "local sweep: " + recorded + (rec->contains("reason") ? ", " + (*rec)["reason"].get<std::string>() : "") +
                          "; start the sweep again to resume it"};
  return {started ? "failed" : "pending", started ? "started, not done, and no sweep records it as running" : ""};
}

}  // namespace

int sweep_status(const SweepOptions &o) {
  const SweepPlan plan = load_sweep(o);
  const std::map<std::string, nlohmann::json> records = read_run_records(plan);
  std::set<std::string> jobs;
  for (const auto &[dir, r] : records)
    if (r.contains("slurm_job")) jobs.insert(array_job_of(r["slurm_job"].get<std::string>()));
  Slurm slurm;
  std::string acct_why;
  if (!jobs.empty()) {
    slurm.queue_ok = queued_tasks(slurm.queue, slurm.queue_why);
    slurm.acct_ok = accounted_tasks(jobs, slurm.acct, acct_why);
  }
  std::vector<RunStatus> statuses;
  std::map<std::string, size_t> counts = {{"done", 0}, {"running", 0}, {"failed", 0}, {"pending", 0}};
  for (const SweepRun &r : plan.runs) {
    const auto rec = records.find(relative_dir(plan, r));
    statuses.push_back(run_status(r, rec == records.end() ? nullptr : &rec->second, slurm));
    ++counts[statuses.back().state];
  }
  std::printf("%s: %s in %s: %zu done, %zu running, %zu failed, %zu pending\n", plan.name.c_str(),
              count_text(plan.runs.size(), "run").c_str(), plan.out_dir.c_str(), counts["done"], counts["running"],
              counts["failed"], counts["pending"]);
  for (size_t k = 0; k < plan.runs.size(); ++k) {
    const SweepRun &r = plan.runs[k];
    const RunStatus &s = statuses[k];
    std::printf("%-8s %s  %s%s\n", s.state.c_str(), relative_dir(plan, r).c_str(), epochs_text(r.dir).c_str(),
                s.detail.empty() ? "" : ("  " + s.detail).c_str());
  }
  if (!jobs.empty() && !slurm.queue_ok) std::printf("note: %s\n", slurm.queue_why.c_str());
  if (!jobs.empty() && !slurm.acct_ok) std::printf("note: %s\n", acct_why.c_str());
  return 0;
}

}  // namespace aacher::host
