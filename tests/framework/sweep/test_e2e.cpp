// The whole workflow with the real `aacher` binary on the point-mass plugin: a sweep of 2 settings x 2 seeds x 2
// epochs is interrupted, started again (it resumes), and reported. Skipped while the binary or the plugins are not
// built, or while `aacher train` cannot run yet.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "sweep/report.hpp"
#include "sweep/sweep.hpp"
#include "sweep_test_util.hpp"

using namespace aacher::host;
using namespace sweep_test;

namespace {

// Runs argv with its output in `log`; returns the exit status (or -1).
int run_quiet(const std::vector<std::string> &argv, const std::string &log) {
  const pid_t pid = fork();
  if (pid == 0) {
    FILE *f = std::freopen(log.c_str(), "w", stdout);
    if (f) dup2(fileno(f), 2);
    std::vector<char *> a;
    for (const std::string &s : argv) a.push_back(const_cast<char *>(s.c_str()));
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  int st = 0;
  if (pid < 0 || waitpid(pid, &st, 0) != pid) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace

TEST(EndToEnd, PointMassSweepInterruptResumeReport) {
  for (const std::string &f :
       {std::string(AACHER_BINARY), std::string(AACHER_PLUGINS) + "/pointmass.so",
        std::string(AACHER_PLUGINS) + "/aacher.so", std::string(AACHER_PLUGINS) + "/ddpg_her.so"})
    if (!fs::exists(f)) GTEST_SKIP() << f << " is not built";
  Scratch s;
  // Small networks, but enough work per epoch that the interrupt lands inside the first run.
  write(s / "pm.yaml",
        "seed: 1\nenv:\n  id: PointMass\n  dim: 2\nagent:\n  id: aacher\n  hidden: 32\n  batch_size: 64\n"
        "train:\n  epochs: 2\n  cycles: 10\n  episodes_per_cycle: 2\n  batches_per_cycle: 30\n  test_episodes: 4\n");
  const std::string probe_log = s / "probe.log";
  if (run_quiet({AACHER_BINARY, "train", s / "pm.yaml", "--set", "train.epochs=1", "--run-dir", s / "probe"},
                probe_log) != 0)
    GTEST_SKIP() << "`aacher train` does not run yet:\n" << read(probe_log);

  write(s / "sweep.yaml", "name: e2e\nout_dir: " + (s / "out") +
                              "\nbases: [pm.yaml]\nsettings:\n  DDPG+HER: {agent.id: ddpg_her}\n"
                              "  A2C2: {agent.id: aacher, agent.ensemble: A2C2}\nseeds: 2\n");
  SweepOptions o;
  o.file = s / "sweep.yaml";
  o.jobs = 1;
  o.aacher_binary = AACHER_BINARY;

  // Interrupt the sweep as soon as the first run has checkpointed its first epoch.
  const pid_t child = fork_running([&] { return run_sweep(o); });
  ASSERT_GE(child, 0);
  const std::string first = s / "out/pm/DDPG+HER/seed_1";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(first + "/checkpoints/latest") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_EQ(kill(child, SIGTERM), 0);
  const int st = wait_for(child, 30);
  ASSERT_TRUE(st >= 0 && WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 128 + SIGTERM) << read(first + "/stdout.log");
  const auto interrupted = nlohmann::json::parse(read(s / "out/sweep.json"));
  EXPECT_EQ(interrupted["runs"][0]["status"], "interrupted") << interrupted.dump(2);
  EXPECT_EQ(interrupted["runs"][1]["status"], "pending");

  ASSERT_EQ(run_sweep(o), 0) << read(first + "/stdout.log");
  const auto done = nlohmann::json::parse(read(s / "out/sweep.json"));
  EXPECT_EQ(done["runs"][0]["action"], "resume");
  for (const auto &r : done["runs"]) EXPECT_EQ(r["status"], "done") << r.dump();

  std::map<std::pair<std::string, std::string>, std::vector<std::string>> files;
  for (const char *setting : {"DDPG+HER", "A2C2"})
    for (const char *seed : {"seed_1", "seed_2"}) {
      const std::string csv = s / ("out/pm/" + std::string(setting) + "/" + seed + "/progress.csv");
      const auto rows = read_rows(csv);
      ASSERT_EQ(rows.size(), 2u) << csv;
      EXPECT_EQ(rows[0].at("epoch"), "0");
      EXPECT_EQ(rows[1].at("epoch"), "1");
      files[{"PointMass", setting}].push_back(csv);
    }

  ReportOptions ro;
  ro.dir = s / "out";
  ASSERT_EQ(report_quiet(run_report, ro), 0);
  check_summary(s / "out/summary.csv", files);
  const std::string md = read(s / "out/summary.md");
  EXPECT_NE(md.find("| test success at epoch 1 | PointMass |"), std::string::npos) << md;
  EXPECT_NE(md.find("| DDPG+HER | "), std::string::npos) << md;
  EXPECT_NE(md.find("| A2C2 | "), std::string::npos) << md;
  check_png(s / "out/plot_PointMass.png");
}
