// The sweep file loader and the sweep runner, on the fake `aacher` (fake_aacher.sh).
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <map>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "config/config.hpp"
#include "sweep/report.hpp"
#include "sweep/slurm.hpp"
#include "sweep/sweep.hpp"
#include "slurm_script_check.hpp"
#include "sweep_test_util.hpp"

using namespace aacher::host;
using namespace sweep_test;

namespace {

// A sweep file over one dummy base config with the fake binary's knobs.
std::string sweep_file(const Scratch &s, const std::string &settings, const std::string &seeds, int epochs = 2) {
  write(s / "base.yaml", "seed: 1\nenv:\n  id: FakeEnv\n");
  const std::string path = s / "sweep.yaml";
  write(path, "name: t\nout_dir: " + (s / "out") + "\nbases: [base.yaml]\nset: {train.epochs: " +
                  std::to_string(epochs) + "}\nsettings:\n" + settings + "seeds: " + seeds + "\n");
  return path;
}

SweepOptions options(const std::string &file, int jobs) {
  SweepOptions o;
  o.file = file;
  o.jobs = jobs;
  o.aacher_binary = SWEEP_FAKE_AACHER;
  return o;
}

nlohmann::json sweep_json(const Scratch &s) { return nlohmann::json::parse(read(s / "out/sweep.json")); }

struct LogLine {
  std::string what, dir;
  long pid;
  double t;
};
std::vector<LogLine> fake_log(const std::string &path) {
  std::vector<LogLine> out;
  std::istringstream in(read(path));
  LogLine l;
  while (in >> l.what >> l.dir >> l.pid >> l.t) out.push_back(l);
  return out;
}

// The most runs alive at once, from the fake's start/end lines.
int max_concurrent(const std::vector<LogLine> &log) {
  std::vector<std::pair<double, int>> events;
  for (const LogLine &l : log) events.push_back({l.t, l.what == "end" ? -1 : 1});
  std::sort(events.begin(), events.end());
  int now = 0, most = 0;
  for (const auto &[t, d] : events) most = std::max(most, now += d);
  return most;
}

class FakeEnv {
 public:
  explicit FakeEnv(const Scratch &s) {
    setenv("FAKE_LOG", (s / "fake.log").c_str(), 1);
    setenv("FAKE_SLEEP", "0.15", 1);
  }
  ~FakeEnv() {
    for (const char *v : {"FAKE_LOG", "FAKE_SLEEP", "FAKE_HANG_SEED", "FAKE_HANG_FILE", "FAKE_IGNORE_INT"}) unsetenv(v);
  }
};

}  // namespace

TEST(LoadSweep, GridSeedsAndOverrides) {
  Scratch s;
  write(s / "configs/a.yaml", "seed: 1\n");
  write(s / "configs/b.yaml", "seed: 1\n");
  const std::string file = s / "configs/sweeps/x.yaml";
  write(file,
        "# a comment\nname: grid\nout_dir: out/grid\nbases: [../a.yaml, ../b.yaml]\nset: {train.epochs: 3, "
        "agent.hidden: 16}\nsettings:\n  DDPG+HER: {agent.id: ddpg_her}\n  A10C10:\n    agent: {id: aacher, "
        "ensemble: A10C10}\n    agent.hidden: 32\nseeds: 3\n");
  const SweepPlan p = load_sweep(file);
  EXPECT_EQ(p.name, "grid");
  EXPECT_EQ(p.out_dir, "out/grid");
  EXPECT_EQ(p.settings, (std::vector<std::string>{"DDPG+HER", "A10C10"}));
  ASSERT_EQ(p.runs.size(), 2u * 2u * 3u);
  const SweepRun &r = p.runs[3];  // base a, A10C10, seed 1
  EXPECT_EQ(r.base, fs::weakly_canonical(s / "configs/a.yaml").string());
  EXPECT_EQ(r.base_stem, "a");
  EXPECT_EQ(r.setting, "A10C10");
  EXPECT_EQ(r.seed, 1);
  EXPECT_EQ(r.dir, "out/grid/a/A10C10/seed_1");
  std::vector<std::string> sets;
  for (const auto &o : r.overrides) sets.push_back(o.key + "=" + o.value);
  EXPECT_EQ(sets, (std::vector<std::string>{"train.epochs=3", "agent.hidden=32", "agent.id=aacher",
                                            "agent.ensemble=A10C10"}));
  EXPECT_EQ(p.runs.back().dir, "out/grid/b/A10C10/seed_3");

  EXPECT_EQ(load_sweep(file, 1).runs.size(), 4u);  // --seeds 1
  EXPECT_EQ(load_sweep(file, 5).runs.size(), 20u);
  EXPECT_EQ(load_sweep(file, 0, "elsewhere").runs[0].dir, "elsewhere/a/DDPG+HER/seed_1");

  write(file, "bases: [{config: ../a.yaml, name: first}, ../b.yaml]\nseeds: 1\n");  // no grid: "default"
  const SweepPlan named = load_sweep(file);
  ASSERT_EQ(named.runs.size(), 2u);
  EXPECT_EQ(named.runs[0].dir, "runs/sweeps/x/first/default/seed_1");
  EXPECT_EQ(named.runs[0].base, fs::weakly_canonical(s / "configs/a.yaml").string());
  EXPECT_EQ(named.runs[1].dir, "runs/sweeps/x/b/default/seed_1");

  write(file, "bases: ../a.yaml\nsettings: {A1C1: {agent.ensemble: A1C1}}\nseeds: [7, 3, 11]\n");
  const SweepPlan l = load_sweep(file, 2);
  EXPECT_EQ(l.name, "x");
  EXPECT_EQ(l.out_dir, "runs/sweeps/x");
  ASSERT_EQ(l.runs.size(), 2u);
  EXPECT_EQ(l.runs[0].seed, 7);
  EXPECT_EQ(l.runs[1].seed, 3);
}

TEST(LoadSweep, BadInputNamesFileAndField) {
  Scratch s;
  write(s / "a.yaml", "seed: 1\n");
  const std::string file = s / "bad.yaml";
  auto error_of = [&](const std::string &text, int seeds = 0) -> std::string {
    write(file, text);
    try {
      load_sweep(file, seeds);
    } catch (const ConfigError &e) {
      return e.what();
    }
    return "(no error)";
  };
  const std::string ok_tail = "settings: {X: {agent.id: aacher}}\nseeds: 2\n";
  std::string e = error_of("bases: [a.yaml]\nsetings: {}\nseeds: 2\n");
  EXPECT_NE(e.find(file + ":2: setings: unknown key (did you mean 'settings'?)"), std::string::npos) << e;
  e = error_of("bases: [missing.yaml]\n" + ok_tail);
  EXPECT_NE(e.find(file + ":1: bases[0]: no such config file 'missing.yaml'"), std::string::npos) << e;
  e = error_of("bases: [a.yaml]\nsettings: {a/b: {agent.id: aacher}}\nseeds: 2\n");
  EXPECT_NE(e.find("'a/b' cannot name a folder"), std::string::npos) << e;
  e = error_of("bases: [a.yaml]\nset: {seed: 3}\n" + ok_tail);
  EXPECT_NE(e.find("'seed' is set by the sweep itself"), std::string::npos) << e;
  e = error_of("bases: [a.yaml]\n" + ok_tail.substr(0, ok_tail.find("seeds")) + "seeds: [1, 2]\n", 3);
  EXPECT_NE(e.find("--seeds 3: " + file + " lists only 2 seeds"), std::string::npos) << e;
  e = error_of("bases: [a.yaml]\nsettings: {X: {agent.id: aacher}}\nseeds: zero\n");
  EXPECT_NE(e.find(file + ":3: seeds: expected a whole number, got 'zero'"), std::string::npos) << e;
  e = error_of("bases: [a.yaml]\nsettings: {X: {agent.id: aacher}}\n");
  EXPECT_NE(e.find("seeds: missing"), std::string::npos) << e;
  e = error_of("bases: [a.yaml, a.yaml]\n" + ok_tail);
  EXPECT_NE(e.find("two base configs have the folder name 'a'"), std::string::npos) << e;
  e = error_of("bases: [{config: a.yaml, nmae: x}]\n" + ok_tail);
  EXPECT_NE(e.find(file + ":1: bases[0]: unknown key 'nmae'"), std::string::npos) << e;
  e = error_of("bases: [a.yaml]\nsettings: {X: {agent.id: aacher, ranks: 0}}\nseeds: 2\n");
  EXPECT_NE(e.find(file + ":2: settings.X.ranks: expected a whole number of MPI ranks from 1 to 4096, got '0'"),
            std::string::npos)
      << e;
  e = error_of("bases: [a.yaml\n");
  EXPECT_NE(e.find("not valid YAML"), std::string::npos) << e;
}

// Every sweep file shipped in configs/sweeps/ loads, with all its base configs.
TEST(LoadSweep, RepoSweepFiles) {
  const fs::path dir = fs::path(AACHER_SOURCE_DIR) / "configs/sweeps";
  size_t files = 0;
  for (const auto &f : fs::directory_iterator(dir))
    if (f.path().extension() == ".yaml") {
      SCOPED_TRACE(f.path().string());
      EXPECT_FALSE(load_sweep(f.path().string()).runs.empty());
      ++files;
    }
  EXPECT_GE(files, 9u);
  const SweepPlan adcp = load_sweep((dir / "aubo_reach_adcp.yaml").string());
  EXPECT_EQ(adcp.settings, (std::vector<std::string>{"DDPG+HER", "A1C3", "A3C1", "A3C3", "A5C5", "A10C10", "A20C20"}));
  EXPECT_EQ(adcp.runs.size(), 7u * 20u);
  EXPECT_EQ(adcp.runs[20].dir, "runs/sweeps/aubo_reach_adcp/aubo_reach/A1C3/seed_1");
  EXPECT_EQ(load_sweep((dir / "aubo_reach_adcp.yaml").string(), 3).runs.size(), 7u * 3u);
  const std::string table1 = fs::weakly_canonical(fs::path(AACHER_SOURCE_DIR) / "configs/paper/table1.yaml").string();
  EXPECT_EQ(adcp.reference, table1);
  const SweepPlan t1 = load_sweep((dir / "paper_table1.yaml").string());
  EXPECT_EQ(t1.settings, (std::vector<std::string>{"DDPG+HER", "A10C10", "A20C20"}));
  EXPECT_EQ(t1.runs.size(), 5u * 3u * 20u);
  EXPECT_EQ(t1.reference, table1);
}

// `reference:` names a reference table for `aacher report`, relative to the sweep file; it is checked on load and
// written into sweep.json.
TEST(LoadSweep, ReferenceTable) {
  Scratch s;
  FakeEnv env(s);
  write(s / "tables/t.yaml", "title: t\nepoch: 1\ncolumns: {E: [FakeEnv]}\nvalues: {a: {test/success_rate: {E: 1}}}\n");
  const std::string file = sweep_file(s, "  a: {agent.id: aacher}\n", "1");
  write(file, read(file) + "reference: tables/t.yaml\n");
  const SweepPlan p = load_sweep(file);
  EXPECT_EQ(p.reference, fs::weakly_canonical(s / "tables/t.yaml").string());
  ASSERT_EQ(run_sweep(options(file, 1)), 0);
  EXPECT_EQ(sweep_json(s)["reference"], p.reference);

  write(file, "bases: [base.yaml]\nseeds: 1\nreference: tables/none.yaml\n");
  try {
    load_sweep(file);
    ADD_FAILURE() << "no error for a missing reference table";
  } catch (const ConfigError &e) {
    EXPECT_NE(std::string(e.what()).find(file + ":3: reference: no such reference table 'tables/none.yaml'"),
              std::string::npos)
        << e.what();
  }
  write(s / "tables/bad.yaml", "title: t\nepoch: 1\n");
  write(file, "bases: [base.yaml]\nseeds: 1\nreference: tables/bad.yaml\n");
  try {
    load_sweep(file);
    ADD_FAILURE() << "no error for a bad reference table";
  } catch (const ConfigError &e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml: columns: missing"), std::string::npos) << e.what();
  }
}

TEST(RunState, FromTheRunFolder) {
  Scratch s;
  const std::string d = s / "run";
  EXPECT_EQ(run_state(d), RunState::start);  // no folder
  write(d + "/config.yaml", "seed: 1\ntrain:\n  epochs: 2\n");
  write(d + "/progress.csv", "epoch,test/success_rate\n0,0.5\n");
  EXPECT_EQ(run_state(d), RunState::start);  // one epoch of two, no checkpoint
  write(d + "/checkpoints/latest", "epoch_0000\n");
  EXPECT_EQ(run_state(d), RunState::resume);
  write(d + "/progress.csv", "epoch,test/success_rate\n0,0.5\n1,0.7");  // the last line is cut off
  EXPECT_EQ(run_state(d), RunState::resume);
  write(d + "/progress.csv", "epoch,test/success_rate\n0,0.5\n1,0.7\n");
  EXPECT_EQ(run_state(d), RunState::done);
}

TEST(Sweep, JobsLimitHonoured) {
  Scratch s;
  FakeEnv env(s);
  const std::string file =
      sweep_file(s, "  alpha: {agent.id: aacher, agent.ensemble: A2C2}\n  beta: {agent.id: ddpg_her}\n", "3");
  ASSERT_EQ(run_sweep(options(file, 2)), 0);
  const auto log = fake_log(s / "fake.log");
  EXPECT_EQ(log.size(), 12u);  // 6 starts, 6 ends
  EXPECT_EQ(max_concurrent(log), 2);
  const nlohmann::json j = sweep_json(s);
  ASSERT_EQ(j["runs"].size(), 6u);
  for (const auto &r : j["runs"]) {
    EXPECT_EQ(r["status"], "done") << r.dump();
    EXPECT_EQ(r["action"], "start");
    EXPECT_EQ(read_rows(s / ("out/" + r["dir"].get<std::string>() + "/progress.csv")).size(), 2u);
  }
  const std::string out = read(s / "out/base/alpha/seed_2/stdout.log");
  EXPECT_NE(out.find("fake aacher args: " + fs::weakly_canonical(s / "base.yaml").string() +
                     " --set train.epochs=2 --set agent.id=aacher --set agent.ensemble=A2C2 --set seed=2 --run-dir " +
                     (s / "out") + "/base/alpha/seed_2"),
            std::string::npos)
      << out;

  // One process at a time with --jobs 1 (the folders are done: a second sweep starts nothing).
  ASSERT_EQ(run_sweep(options(file, 1)), 0);
  EXPECT_EQ(fake_log(s / "fake.log").size(), 12u);
  const nlohmann::json again = sweep_json(s);
  for (const auto &r : again["runs"]) EXPECT_EQ(r["action"], "skip");
}

// --settings and --bases run a part of the grid; sweep.json keeps the records of the runs they leave out.
TEST(Sweep, SettingsAndBasesSelectRuns) {
  Scratch s;
  FakeEnv env(s);
  write(s / "other.yaml", "seed: 1\nenv:\n  id: FakeEnv\n");
  const std::string file =
      sweep_file(s, "  alpha: {agent.id: aacher, agent.ensemble: A2C2}\n  beta: {agent.id: ddpg_her}\n", "2");
  std::string text = read(file);
  text.replace(text.find("bases: [base.yaml]"), 18, "bases: [base.yaml, other.yaml]");
  write(file, text);
  SweepOptions o = options(file, 2);
  o.settings = {"beta"};
  o.bases = {"other"};
  const SweepPlan p = load_sweep(o);
  ASSERT_EQ(p.runs.size(), 2u);
  for (const SweepRun &r : p.runs) EXPECT_NE(r.dir.find("/out/other/beta/seed_"), std::string::npos) << r.dir;
  EXPECT_EQ(p.settings, (std::vector<std::string>{"alpha", "beta"}));  // the report's row order stays the file's
  EXPECT_EQ(p.bases, (std::vector<std::string>{"base", "other"}));

  o.bases = {};
  ASSERT_EQ(run_sweep(o), 0);  // beta on both bases
  EXPECT_EQ(fake_log(s / "fake.log").size(), 8u);
  o.settings = {"alpha"};
  o.seeds = 1;
  ASSERT_EQ(run_sweep(o), 0);
  EXPECT_EQ(fake_log(s / "fake.log").size(), 12u);
  std::map<std::string, std::string> status;
  const nlohmann::json j = sweep_json(s);
  for (const auto &r : j["runs"]) status[r["dir"].get<std::string>()] = r["status"];
  EXPECT_EQ(status.size(), 6u);  // 2 alpha runs of this sweep, 4 beta runs of the last one
  for (const auto &[dir, st] : status) EXPECT_EQ(st, "done") << dir;
  EXPECT_EQ(status.count("base/alpha/seed_2"), 0u);

  auto error_of = [&](std::vector<std::string> settings, std::vector<std::string> bases) -> std::string {
    o.settings = std::move(settings);
    o.bases = std::move(bases);
    try {
      load_sweep(o);
    } catch (const ConfigError &e) {
      return e.what();
    }
    return "(no error)";
  };
  std::string e = error_of({"alfa"}, {});
  EXPECT_NE(e.find("--settings alfa: " + file + " has no setting 'alfa' (did you mean 'alpha'?)"), std::string::npos)
      << e;
  e = error_of({}, {"nothing"});
  EXPECT_NE(e.find("--bases nothing: " + file + " has no base 'nothing'; known bases: base, other"),
            std::string::npos)
      << e;
}

TEST(Sweep, FailedRunIsReportedAndOthersFinish) {
  Scratch s;
  FakeEnv env(s);
  const std::string file = sweep_file(s, "  bad: {fake.fail: 1}\n  good: {agent.id: ddpg_her}\n", "2");
  ::testing::internal::CaptureStderr();
  const int rc = run_sweep(options(file, 1));
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(rc, 1);
  const nlohmann::json j = sweep_json(s);
  for (const auto &r : j["runs"]) {
    if (r["setting"] == "bad") {
      EXPECT_EQ(r["status"], "failed");
      EXPECT_EQ(r["exit_code"], 3);
    } else {
      EXPECT_EQ(r["status"], "done");
    }
  }
  const std::string log = s / "out/base/bad/seed_1/stdout.log";
  EXPECT_NE(err.find("FAILED bad / base / seed 1 (exit code 3"), std::string::npos) << err;
  EXPECT_NE(err.find("log: " + log), std::string::npos) << err;
  EXPECT_NE(err.find("fake aacher: told to fail"), std::string::npos) << err;  // the log's tail
  EXPECT_NE(err.find("2 done (0 earlier), 2 failed"), std::string::npos) << err;
  EXPECT_NE(read(log).find("told to fail"), std::string::npos);
}

// The status line names the running run's epochs and, once one is timed, an ETA.
TEST(Sweep, StatusLineShowsEpochsAndEta) {
  Scratch s;
  FakeEnv env(s);
  setenv("FAKE_SLEEP", "1.5", 1);  // the scheduler reads the run folder every 2 s
  const std::string file = sweep_file(s, "  A: {agent.id: ddpg_her}\n", "1", 3);
  ::testing::internal::CaptureStderr();
  ASSERT_EQ(run_sweep(options(file, 1)), 0);
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("t: 1 run (0 already done, 0 to resume, 1 to start)"), std::string::npos) << err;
  EXPECT_NE(err.find("[t] 0/1 done, 1 running, 0 failed, 0 pending | ETA ?"), std::string::npos) << err;
  // The first line after an epoch was timed (on a slow machine an earlier one may say 0/3, with ETA ?).
  size_t at = err.find("[t] 0/1 done, 1 running (1/3 epochs)");
  if (at == std::string::npos) at = err.find("[t] 0/1 done, 1 running (2/3 epochs)");
  ASSERT_NE(at, std::string::npos) << err;
  const std::string line = err.substr(at, err.find('\n', at) - at);
  EXPECT_NE(line.find(" | ETA "), std::string::npos) << line;
  EXPECT_EQ(line.find("ETA ?"), std::string::npos) << line;
  EXPECT_NE(err.find("t: 1 run, 1 done (0 earlier), 0 failed"), std::string::npos) << err;
}

// The ETA from the epochs timed so far.
TEST(SweepEta, FromTheEpochsTimedSoFar) {
  using State = RunClock::State;
  // Resumed at 27 of 50 epochs, 3 epochs in 690 s, 100 s into the next: 20 epochs of 230 s left, 100 s spent.
  const RunClock resumed{State::running, {27, 50}, {30, 50}, 790, 690};
  const RunClock fresh{State::pending, {}, {}, 0, 0};  // not started: no config yet, the mean epoch count
  EXPECT_DOUBLE_EQ(sweep_eta_s({resumed}, 1), 230.0 * 20 - 100);
  EXPECT_DOUBLE_EQ(sweep_eta_s({resumed, fresh}, 1), 230.0 * 20 - 100 + 230.0 * 50);
  EXPECT_DOUBLE_EQ(sweep_eta_s({resumed, fresh}, 2), (230.0 * 20 - 100 + 230.0 * 50) / 2);
  // A run that finished in this sweep (resumed at 10 of 20, 1000 s) times the others' epochs at 100 s; a
  // running run without an epoch yet has spent its time in its first.
  const RunClock finished{State::finished, {10, 20}, {20, 20}, 1000, 0};
  const RunClock first{State::running, {}, {0, 20}, 30, 0};
  EXPECT_DOUBLE_EQ(sweep_eta_s({finished, fresh}, 1), 100.0 * 20);
  EXPECT_DOUBLE_EQ(sweep_eta_s({finished, first, fresh}, 4), (100.0 * 20 - 30 + 100.0 * 20) / 2);
  // Nothing timed yet: unknown; nothing left: 0.
  EXPECT_EQ(sweep_eta_s({first, fresh}, 1), -1);
  EXPECT_EQ(sweep_eta_s({finished}, 1), 0);
  EXPECT_EQ(sweep_eta_s({}, 1), 0);
}

TEST(Sweep, InterruptThenRestartSkipsFinishedAndResumesTheRest) {
  Scratch s;
  FakeEnv env(s);
  setenv("FAKE_HANG_SEED", "2", 1);
  setenv("FAKE_HANG_FILE", (s / "hang").c_str(), 1);
  write(s / "hang", "");
  const std::string file = sweep_file(s, "  A: {agent.id: aacher}\n  B: {agent.id: ddpg_her}\n", "2", 3);
  const pid_t child = fork_running([&] {
    // As under `sweep &` in a script: SIGINT ignored on entry. The runs must still stop when it is forwarded.
    signal(SIGINT, SIG_IGN);
    return run_sweep(options(file, 2));
  });
  ASSERT_GE(child, 0);
  // Wait until seed 1 of both settings finished and seed 2 of both hangs after its first epoch.
  auto rows = [&](const std::string &run) { return read_rows(s / ("out/base/" + run + "/progress.csv")).size(); };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!(rows("A/seed_1") == 3 && rows("B/seed_1") == 3 && rows("A/seed_2") == 1 && rows("B/seed_2") == 1 &&
           fs::exists(s / "out/base/B/seed_2/checkpoints/latest")) &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "the fake runs did not reach the expected state";
  ASSERT_EQ(kill(child, SIGINT), 0);
  const int st = wait_for(child, 30);
  ASSERT_TRUE(st >= 0 && WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 128 + SIGINT);

  nlohmann::json j = sweep_json(s);
  std::map<std::string, std::string> status;
  for (const auto &r : j["runs"]) status[r["dir"].get<std::string>()] = r["status"].get<std::string>();
  EXPECT_EQ(status["base/A/seed_1"], "done");
  EXPECT_EQ(status["base/B/seed_1"], "done");
  EXPECT_EQ(status["base/A/seed_2"], "interrupted");
  EXPECT_EQ(status["base/B/seed_2"], "interrupted");
  // The hung runs were stopped, not left behind.
  auto log = fake_log(s / "fake.log");
  for (const LogLine &l : log) EXPECT_NE(kill(pid_t(l.pid), 0), 0) << "run " << l.dir << " still alive";
  const size_t before = log.size();
  EXPECT_EQ(before, 6u);  // 4 starts, 2 ends

  fs::remove(s / "hang");
  ASSERT_EQ(run_sweep(options(file, 2)), 0);
  log = fake_log(s / "fake.log");
  std::vector<std::string> again;
  for (size_t k = before; k < log.size(); ++k)
    again.push_back(log[k].what + " " + fs::path(log[k].dir).parent_path().filename().string() + "/" +
                    fs::path(log[k].dir).filename().string());
  std::sort(again.begin(), again.end());
  EXPECT_EQ(again, (std::vector<std::string>{"end A/seed_2", "end B/seed_2", "resume A/seed_2", "resume B/seed_2"}));
  for (const char *run : {"A/seed_1", "A/seed_2", "B/seed_1", "B/seed_2"}) {
    const auto r = read_rows(s / (std::string("out/base/") + run + "/progress.csv"));
    ASSERT_EQ(r.size(), 3u) << run;
    for (size_t e = 0; e < 3; ++e) EXPECT_EQ(r[e].at("epoch"), std::to_string(e)) << run;
  }
  j = sweep_json(s);
  for (const auto &r : j["runs"]) {
    EXPECT_EQ(r["status"], "done");
    EXPECT_EQ(r["action"], r["seed"] == 1 ? "skip" : "resume");
  }

  // The report names the settings as the sweep did.
  ReportOptions ro;
  ro.dir = s / "out";
  ro.plots = false;
  EXPECT_EQ(report_quiet(run_report, ro), 0);
  check_summary(s / "out/summary.csv",
                {{{"FakeEnv", "A"}, {s / "out/base/A/seed_1/progress.csv", s / "out/base/A/seed_2/progress.csv"}},
                 {{"FakeEnv", "B"}, {s / "out/base/B/seed_1/progress.csv", s / "out/base/B/seed_2/progress.csv"}}});
}

TEST(Sweep, RunIgnoringSigintGetsSigtermAfterTheGraceTime) {
  Scratch s;
  FakeEnv env(s);
  setenv("FAKE_HANG_SEED", "1", 1);
  setenv("FAKE_HANG_FILE", (s / "hang").c_str(), 1);
  setenv("FAKE_IGNORE_INT", "1", 1);
  write(s / "hang", "");
  const std::string file = sweep_file(s, "  A: {agent.id: aacher}\n", "1", 3);
  SweepOptions o = options(file, 1);
  o.stop_grace_s = 0.3;
  const pid_t child = fork_running([&] { return run_sweep(o); });
  ASSERT_GE(child, 0);
  const std::string run = s / "out/base/A/seed_1";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!fs::exists(run + "/checkpoints/latest") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // into its `sleep`
  ASSERT_EQ(kill(child, SIGINT), 0);
  const int st = wait_for(child, 20);
  ASSERT_TRUE(st >= 0 && WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 128 + SIGINT);
  const nlohmann::json j = sweep_json(s);
  EXPECT_EQ(j["runs"][0]["status"], "interrupted");
  EXPECT_EQ(j["runs"][0]["signal"], SIGTERM);  // SIGINT was ignored; the escalation stopped it
}

TEST(Sweep, DryRunStartsNothing) {
  Scratch s;
  FakeEnv env(s);
  const std::string file = sweep_file(s, "  A10C10: {agent.id: aacher, agent.ensemble: A10C10}\n", "[4]");
  SweepOptions o = options(file, 1);
  o.dry_run = true;
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(run_sweep(o), 0);
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("start  " + std::string(SWEEP_FAKE_AACHER) + " train "), std::string::npos) << out;
  EXPECT_NE(out.find("--set agent.ensemble=A10C10 --set seed=4 --run-dir " + (s / "out") + "/base/A10C10/seed_4"),
            std::string::npos)
      << out;
  EXPECT_FALSE(fs::exists(s / "out"));
  EXPECT_FALSE(fs::exists(s / "fake.log"));
}

// A second sweep, local or --slurm, on a folder another sweep holds is refused, naming the holder's pid, and
// starts nothing; once the holder is gone the folder is free again.
TEST(Sweep, ASecondSweepOnTheSameFolderIsRefused) {
  Scratch s;
  FakeEnv env(s);
  const std::string file = sweep_file(s, "  beta: {agent.id: ddpg_her}\n", "1");
  fs::create_directories(s / "out");
  const int fd = ::open((s / "out/sweep.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  ASSERT_EQ(::write(fd, "4242\n", 5), 5);
  try {
    run_sweep(options(file, 1));
    ADD_FAILURE() << "a second sweep on a held folder ran";
  } catch (const std::runtime_error &e) {
    EXPECT_NE(std::string(e.what()).find("is in use by another `aacher sweep` (pid 4242"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(s / "fake.log"));
  SweepOptions slurm = options(file, 1);
  slurm.slurm.enabled = true;
  try {  // refused before it looks for sbatch
    submit_slurm(slurm);
    ADD_FAILURE() << "a Slurm submission on a held folder went on";
  } catch (const std::runtime_error &e) {
    EXPECT_NE(std::string(e.what()).find("is in use by another `aacher sweep` (pid 4242"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(s / "out/slurm"));
  ::close(fd);
  ASSERT_EQ(run_sweep(options(file, 1)), 0);
  EXPECT_EQ(fake_log(s / "fake.log").size(), 2u);
}

// `ranks: N` in a setting: kept out of the overrides, refused by a local sweep, and run under srun with N tasks
// by the --slurm batch script (run here by bash with a recording srun on PATH); the Slurm options become #SBATCH
// lines; a dry run submits and writes nothing.
TEST(SlurmDryRun, BatchScriptRanksAndOptions) {
  Scratch s;
  const std::string file =
      sweep_file(s, "  One: {agent.id: aacher}\n  Four: {agent.id: aacher, ranks: 4}\n", "[1, 2]");
  const SweepPlan p = load_sweep(file);
  ASSERT_EQ(p.runs.size(), 4u);
  EXPECT_EQ(p.runs[0].ranks, 1);
  EXPECT_EQ(p.runs[2].ranks, 4);
  for (const auto &o : p.runs[2].overrides) EXPECT_NE(o.key, "ranks");
  try {
    run_sweep(options(file, 1));
    ADD_FAILURE() << "a local sweep ran a setting with ranks: 4";
  } catch (const ConfigError &e) {
    EXPECT_NE(std::string(e.what()).find("setting 'Four' has ranks: 4"), std::string::npos) << e.what();
  }

  SweepOptions o = options(file, 1);
  o.dry_run = true;
  o.slurm = {true, "short", "1:00:00", 2, {"--account=abc"}, false, 3};
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(submit_slurm(o), 0);
  const std::string script = ::testing::internal::GetCapturedStdout();
  for (const std::string want : {"#SBATCH --array=0-3%3\n", "#SBATCH --ntasks=4\n", "#SBATCH --cpus-per-task=2\n",
                                 "#SBATCH --partition=\"short\"\n", "#SBATCH --time=\"1:00:00\"\n",
                                 "#SBATCH --account=\"abc\"\n", "#SBATCH --no-requeue\n"})
    EXPECT_NE(script.find(want), std::string::npos) << want << " not in\n" << script;
  EXPECT_FALSE(fs::exists(s / "out"));

  write(s / "job.sh", script);
  write(s / "bin/srun", "#!/bin/sh\necho \"$@\" > " + (s / "srun.args") + "\n");
  ASSERT_EQ(::chmod((s / "bin/srun").c_str(), 0755), 0);
  const std::string run = "cd " + s.path().string() + " && PATH=" + (s / "bin") +
                          ":$PATH SLURM_ARRAY_JOB_ID=7 SLURM_ARRAY_TASK_ID=%d bash job.sh";
  char cmd[4096];
  std::snprintf(cmd, sizeof cmd, run.c_str(), 2);
  ASSERT_EQ(std::system(cmd), 0) << cmd;
  EXPECT_EQ(read(s / "srun.args"), "--ntasks=4 --mpi=pmix --kill-on-bad-exit=1 " + std::string(SWEEP_FAKE_AACHER) +
                                       " train " + (s / "base.yaml") + " --set train.epochs=2 --set agent.id=aacher " +
                                       "--set seed=1 --run-dir " + (s / "out") + "/base/Four/seed_1\n");
  EXPECT_NE(read(s / "out/base/Four/seed_1/stdout.log").find("Slurm job 7_2 on "), std::string::npos);
  std::snprintf(cmd, sizeof cmd, run.c_str(), 9);  // not a run of the sweep
  EXPECT_NE(std::system(cmd), 0);

  o.slurm.sbatch_args = {"account=abc"};
  try {
    submit_slurm(o);
    ADD_FAILURE() << "a bad --sbatch-arg was taken";
  } catch (const ConfigError &e) {
    EXPECT_NE(std::string(e.what()).find("--sbatch-arg \"account=abc\": expected one sbatch option"),
              std::string::npos)
        << e.what();
  }
}

namespace {

// A plan of one run made by hand, every name and path in it hostile: quotes, $(...), backticks, ;, #, %, blanks.
struct HostilePlan {
  SweepPlan plan;
  SlurmOptions slurm{true, "part$(touch_PWNED)`touch_PWNED`;x", "1:00:00", 2,
                     {"--account=a\"b#c $(touch PWNED)", "-A 'x y' #z", "--exclusive", "-N2"}, false, 3};
  std::string binary, cwd;

  explicit HostilePlan(const Scratch &s) {
    const std::string evil = " 'q' \"d\" $(touch PWNED) `touch PWNED`; #c %A \\ ";
    plan.file = s / ("sweep" + evil + ".yaml");
    plan.name = "name" + evil;
    plan.out_dir = s / ("out" + evil);
    SweepRun r;
    r.base = s / ("base" + evil + ".yaml");
    r.base_stem = "base" + evil;
    r.setting = "set" + evil;
    r.seed = 4;
    r.dir = (fs::path(plan.out_dir) / r.base_stem / r.setting / "seed_4").string();
    r.overrides = {{"agent.note", "'; touch PWNED; echo '"}, {"train.list", "[1, 2]"}};
    plan.runs = {r, r};
    plan.runs[1].seed = 5;
    plan.runs[1].dir = (fs::path(plan.out_dir) / r.base_stem / r.setting / "seed_5").string();
    binary = s / ("bin" + evil + "/aacher");
    cwd = s / ("work" + evil);
  }
  std::string script() const { return batch_script(plan, slurm, binary, {0, 1}, cwd); }
};

// The ConfigError batch_script() throws for the plan, or "(accepted)".
std::string refusal(const HostilePlan &h) {
  try {
    h.script();
  } catch (const ConfigError &e) {
    return e.what();
  }
  return "(accepted)";
}

}  // namespace

// A newline in any name or path that goes into the batch script would end its line there and start a command of
// its own, run by bash on the cluster: every control character is refused, naming the field. Every other character
// is quoted, so that sbatch reads exactly the expected #SBATCH options (slurm_script_check.hpp) and bash (bash -n,
// then the script run with a recording aacher) exactly each run's folder and arguments.
TEST(SlurmDryRun, HostileNamesAreRefusedOrQuoted) {
  Scratch s;
  write(s / "base.yaml", "seed: 1\nenv:\n  id: FakeEnv\n");
  write(s / "sweep.yaml", "name: t\nout_dir: \"" + (s / "out") + "\\ntouch PWNED\"\nbases: [base.yaml]\nseeds: 1\n");
  SweepOptions o = options(s / "sweep.yaml", 1);
  o.dry_run = true;
  o.slurm.enabled = true;
  ::testing::internal::CaptureStdout();
  try {
    submit_slurm(o);
    ADD_FAILURE() << "the batch script of out_dir 'out\\ntouch PWNED' was written";
  } catch (const ConfigError &e) {
    EXPECT_NE(std::string(e.what()).find("--slurm: out_dir \"" + (s / "out") + "\\ntouch PWNED\" has a control "
                                         "character (\"\\n\" at byte " + std::to_string((s / "out").size()) + ")"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(::testing::internal::GetCapturedStdout(), "");

  const HostilePlan good(s);
  using Edit = std::function<void(HostilePlan &)>;
  const std::vector<std::pair<std::string, Edit>> fields = {
      {"the sweep file", [](HostilePlan &h) { h.plan.file += "\n"; }},
      {"the sweep's name", [](HostilePlan &h) { h.plan.name += "\r"; }},
      {"out_dir", [](HostilePlan &h) { h.plan.out_dir += "\x1b[2J"; }},
      {"base config", [](HostilePlan &h) { h.plan.runs[1].base += "\n"; }},
      {"base name", [](HostilePlan &h) { h.plan.runs[0].base_stem += "\t"; }},
      {"setting name", [](HostilePlan &h) { h.plan.runs[0].setting += "\n"; }},
      {"setting '" + good.plan.runs[0].setting + "': the key", [](HostilePlan &h) { h.plan.runs[0].overrides[0].key += "\n"; }},
      {"setting '" + good.plan.runs[0].setting + "': the value of train.list",
       [](HostilePlan &h) { h.plan.runs[0].overrides[1].value += "\n"; }},
      {"the run folder", [](HostilePlan &h) { h.plan.runs[1].dir += "\x7f"; }},
      {"--partition", [](HostilePlan &h) { h.slurm.partition += "\n"; }},
      {"--time", [](HostilePlan &h) { h.slurm.time += "\n"; }},
      {"--sbatch-arg", [](HostilePlan &h) { h.slurm.sbatch_args[1] += "\ntouch PWNED"; }},
      {"the working directory", [](HostilePlan &h) { h.cwd += "\n"; }},
      {"the aacher binary", [](HostilePlan &h) { h.binary += "\n"; }},
  };
  for (const auto &[field, edit] : fields) {
    HostilePlan h = good;
    edit(h);
    EXPECT_EQ(refusal(h).rfind("--slurm: " + field + " \"", 0), 0u) << field << ": " << refusal(h);
    EXPECT_NE(refusal(h).find("has a control character"), std::string::npos) << refusal(h);
  }
  HostilePlan het = good;  // sbatch would start another job component at this line
  het.slurm.sbatch_args.push_back("--comment=HetJob");
  EXPECT_NE(refusal(het).find("--slurm: --sbatch-arg \"--comment=HetJob\" has 'hetjob' in it"), std::string::npos)
      << refusal(het);
  for (const char *bad : {"account=abc", "--", "-", "--9x", "-A ", "--a b=c"}) {
    HostilePlan h = good;
    h.slurm.sbatch_args = {bad};
    EXPECT_NE(refusal(h).find("expected one sbatch option"), std::string::npos) << bad << ": " << refusal(h);
  }

  // Accepted: the structure holds, bash reads the script, and run it passes the arguments exactly.
  const std::string script = good.script();
  EXPECT_EQ(slurm_check::check_batch_script(script, good.plan, good.slurm, good.binary, {0, 1}, good.cwd), "")
      << script;
  write(s / "job.sh", script);
  EXPECT_EQ(std::system(("bash -n '" + (s / "job.sh") + "'").c_str()), 0) << script;
  write(good.binary, "#!/bin/sh\nfor a in \"$@\"; do printf '%s\\n' \"$a\"; done > \"$ARGS_FILE\"\n");
  ASSERT_EQ(::chmod(good.binary.c_str(), 0755), 0);
  for (size_t k : {0, 1}) {
    const std::string cmd = "cd '" + s.path().string() + "' && ARGS_FILE='" + (s / "args") +
                            "' SLURM_ARRAY_JOB_ID=7 SLURM_ARRAY_TASK_ID=" + std::to_string(k) + " bash job.sh";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::string want;
    for (const std::string &a : train_args(good.plan.runs[k], RunState::start)) want += a + "\n";
    EXPECT_EQ(read(s / "args"), want);
    EXPECT_TRUE(fs::exists(fs::path(good.plan.runs[k].dir) / "stdout.log"));
  }
  for (const auto &e : fs::recursive_directory_iterator(s.path()))
    EXPECT_NE(e.path().filename(), "PWNED") << e.path();
}
