#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "aacher/file_io.hpp"
#include "common/config_error.hpp"
#include "common/log.hpp"
#include "run/checkpoint.hpp"
#include "run/overlap.hpp"
#include "run/train.hpp"

namespace fs = std::filesystem;

namespace aacher::host {

SyncProbe sync_probe(TrainRun &run) {
  return {run.session.agent, &run.session.envs->layout(), &run.eps, run.inputs.seed, run.inputs.agent_id};
}

namespace {

// The run's checks against a checkpoint's host state: each mismatch is named.
void check_state_matches(const HostState &st, const TrainRun &run, const std::string &where) {
  const ExperimentInputs &in = run.inputs;
  const GoalLayout &L = run.session.envs->layout();
  auto refuse = [&](const std::string &what) {
    throw std::runtime_error("cannot resume from " + where + ": " + what);
  };
  if (st.env_id != in.env_id) refuse("it was written for env '" + st.env_id + "', this config uses '" + in.env_id + "'");
  if (st.agent_id != in.agent_id)
    refuse("it was written by agent '" + st.agent_id + "', this config uses '" + in.agent_id + "'");
  if (st.obs_dim != L.obs_dim || st.goal_dim != L.goal_dim || st.action_dim != L.action_dim ||
      st.max_episode_steps != L.max_episode_steps)
    refuse("the env spec differs (obs/goal/action/T " + std::to_string(st.obs_dim) + "/" +
           std::to_string(st.goal_dim) + "/" + std::to_string(st.action_dim) + "/" +
           std::to_string(st.max_episode_steps) + " there, " + std::to_string(L.obs_dim) + "/" +
           std::to_string(L.goal_dim) + "/" + std::to_string(L.action_dim) + "/" +
           std::to_string(L.max_episode_steps) + " now)");
  if (st.seed != in.seed) refuse("it used seed " + std::to_string(st.seed) + ", this config " + std::to_string(in.seed));
  if (st.workers != run.workers.size)
    refuse("it ran on " + std::to_string(st.workers) + " workers, this run has " + std::to_string(run.workers.size));
  if (st.episodes_per_cycle != run.cfg.episodes_per_cycle || st.cycles != run.cfg.cycles)
    refuse("train.episodes_per_cycle/cycles differ (" + std::to_string(st.episodes_per_cycle) + "/" +
           std::to_string(st.cycles) + " there)");
}

// Restores this worker's agent from checkpoint `stem` and returns its host state, or returns false with `why`
// set when the checkpoint is damaged (a corrupt or truncated state or agent file, a missing one, or a file the
// agent refuses). A checkpoint of another run (env, agent, seed, spec, workers) is an error, not damage: throws.
bool restore(TrainRun &run, const std::string &stem, HostState &st, std::string &why) {
  const std::string where = (fs::path(checkpoints_dir(run.run_dir)) / stem).string();
  try {
    st = load_checkpoint(run.run_dir, stem);
  } catch (const std::exception &e) {
    why = e.what();
    return false;
  }
  check_state_matches(st, run, where);
  const std::string file = run.workers.rank == 0 ? st.agent_file : worker_agent_file(stem, run.workers);
  const std::string agent_path = (fs::path(checkpoints_dir(run.run_dir)) / file).string();
  if (run.workers.rank != 0 && !fs::exists(agent_path)) {
    why = "'" + agent_path + "' is missing (every worker restores its own agent file, saved beside rank 0's; the "
          "run folder must be on a file system all ranks share)";
    return false;
  }
  aacher_agent *agent = run.session.agent;
  if (agent->load(agent, agent_path.c_str()) != AACHER_OK) {
    why = "'" + agent_path + "': " + agent_error(*agent, "load");
    return false;
  }
  return true;
}

// Continues from the newest checkpoint of `candidates` (resume_candidates()) that is intact on every worker; each
// damaged one is named in a warning. Every worker restores its own agent file (worker_agent_file()).
void resume_from(TrainRun &run, const std::vector<std::string> &candidates, const std::string &csv_path) {
  HostState st;
  std::string used, damaged;
  for (const std::string &stem : candidates) {
    std::string why;
    const bool ok = restore(run, stem, st, why);
    const int64_t failed = run.workers.failures(ok);  // all workers continue from the same epoch
    if (ok && failed == 0) {
      used = stem;
      break;
    }
    if (why.empty()) why = "its agent file was refused on " + std::to_string(failed) + " other worker(s)";
    log_warn("--resume: checkpoint '" + stem + "' of '" + run.run_dir + "' cannot be used: " + why);
    damaged += (damaged.empty() ? "" : "; ") + stem + ": " + why;
  }
  if (used.empty())
    throw std::runtime_error("cannot resume '" + run.run_dir + "': no checkpoint is intact (" + damaged + ")");
  if (used != candidates.front())
    log_warn("--resume: continuing from the older checkpoint '" + used + "' instead of '" + candidates.front() +
             "'; the epochs after it are run again");
  if (st.config_hash != config_fingerprint(run.inputs.resolved_yaml))
    log_warn("--resume: the config differs from the one '" + run.run_dir +
             "' was started with (--set/--threads?); the results will differ from an uninterrupted run");
  run.start_epoch = st.epoch + 1;
  run.train_episodes = st.train_episodes;
  run.train_batches = st.train_batches;
  run.total_before = st.total_time_s;
  if (run.workers.writes()) run.csv.resume(csv_path, static_cast<size_t>(run.start_epoch));
  log_info("resuming '" + run.run_dir + "' after epoch " + std::to_string(st.epoch + 1) + "/" +
           std::to_string(run.cfg.epochs) + " (its progress.csv row epoch=" + std::to_string(st.epoch) + ")");
}

// A fresh start (rank 0): an earlier run in the folder is replaced.
void start_afresh(TrainRun &run, bool resume, const std::string &csv_path) {
  if (!resume && (fs::exists(fs::path(checkpoints_dir(run.run_dir)) / "latest") || fs::exists(csv_path)))
    log_warn("replacing the earlier run in '" + run.run_dir + "'");
  clear_checkpoints(run.run_dir);
  write_file_atomic((fs::path(run.run_dir) / "config.yaml").string(), run.inputs.resolved_yaml);
  run.csv.create(csv_path);
}

// The CPU this process runs on, in one line: wall times and the timing columns compare only on one machine.
std::string machine_description(const Workers &w) {
  std::map<std::string, std::string> field;
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line) && !line.empty();) {  // the first processor's block
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    auto trim = [](std::string t) {
      t.erase(0, t.find_first_not_of(" \t"));
      t.erase(t.find_last_not_of(" \t") + 1);
      return t;
    };
    field[trim(line.substr(0, colon))] = trim(line.substr(colon + 1));
  }
  std::string d = field.count("model name") ? field["model name"] : "unknown CPU";
  if (field.count("cpu family") && field.count("model"))
    d += " (family " + field["cpu family"] + ", model " + field["model"] + ")";
  if (const unsigned n = std::thread::hardware_concurrency(); n > 0) d += ", " + std::to_string(n) + " CPUs";
  std::istringstream flags(field["flags"]);
  std::vector<std::string> has{std::istream_iterator<std::string>(flags), {}};
  for (const char *x : {"avx2", "avx512f", "avx512_bf16"})  // what the agents' kernels choose between
    if (std::find(has.begin(), has.end(), x) != has.end()) d += std::string(", ") + x;
  if (w.size > 1) d += ", rank 0 of " + std::to_string(w.size);
  return d;
}

// machine.txt: one line per start or resume, "epoch E: <machine>", E the first epoch that process ran.
void record_machine(const TrainRun &run, bool fresh) {
  const std::string path = (fs::path(run.run_dir) / "machine.txt").string();
  std::string text = !fresh && fs::is_regular_file(path) ? read_file(path) : "";
  if (!text.empty() && text.back() != '\n') text += '\n';
  write_file_atomic(path,
                    text + "epoch " + std::to_string(run.start_epoch) + ": " + machine_description(run.workers) + "\n");
}

void log_plan(const TrainRun &run) {
  const GoalLayout &L = run.session.envs->layout();
  const TrainConfig &c = run.cfg;
  log_info("train: env '" + run.inputs.env_id + "' (obs " + std::to_string(L.obs_dim) + ", goal " +
           std::to_string(L.goal_dim) + ", action " + std::to_string(L.action_dim) + ", T " +
           std::to_string(L.max_episode_steps) + "), agent '" + run.inputs.agent_id + "', " + std::to_string(c.epochs) +
           " epochs x " + std::to_string(c.cycles) + " cycles x " + std::to_string(c.episodes_per_cycle) +
           " episodes, " + std::to_string(c.batches_per_cycle) + " batches per cycle, run folder '" + run.run_dir +
           "'");
}

// What aacher itself puts in a run folder (and the sweep's stdout.log): a folder holding only these, or nothing,
// is a run folder or the remains of a start that was cut short.
bool is_run_file(const std::string &name) {
  for (const char *own : {"config.yaml", "progress.csv", "log.txt", "machine.txt", "checkpoints", "stdout.log",
                          "hardware_eval.csv"})
    if (name == own) return true;
  return name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0;  // write_file_atomic's, left by a kill
}

}  // namespace

void check_run_dir(const std::string &run_dir) {
  if (run_dir.empty()) throw ConfigError("run_dir is empty");
  std::error_code ec;
  const fs::path real = fs::weakly_canonical(fs::absolute(run_dir, ec), ec);
  auto refuse = [&](const std::string &why) {
    throw ConfigError("run_dir '" + run_dir + "'" + (real.string() != run_dir ? " (" + real.string() + ")" : "") +
                      ": " + why + "; name a folder of its own for the run, e.g. runs/NAME");
  };
  if (real == real.root_path()) refuse("it is the root of the file system");
  if (const char *home = std::getenv("HOME"); home && *home && fs::equivalent(real, fs::path(home), ec))
    refuse("it is the home folder");
  const fs::path checkpoints = real / "checkpoints";
  if (fs::is_symlink(checkpoints, ec))
    refuse("its checkpoints/ is a symbolic link, which aacher never follows (it deletes and replaces files in "
           "checkpoints/): make it a folder");
  if (!fs::is_directory(real, ec)) return;  // created as a run folder
  if (fs::exists(real / "config.yaml", ec)) return;
  std::vector<std::string> others;
  for (const auto &e : fs::directory_iterator(real, ec)) {
    const std::string name = e.path().filename().string();
    if (!is_run_file(name)) others.push_back(name);
  }
  if (others.empty()) return;
  std::sort(others.begin(), others.end());
  if (others.size() > 3) others.resize(3), others.push_back("...");
  std::string list;
  for (const std::string &o : others) list += (list.empty() ? "" : ", ") + o;
  refuse("it is a folder that holds other files than a run's (" + list + ") and no config.yaml");
}

void open_run(TrainRun &run, bool resume) {
  check_run_dir(run.run_dir);  // before anything is written
  const std::string csv_path = (fs::path(run.run_dir) / "progress.csv").string();
  if (resume && !fs::is_directory(run.run_dir))
    throw std::runtime_error("--resume: run folder '" + run.run_dir + "' does not exist");
  if (run.workers.writes()) {
    fs::create_directories(fs::path(run.run_dir) / "checkpoints");
    add_log_file((fs::path(run.run_dir) / "log.txt").string());
  }
  std::vector<std::string> candidates;
  if (resume) {
    std::string note;
    candidates = resume_candidates(run.run_dir, note);
    if (!note.empty() && !candidates.empty()) log_warn("--resume: " + note + "; looking at every checkpoint kept");
    if (candidates.empty())
      log_warn("--resume: '" + run.run_dir + "' has no complete checkpoint; starting from epoch 0");
  }
  start_session(run.inputs, run.cfg, run.workers, run.session);
  if (run.cfg.overlapped)  // refused before anything in the folder changes
    run.snapshot = &policy_snapshot(*run.session.agent, run.inputs.agent_id, run.workers,
                                    !run.inputs.hardware.env_id.empty() && run.inputs.hardware.share > 0);
  if (!candidates.empty())
    resume_from(run, candidates, csv_path);
  else if (run.workers.writes())
    start_afresh(run, resume, csv_path);
  if (run.workers.writes() && run.start_epoch < run.cfg.epochs) record_machine(run, candidates.empty());
  log_plan(run);
}

void save_epoch(TrainRun &run, int64_t epoch, double total_s) {
  const Workers &w = run.workers;
  if (run.cfg.sync_check_every > 0) check_in_sync(w, sync_probe(run), run.train_batches, "before the checkpoint");
  const std::string stem = checkpoint_stem(epoch);
  const fs::path dir = checkpoints_dir(run.run_dir);
  if (!w.writes()) fs::create_directories(dir);
  const std::string agent_path = (dir / worker_agent_file(stem, w)).string();
  aacher_agent *agent = run.session.agent;
  const bool saved = agent->save(agent, agent_path.c_str(), run.cfg.save_replay ? AACHER_SAVE_REPLAY : 0) == AACHER_OK;
  // Committed only when every worker's file is in place; otherwise `latest` keeps naming the last good one.
  const int64_t failed = w.failures(saved);
  if (!saved) throw std::runtime_error(agent_error(*agent, "save"));
  if (failed > 0)
    throw std::runtime_error("checkpoint of epoch " + std::to_string(epoch) + " not committed: the agent's save() "
                             "failed on " + std::to_string(failed) + " other worker(s)");
  if (!w.writes()) return;
  const GoalLayout &L = run.session.envs->layout();
  HostState st;
  st.epoch = epoch;
  st.seed = run.inputs.seed;
  st.workers = w.size;
  st.env_id = run.inputs.env_id;
  st.agent_id = run.inputs.agent_id;
  st.obs_dim = L.obs_dim;
  st.goal_dim = L.goal_dim;
  st.action_dim = L.action_dim;
  st.max_episode_steps = L.max_episode_steps;
  st.episodes_per_cycle = run.cfg.episodes_per_cycle;
  st.cycles = run.cfg.cycles;
  st.config_hash = config_fingerprint(run.inputs.resolved_yaml);
  st.train_episodes = run.train_episodes;
  st.train_batches = run.train_batches;
  st.total_time_s = total_s;
  st.agent_file = stem + ".agent";
  commit_checkpoint(run.run_dir, st);
}

}  // namespace aacher::host
