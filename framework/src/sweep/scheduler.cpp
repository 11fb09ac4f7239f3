// `aacher sweep`'s scheduler: the plan's runs as child processes, --jobs at a time, sweep.json kept current, a
// live status line with an ETA, and SIGINT/SIGTERM forwarded to the runs (escalated when they outlive it).
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "aacher/file_io.hpp"
#include "common/clock.hpp"
#include "common/config_error.hpp"
#include "common/text.hpp"
#include "sweep/child.hpp"
#include "sweep/record.hpp"
#include "sweep/sweep.hpp"

namespace fs = std::filesystem;

namespace aacher::host {
namespace {

enum class Status { pending, running, done, failed, interrupted };

const char *status_name(Status s) {
  switch (s) {
    case Status::pending: return "pending";
    case Status::running: return "running";
    case Status::done: return "done";
    case Status::failed: return "failed";
    case Status::interrupted: return "interrupted";
  }
  return "?";
}

std::vector<std::string> train_argv(const std::string &binary, const SweepRun &r, RunState state) {
  std::vector<std::string> a = {binary};
  for (std::string &arg : train_args(r, state)) a.push_back(std::move(arg));
  return a;
}

// The last n lines of a file ("" when it cannot be read).
std::string last_lines(const std::string &path, size_t n) {
  std::string text;
  try {
    text = read_file(path);
  } catch (const std::exception &) {
    return "";
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  size_t pos = text.size();
  for (size_t k = 0; k < n && pos != std::string::npos && pos > 0; ++k) pos = text.rfind('\n', pos - 1);
  return pos == std::string::npos ? text : text.substr(pos + 1);
}

struct Slot {
  const SweepRun *run = nullptr;
  RunState action = RunState::start;
  Status status = Status::pending;
  pid_t pid = -1;
  Clock::time_point started;
  double wall_s = -1;
  int exit_code = -1, signal = 0;
  std::string reason;  // why it failed, when not an exit code
  RunEpochs at_start, epochs;  // the folder's epochs when this sweep started the run, and when last looked at
  double last_epoch_s = 0;     // when its latest epoch appeared, in seconds after the start
  Clock::time_point looked;    // when its folder was last read
  std::string what() const { return run->setting + " / " + run->base_stem + " / seed " + std::to_string(run->seed); }
};

// The live summary on stderr: redrawn with '\r' on a terminal, one line per change otherwise.
class StatusLine {
 public:
  StatusLine() : tty_(::isatty(STDERR_FILENO) == 1) {}
  void show(const std::string &counts, const std::string &eta) {
    if (tty_) {
      if (shown_ && counts + eta == last_) return;  // redraw only what changed
      std::fprintf(stderr, "\r\033[K%s%s", counts.c_str(), eta.c_str());
      shown_ = true;
      last_ = counts + eta;
    } else if (counts != last_) {
      std::fprintf(stderr, "%s%s\n", counts.c_str(), eta.c_str());
      last_ = counts;
    }
    std::fflush(stderr);
  }
  void say(const std::string &line) {
    if (tty_ && shown_) std::fprintf(stderr, "\r\033[K");
    shown_ = false;
    std::fprintf(stderr, "aacher sweep: %s\n", line.c_str());
    std::fflush(stderr);
    if (tty_) last_.clear();
  }
  void end() {
    if (tty_ && shown_) std::fprintf(stderr, "\n");
    shown_ = false;
  }

 private:
  bool tty_;
  bool shown_ = false;
  std::string last_;
};

// `others`: the earlier records of runs this plan leaves out (--settings, --bases, --seeds), kept as they were.
nlohmann::json sweep_json(const SweepPlan &plan, const std::vector<Slot> &slots, int jobs,
                          const nlohmann::json &others) {
  nlohmann::json runs = nlohmann::json::array();
  for (const Slot &s : slots) {
    nlohmann::json j = run_record(plan, *s.run, s.action);
    j["status"] = status_name(s.status);
    if (s.exit_code >= 0) j["exit_code"] = s.exit_code;
    if (s.signal) j["signal"] = s.signal;
    if (s.wall_s >= 0) j["wall_s"] = s.wall_s;
    if (!s.reason.empty()) j["reason"] = s.reason;
    runs.push_back(j);
  }
  for (const nlohmann::json &r : others) runs.push_back(r);
  nlohmann::json j = sweep_record(plan);
  j["jobs"] = jobs;
  j["runs"] = runs;
  return j;
}

// A running sweep: its runs' slots and what the loop in run_sweep() needs between its steps.
struct Scheduler {
  Scheduler(const SweepPlan &p, const SweepOptions &options, std::string aacher)
      : plan(p), o(options), binary(std::move(aacher)), slots(p.runs.size()) {}

  const SweepPlan &plan;
  const SweepOptions &o;
  std::string binary;
  std::vector<Slot> slots;
  StatusLine line;
  std::string json_path;
  nlohmann::json others = nlohmann::json::array();
  bool json_warned = false;
  int stop_signal = 0;             // the SIGINT/SIGTERM that stops the sweep, or 0
  Clock::time_point stopped_at;
  int escalated = 0;               // 1: SIGTERM sent after the grace time, 2: SIGKILL too
  size_t next = 0;                 // the next slot to start

  size_t count(Status st) const {
    return size_t(std::count_if(slots.begin(), slots.end(), [&](const Slot &s) { return s.status == st; }));
  }

  // sweep.json, rewritten after every change (a failure to write it is said once, not fatal).
  void save() {
    try {
      write_file_atomic(json_path, sweep_json(plan, slots, o.jobs, others).dump(2) + "\n");
    } catch (const std::exception &e) {
      if (!json_warned) line.say(std::string("warning: ") + e.what());
      json_warned = true;
    }
  }

  // Each running run's epochs, read from its folder every few seconds (a row is an epoch).
  void look_at_runs() {
    for (Slot &s : slots) {
      if (s.status != Status::running || seconds_since(s.looked) < 2) continue;
      s.looked = Clock::now();
      const RunEpochs e = run_epochs(s.run->dir);
      if (e.done > s.epochs.done) s.last_epoch_s = seconds_since(s.started);
      s.epochs = e;
    }
  }

  double eta_s() const {
    std::vector<RunClock> runs;
    for (const Slot &s : slots) {
      RunClock r;
      r.at_start = s.at_start;
      r.now = s.epochs;
      if (s.status == Status::pending) {
        r.state = RunClock::State::pending;
      } else if (s.status == Status::running) {
        r.state = RunClock::State::running;
        r.seconds = seconds_since(s.started);
        r.last_epoch_s = s.last_epoch_s;
      } else if (s.status == Status::done && s.wall_s >= 0) {
        r.state = RunClock::State::finished;
        r.seconds = s.wall_s;
      } else {
        continue;  // done before this sweep, failed or interrupted: nothing left, nothing timed
      }
      runs.push_back(r);
    }
    return sweep_eta_s(runs, o.jobs);
  }

  void show() {
    const size_t running = count(Status::running), pending = count(Status::pending);
    std::vector<std::string> at;  // the running runs' epochs, "28/50", where their config says how many
    for (const Slot &s : slots)
      if (s.status == Status::running && s.epochs.total && at.size() < 4)
        at.push_back(std::to_string(s.epochs.done) + "/" + std::to_string(s.epochs.total));
    if (at.size() == 4 && running > 4) at.push_back("...");
    std::string counts = "[" + plan.name + "] " + std::to_string(count(Status::done)) + "/" +
                         std::to_string(slots.size()) + " done, " + std::to_string(running) + " running" +
                         (at.empty() ? "" : " (" + join(at) + " epochs)") + ", " +
                         std::to_string(count(Status::failed)) + " failed, " + std::to_string(pending) + " pending";
    if (count(Status::interrupted)) counts += ", " + std::to_string(count(Status::interrupted)) + " interrupted";
    const bool going = (running || pending) && !stop_signal;
    line.show(counts, going ? " | ETA " + duration_text(eta_s()) : "");
  }

  void start_pending() {
    while (!stop_signal && count(Status::running) < size_t(o.jobs) && next < slots.size()) {
      Slot &s = slots[next++];
      if (s.status != Status::pending) continue;
      std::string error;
      s.pid = spawn(train_argv(binary, *s.run, s.action), s.run->dir, error);
      s.started = s.looked = Clock::now();
      if (s.pid < 0) {
        s.status = Status::failed;
        s.reason = error;
        line.say("FAILED to start " + s.what() + ": " + error);
      } else {
        s.status = Status::running;
      }
      save();
    }
  }

  void signal_runs(int sig) {
    for (const Slot &s : slots)
      if (s.status == Status::running) signal_child(s.pid, sig);
  }

  // Waits up to 100 ms for SIGINT/SIGTERM and forwards it; a run that outlives the forwarded signal (it catches
  // or ignores it) gets SIGTERM after stop_grace_s, then SIGKILL after three times as long.
  void take_signals(SignalGuard &signals) {
    if (const int sig = signals.wait(100)) {
      if (!stop_signal) {
        line.say(std::string(sig == SIGINT ? "SIGINT" : "SIGTERM") + ": stopping the " +
                 std::to_string(count(Status::running)) + " running runs; start the sweep again to resume them");
        stopped_at = Clock::now();
      }
      stop_signal = sig;
      signal_runs(sig);
    }
    if (!stop_signal || !count(Status::running) || escalated >= 2) return;
    const double waited = seconds_since(stopped_at);
    const int next_sig = escalated == 0 ? SIGTERM : SIGKILL;
    if (waited <= o.stop_grace_s * (escalated == 0 ? 1 : 3)) return;
    line.say(count_text(count(Status::running), "run") + " still running " + duration_text(waited) +
             " after the signal: sending " + (next_sig == SIGTERM ? "SIGTERM" : "SIGKILL"));
    signal_runs(next_sig);
    ++escalated;
  }

  // A run that ended: done only when it exited 0 with every epoch in its progress.csv.
  void finish(Slot &s, pid_t r, int st) {
    s.wall_s = seconds_since(s.started);
    s.epochs = run_epochs(s.run->dir);
    if (r < 0) {
      s.status = Status::failed;
      s.reason = std::string("waitpid: ") + std::strerror(errno);
    } else if (WIFEXITED(st)) {
      s.exit_code = WEXITSTATUS(st);
      if (s.exit_code == 0 && s.epochs.complete()) {
        s.status = Status::done;
      } else if (s.exit_code == 0) {
        s.status = Status::failed;
        s.reason = "exited 0 but its progress.csv does not have every epoch of its config.yaml";
      } else {
        s.status = stop_signal ? Status::interrupted : Status::failed;
      }
    } else {
      s.signal = WIFSIGNALED(st) ? WTERMSIG(st) : 0;
      s.status = stop_signal ? Status::interrupted : Status::failed;
    }
    if (s.status == Status::failed) say_failed(s);
    save();
  }

  // "FAILED <run> (why, time); log: ..." and the log's last three lines, indented.
  void say_failed(const Slot &s) {
    const std::string why = !s.reason.empty() ? s.reason
                            : s.signal        ? "killed by signal " + std::to_string(s.signal)
                                              : "exit code " + std::to_string(s.exit_code);
    std::string msg = "FAILED " + s.what() + " (" + why + ", " + duration_text(s.wall_s) + "); log: " + log_path(*s.run);
    const std::string tail = last_lines(log_path(*s.run), 3);
    for (size_t start = 0; start < tail.size();) {
      const size_t nl = std::min(tail.find('\n', start), tail.size());
      msg += "\n    " + tail.substr(start, nl - start);
      start = nl + 1;
    }
    line.say(msg);
  }

  void reap() {
    for (Slot &s : slots) {
      if (s.status != Status::running) continue;
      int st = 0;
      const pid_t r = ::waitpid(s.pid, &st, WNOHANG);
      if (r == 0 || (r < 0 && errno == EINTR)) continue;
      finish(s, r, st);
    }
  }

  // The closing lines; the exit code.
  int summary(size_t earlier) {
    const size_t failed = count(Status::failed), done = count(Status::done);
    if (stop_signal) {
      line.say(std::string("stopped by ") + (stop_signal == SIGINT ? "SIGINT" : "SIGTERM") + ": " +
               std::to_string(done) + " done, " + std::to_string(count(Status::interrupted)) + " interrupted, " +
               std::to_string(count(Status::pending)) + " not started; run the same command again to continue");
      return 128 + stop_signal;
    }
    std::string text = plan.name + ": " + count_text(slots.size(), "run") + ", " + std::to_string(done) + " done (" +
                       std::to_string(earlier) + " earlier), " + std::to_string(failed) + " failed";
    for (const Slot &s : slots)
      if (s.status == Status::failed) text += "\n  failed: " + s.run->dir + "  (log: " + log_path(*s.run) + ")";
    line.say(text + "\n  status of every run: " + json_path);
    return failed ? 1 : 0;
  }
};

}  // namespace

double sweep_eta_s(const std::vector<RunClock> &runs, int jobs) {
  using State = RunClock::State;
  // The seconds per epoch of each run that finished one in this sweep, and the epoch counts configs give.
  auto timed = [](const RunClock &r) { return r.now.done > r.at_start.done ? r.now.done - r.at_start.done : 0; };
  auto own_rate = [&](const RunClock &r) {
    return (r.state == State::finished ? r.seconds : r.last_epoch_s) / double(timed(r));
  };
  double rate = 0, total = 0;
  size_t rated = 0, totalled = 0, left_runs = 0;
  for (const RunClock &r : runs) {
    if (r.state != State::pending && timed(r)) rate += own_rate(r), ++rated;
    if (r.now.total) total += double(r.now.total), ++totalled;
    if (r.state != State::finished) ++left_runs;
  }
  if (!left_runs) return 0;
  if (!rated || !totalled) return -1;
  rate /= double(rated);
  total /= double(totalled);
  double left = 0;
  for (const RunClock &r : runs) {
    if (r.state == State::finished) continue;
    const double epochs = std::max(0.0, (r.now.total ? double(r.now.total) : total) - double(r.now.done));
    const bool own = r.state == State::running && timed(r);
    // A running run is partway into its next epoch: the time since its last one (or its start) is spent.
    const double spent = r.state != State::running ? 0 : own ? r.seconds - r.last_epoch_s : r.seconds;
    left += std::max(0.0, (own ? own_rate(r) : rate) * epochs - spent);
  }
  return left / double(std::min(size_t(std::max(1, jobs)), left_runs));
}

int run_sweep(const SweepOptions &o) {
  if (o.jobs < 1) throw ConfigError("--jobs " + std::to_string(o.jobs) + ": expected at least 1");
  const SweepPlan plan = load_sweep(o);
  for (const SweepRun &r : plan.runs)
    if (r.ranks > 1)
      throw ConfigError(o.file + ": setting '" + r.setting + "' has ranks: " + std::to_string(r.ranks) +
                        ": MPI runs start under srun, with --slurm; a local sweep runs one process per run");
  Scheduler sch(plan, o, aacher_executable(o.aacher_binary));
  size_t n[3] = {0, 0, 0};  // start, resume, done
  for (size_t k = 0; k < plan.runs.size(); ++k) {
    Slot &s = sch.slots[k];
    s.run = &plan.runs[k];
    s.action = run_state(s.run->dir);
    if (s.action == RunState::done) s.status = Status::done;
    if (s.action != RunState::start) s.at_start = s.epochs = run_epochs(s.run->dir);
    ++n[int(s.action)];
  }
  const std::string intro = plan.name + ": " + count_text(sch.slots.size(), "run") + " (" + std::to_string(n[2]) +
                            " already done, " + std::to_string(n[1]) + " to resume, " + std::to_string(n[0]) +
                            " to start), " + std::to_string(o.jobs) + " at a time, into " + plan.out_dir;
  if (o.dry_run) {
    std::printf("%s\n", intro.c_str());
    for (const Slot &s : sch.slots)
      std::printf("%-6s %s\n", action_name(s.action),
                  s.action == RunState::done ? s.run->dir.c_str()
                                             : shell_line(train_argv(sch.binary, *s.run, s.action)).c_str());
    return 0;
  }
  sch.line.say(intro);
  const FolderLock lock(plan.out_dir);
  sch.json_path = sweep_json_path(plan);
  try {
    sch.others = records_left_out(plan, read_run_records(plan));
  } catch (const std::exception &) {
    // An unreadable sweep.json is replaced by this sweep's.
  }
  sch.save();
  SignalGuard signals;
  for (;;) {
    sch.start_pending();
    sch.look_at_runs();
    sch.show();
    if (sch.count(Status::running) == 0 && (sch.stop_signal || sch.next >= sch.slots.size())) break;
    sch.take_signals(signals);
    sch.reap();
  }
  sch.line.end();
  sch.save();
  return sch.summary(n[2]);
}

}  // namespace aacher::host
