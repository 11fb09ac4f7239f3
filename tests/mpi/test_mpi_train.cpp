// `mpirun -np 2 aacher train ...` end to end. Each test starts mpirun itself (as a child process, with
// what OpenMPI needs as root in a container) and inspects the run folder; all skip when mpirun is absent.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "aacher/learning/learner.hpp"
#include "run/checkpoint.hpp"
#include "run/progress.hpp"

namespace fs = std::filesystem;

namespace {

struct Result {
  int status = -1;  // exit status, or -1
  std::string output;
  double seconds = 0;
};

std::string work_dir(const std::string &name) {
  const fs::path d = fs::path(MPI_TEST_WORK_DIR) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

// Runs `cmd` in a shell with stdout+stderr captured, at most `limit_s` seconds.
Result shell(const std::string &cmd, const std::string &dir, int limit_s = 90) {
  const std::string out = (fs::path(dir) / "output.txt").string();
  const std::string full = "cd '" + dir + "' && AACHER_PLUGIN_PATH='" MPI_TEST_PLUGIN "' timeout " +
                           std::to_string(limit_s) + " " + cmd + " > '" + out + "' 2>&1";
  const auto t0 = std::chrono::steady_clock::now();
  const int raw = std::system(full.c_str());
  Result r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  std::ifstream f(out);
  std::stringstream ss;
  ss << f.rdbuf();
  r.output = ss.str();
  return r;
}

// What OpenMPI needs to run as root, with no network, on more ranks than cores.
std::string mpirun(int np) {
  return "env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 " + std::string(MPI_MPIRUN) + " -np " +
         std::to_string(np) + " " MPI_LAUNCH_ARGS " ";
}

#define NEED_MPIRUN()                                                                          \
  if (std::string(MPI_MPIRUN).empty() || !fs::exists(MPI_MPIRUN)) GTEST_SKIP() << "mpirun not found: MPI job tests skipped"; \
  if (!fs::exists(MPI_MPI_LIBRARY)) GTEST_SKIP() << "libaacher_mpi.so was not built (MPI not found at configure time)"

void write(const std::string &path, const std::string &text) {
  std::ofstream f(path);
  f << text;
}

// PointMass + the real ddpg_her agent, tiny budgets.
std::string point_config(int epochs, const std::string &extra_train = "") {
  return "seed: 3\nrun_dir: run\nenv:\n  id: PointMass\n  dim: 2\n  max_episode_steps: 10\n"
         "agent:\n  id: ddpg_her\n  hidden: 32\n  layers: 2\n  batch_size: 32\n  buffer_size: 5000\n  threads: 1\n"
         "train:\n  epochs: " + std::to_string(epochs) +
         "\n  cycles: 3\n  episodes_per_cycle: 2\n  batches_per_cycle: 5\n  test_episodes: 2\n  sync_check_every: 5\n" +
         extra_train;
}

std::string test_env_config(const std::string &agent, const std::string &env_extra, int epochs, int batches,
                            int sync_every) {
  return "seed: 5\nrun_dir: run\nenv:\n  id: MpiPoint\n" + env_extra + "agent:\n" + agent + "train:\n  epochs: " +
         std::to_string(epochs) + "\n  cycles: 2\n  episodes_per_cycle: 2\n  batches_per_cycle: " +
         std::to_string(batches) + "\n  test_episodes: 2\n  sync_check_every: " + std::to_string(sync_every) + "\n";
}
const char *kSmallDdpg = "  id: ddpg_her\n  hidden: 16\n  layers: 1\n  batch_size: 16\n  buffer_size: 2000\n  threads: 1\n";

// The reproducible columns of progress.csv, row by row.
std::vector<std::vector<std::string>> reproducible_rows(const std::string &csv) {
  const aacher::host::CsvTable t = aacher::host::read_csv(csv);
  std::vector<std::vector<std::string>> out;
  for (const auto &row : t.rows) {
    std::vector<std::string> keep;
    for (size_t c = 0; c < t.header.size() && c < row.size(); ++c)
      if (!aacher::host::is_timing_column(t.header[c])) keep.push_back(t.header[c] + "=" + row[c]);
    out.push_back(keep);
  }
  return out;
}

// A Learner shaped like point_config()'s agent, to read its checkpoints.
std::unique_ptr<aacher::learning::Learner> point_learner() {
  static aacher_goal_reward reward = [] {
    aacher_goal_reward g{};
    g.goal_dim = 2;
    g.compute_reward = [](const aacher_goal_reward *, uint32_t n, const float *, const float *, float *r) {
      for (uint32_t k = 0; k < n; ++k) r[k] = -1.0f;
      return AACHER_OK;
    };
    return g;
  }();
  aacher::learning::LearnerConfig c;
  c.hidden = {32, 32};
  c.batch_size = 32;
  c.buffer_size = 5000;
  aacher::learning::EnvShape e;
  e.obs_dim = e.goal_dim = e.action_dim = 2;
  e.max_episode_steps = 10;
  e.action_low = {-1, -1};
  e.action_high = {1, 1};
  e.env_id = "PointMass";
  return std::make_unique<aacher::learning::Learner>("ddpg_her", c, e, &reward, 1);
}

TEST(MpiTrain, TwoRanksHoldIdenticalParametersAfterTraining) {
  NEED_MPIRUN();
  const std::string dir = work_dir("in_sync");
  write(dir + "/c.yaml", point_config(2));
  const Result r = shell(mpirun(2) + AACHER_BIN " train c.yaml", dir);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("MPI: rank 0 of 2"), std::string::npos) << r.output;
  // Only rank 0 writes the results: one CSV with one row per epoch, counting both workers' episodes.
  const aacher::host::CsvTable t = aacher::host::read_csv(dir + "/run/progress.csv");
  ASSERT_EQ(t.rows.size(), 2u);
  const auto col = std::find(t.header.begin(), t.header.end(), "train/episode") - t.header.begin();
  EXPECT_EQ(std::stod(t.rows[1][col]), 2.0 * 2 * 3 * 2);  // ranks x epochs x cycles x episodes
  EXPECT_TRUE(fs::exists(dir + "/run/log.txt"));

  // Each rank saved its own agent state; networks, targets, Adam moments and normalisers are identical after
  // 2 x 3 x 5 = 30 batches, while the files differ (each rank's RNG streams and replay are its own).
  const std::string ck = dir + "/run/checkpoints/";
  const std::string f0 = ck + "epoch_0001.agent", f1 = ck + "epoch_0001.rank1.agent";
  ASSERT_TRUE(fs::exists(f0) && fs::exists(f1));
  uint64_t s0 = 0, h0 = 0, s1 = 0, h1 = 0;
  aacher::host::hash_file(f0, s0, h0);
  aacher::host::hash_file(f1, s1, h1);
  EXPECT_NE(h0, h1) << "the two ranks' files are copies";
  auto a = point_learner(), b = point_learner();
  a->load(f0);
  b->load(f1);
  EXPECT_EQ(a->updates(), 30u);
  EXPECT_EQ(b->updates(), 30u);
  EXPECT_EQ(a->actor_params(), b->actor_params());
  EXPECT_EQ(a->critic_params(), b->critic_params());
  EXPECT_EQ(a->target_actor_params(), b->target_actor_params());
  EXPECT_EQ(a->target_critic_params(), b->target_critic_params());
  EXPECT_EQ(a->actor_adam().m, b->actor_adam().m);
  EXPECT_EQ(a->critic_adam().v, b->critic_adam().v);
  EXPECT_EQ(a->obs_stats().sum, b->obs_stats().sum);
  EXPECT_EQ(a->goal_stats().sumsq, b->goal_stats().sumsq);
  EXPECT_EQ(a->obs_stats().count, 2.0 * 2 * 3 * 2 * 10);  // both ranks' HER samples: T per episode
  EXPECT_NE(a->actor_params(), point_learner()->actor_params()) << "training changed nothing";
}

TEST(MpiTrain, ResumeUnderMpiContinuesAsTheUninterruptedRun) {
  NEED_MPIRUN();
  const std::string whole = work_dir("resume_whole"), parts = work_dir("resume_parts");
  write(whole + "/c.yaml", point_config(3));
  write(parts + "/c.yaml", point_config(2));
  const Result a = shell(mpirun(2) + AACHER_BIN " train c.yaml", whole);
  ASSERT_EQ(a.status, 0) << a.output;
  const Result b1 = shell(mpirun(2) + AACHER_BIN " train c.yaml", parts);
  ASSERT_EQ(b1.status, 0) << b1.output;
  const Result b2 = shell(mpirun(2) + AACHER_BIN " train --resume run --set train.epochs=3", parts);
  ASSERT_EQ(b2.status, 0) << b2.output;
  EXPECT_NE(b2.output.find("resuming"), std::string::npos) << b2.output;
  const auto ra = reproducible_rows(whole + "/run/progress.csv"), rb = reproducible_rows(parts + "/run/progress.csv");
  ASSERT_EQ(ra.size(), 3u);
  EXPECT_EQ(ra, rb);
}

TEST(MpiTrain, ResumeRefusesAnotherWorkerCount) {
  NEED_MPIRUN();
  const std::string dir = work_dir("resume_count");
  write(dir + "/c.yaml", point_config(1));
  ASSERT_EQ(shell(mpirun(2) + AACHER_BIN " train c.yaml", dir).status, 0);
  const Result r = shell(AACHER_BIN " train --resume run --set train.epochs=2", dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("it ran on 2 workers, this run has 1"), std::string::npos) << r.output;
}

// train.schedule: overlapped runs as one process: under MPI every rank refuses it, before the run folder changes.
TEST(MpiTrain, OverlappedScheduleIsRefused) {
  NEED_MPIRUN();
  const std::string dir = work_dir("overlapped");
  write(dir + "/c.yaml", point_config(1, "  schedule: overlapped\n"));
  const Result r = shell(mpirun(2) + AACHER_BIN " train c.yaml", dir);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("train.schedule: overlapped runs as one process; under MPI use schedule: exact"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir + "/run/progress.csv"));
  EXPECT_EQ(shell(AACHER_BIN " train c.yaml --set run_dir=alone", dir).status, 0);  // one process: it runs
}

TEST(MpiTrain, SyncCheckStopsWorkersThatDrift) {
  NEED_MPIRUN();
  const std::string dir = work_dir("drift");
  // 20 batches per epoch, checked every 20; rank 1 drifts after batch 25, so the check at 40 catches it.
  write(dir + "/c.yaml", test_env_config("  id: MpiDrift\n  drift_after: 25\n", "", 3, 10, 20));
  const Result r = shell(mpirun(2) + AACHER_BIN " train c.yaml", dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("out of sync at the periodic check (after 40 training batches): rank(s) 1"), std::string::npos)
      << r.output;
  // The last checkpoint (epoch 0) is intact.
  EXPECT_EQ(aacher::host::read_latest(dir + "/run"), "epoch_0000");
  EXPECT_NO_THROW(aacher::host::load_checkpoint(dir + "/run", "epoch_0000"));

  // An agent that ignores the collective is caught before training.
  const std::string dir2 = work_dir("unsynced");
  write(dir2 + "/c.yaml", test_env_config("  id: MpiDrift\n  start_synced: false\n", "", 1, 10, 20));
  const Result r2 = shell(mpirun(2) + AACHER_BIN " train c.yaml", dir2);
  EXPECT_NE(r2.status, 0);
  EXPECT_NE(r2.output.find("out of sync at the start (after 0 training batches): rank(s) 1"), std::string::npos)
      << r2.output;
}

TEST(MpiTrain, EnvFailureOnOneRankStopsTheJob) {
  NEED_MPIRUN();
  const std::string dir = work_dir("env_fails");
  // 6 resets per epoch (4 exploring, 2 test): reset 9 is in epoch 1, after epoch 0's checkpoint.
  write(dir + "/c.yaml", test_env_config(kSmallDdpg, "  fail_rank: 1\n  fail_at_reset: 9\n", 3, 4, 4));
  const Result r = shell(mpirun(2) + AACHER_BIN " train c.yaml", dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("rank 1 of 2: train:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("injected env failure at reset 9"), std::string::npos) << r.output;
  EXPECT_LT(r.seconds, 60) << "the other rank was left waiting";
  EXPECT_EQ(aacher::host::read_latest(dir + "/run"), "epoch_0000");
  EXPECT_NO_THROW(aacher::host::load_checkpoint(dir + "/run", "epoch_0000"));
}

TEST(MpiTrain, KilledRankStopsTheJobAndTheRunResumes) {
  NEED_MPIRUN();
  const std::string dir = work_dir("rank_killed");
  write(dir + "/c.yaml", test_env_config(kSmallDdpg, "  fail_rank: 1\n  fail_at_reset: 9\n  fail_mode: kill\n", 3, 4, 4));
  const Result r = shell(mpirun(2) + AACHER_BIN " train c.yaml", dir);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("rank 1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("signal 9"), std::string::npos) << r.output;
  EXPECT_LT(r.seconds, 60) << "the other rank was left waiting";
  EXPECT_EQ(aacher::host::read_latest(dir + "/run"), "epoch_0000");
  // The same job, without the fault, continues from epoch 1 and completes.
  const Result again = shell(mpirun(2) + AACHER_BIN " train --resume run --set env.fail_rank=-1", dir);
  ASSERT_EQ(again.status, 0) << again.output;
  EXPECT_NE(again.output.find("resuming"), std::string::npos) << again.output;
  EXPECT_EQ(aacher::host::read_csv(dir + "/run/progress.csv").rows.size(), 3u);
}

// SIGTERM to mpirun (as a Slurm cancel or a sweep sends it): mpirun passes it to the ranks, each stops at its next
// step and the first to stop ends the job (MPI_Abort: the others may wait for it in a collective call); the last
// complete checkpoint stays, and the run resumes from it.
TEST(MpiTrain, SigtermStopsEveryRankAndTheRunResumes) {
  NEED_MPIRUN();
  const std::string dir = work_dir("sigterm");
  write(dir + "/c.yaml", point_config(200));
  const std::string rows = "$(cat run/progress.csv 2>/dev/null | wc -l)";
  const Result r = shell("sh -c '" + mpirun(2) + AACHER_BIN " train c.yaml & p=$!; for i in $(seq 600); do [ " + rows +
                             " -ge 3 ] && break; sleep 0.05; done; kill -TERM $p; wait $p'",
                         dir);
  EXPECT_NE(r.status, 0) << r.output;
  // Each rank says it is stopping; the lines written just before MPI_Abort may be lost by mpirun's forwarding.
  EXPECT_NE(r.output.find("SIGTERM: stopping after the current step"), std::string::npos) << r.output;
  const std::string latest = aacher::host::read_latest(dir + "/run");
  ASSERT_FALSE(latest.empty()) << r.output;
  const size_t done = aacher::host::read_csv(dir + "/run/progress.csv").rows.size();
  ASSERT_LT(done, 200u) << "the run finished before the signal";
  // The checkpoint of the last row's epoch, or of the one before when the abort came while rank 0 committed it (a
  // resume drops the rows after its checkpoint).
  EXPECT_TRUE(latest == aacher::host::checkpoint_stem(int64_t(done) - 1) ||
              latest == aacher::host::checkpoint_stem(int64_t(done) - 2))
      << latest << " after " << done << " rows";
  const Result again = shell(mpirun(2) + AACHER_BIN " train --resume run --set train.epochs=" + std::to_string(done + 1),
                             dir);
  ASSERT_EQ(again.status, 0) << again.output;
  EXPECT_NE(again.output.find("resuming"), std::string::npos) << again.output;
  EXPECT_EQ(aacher::host::read_csv(dir + "/run/progress.csv").rows.size(), done + 1);
  EXPECT_EQ(aacher::host::read_latest(dir + "/run"), aacher::host::checkpoint_stem(int64_t(done)));
}

TEST(MpiHost, PlainRunNeedsNoMpiAndTheBinaryDoesNotLinkIt) {
  const std::string dir = work_dir("plain");
  write(dir + "/c.yaml", point_config(1));
  // A missing MPI library does not matter when no launcher is detected.
  const Result r = shell("env -u OMPI_COMM_WORLD_SIZE -u PMIX_RANK -u PMI_RANK AACHER_MPI_LIBRARY=/nonexistent/libaacher_mpi.so " AACHER_BIN
                         " train c.yaml",
                         dir);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output.find("MPI:"), std::string::npos) << r.output;
  const Result elf = shell("readelf -d " AACHER_BIN, dir);
  ASSERT_EQ(elf.status, 0) << elf.output;
  EXPECT_NE(elf.output.find("NEEDED"), std::string::npos);
  EXPECT_EQ(elf.output.find("libmpi"), std::string::npos) << elf.output;
}

TEST(MpiHost, MissingLibraryUnderMpiIsAClearError) {
  const std::string dir = work_dir("no_library");
  write(dir + "/c.yaml", point_config(1));
  const Result r = shell("env AACHER_MPI_LIBRARY=/nonexistent/libaacher_mpi.so " AACHER_BIN " --mpi train c.yaml", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("cannot load the MPI library '/nonexistent/libaacher_mpi.so'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("No such file"), std::string::npos) << r.output;  // dlerror's text
  const Result r2 = shell("env OMPI_COMM_WORLD_SIZE=2 AACHER_MPI_LIBRARY=/nonexistent/x.so " AACHER_BIN " train c.yaml", dir);
  EXPECT_EQ(r2.status, 1);
  EXPECT_NE(r2.output.find("started by an MPI launcher (OMPI_COMM_WORLD_SIZE=2)"), std::string::npos) << r2.output;
}

}  // namespace
