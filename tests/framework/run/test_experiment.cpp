// Tests of the experiment loop: rollouts (thread pool, seeds, early ends), progress.csv, host checkpoints,
// run_train/run_eval driven directly with the test plugins, and `aacher train` killed with SIGKILL and resumed.
#include <dlfcn.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "aacher/file_io.hpp"
#include "aacher/plugin.hpp"
#include "common/log.hpp"
#include "run/checkpoint.hpp"
#include "run/experiment.hpp"
#include "run/progress.hpp"
#include "run/rollout.hpp"
#include "plugin_support.hpp"

extern char **environ;

namespace fs = std::filesystem;
using namespace aacher::host;

namespace {

// ---------------------------------------------------------------------------------------------------------
// The test plugins, loaded with dlopen (tests/support), with a host that logs as `aacher` does.

const aacher_host *logging_host() {
  static const aacher_host h{{AACHER_ABI_MAJOR, AACHER_ABI_MINOR, AACHER_ABI_PATCH}, "test_experiment", nullptr,
                             plugin_log, [](const aacher_host *, const char *) -> const void * { return nullptr; }};
  return &h;
}

const test_support::Library &plugins() {
  static const test_support::Library lib(EXP_TEST_PLUGIN, logging_host());
  return lib;
}

// Resolved settings from a schema's defaults plus overrides (numbers, bools as 0/1; strings apart).
test_support::Overrides overrides(const std::map<std::string, double> &set,
                                  const std::map<std::string, std::string> &strings = {}) {
  test_support::Overrides o(strings.begin(), strings.end());
  for (const auto &[key, value] : set) o.emplace(key, value);
  return o;
}

template <class T>
T *create(const std::string &id, const test_support::Settings &s, std::string &error) {
  return static_cast<T *>(test_support::create(plugins(), id, s, &error));
}

std::string work_dir(const std::string &name) {
  const auto *info = testing::UnitTest::GetInstance()->current_test_info();
  fs::path p = fs::path(EXP_TEST_WORK_DIR) / (std::string(info->test_suite_name()) + "." + info->name()) / name;
  fs::remove_all(p);
  fs::create_directories(p.parent_path());
  return p.string();
}

// One experiment, run through run_train/run_eval.
struct Experiment {
  std::string env_id = "ExpPoint", agent_id = "ExpLinear";
  std::string make_env_id, make_agent_id;  // what the makers create ("" = env_id/agent_id)
  uint64_t seed = 7;
  std::string run_dir;
  std::map<std::string, double> env_set, agent_set;
  bool hardware = false;                 // a hardware section: another ExpPoint instance with hw_set
  std::map<std::string, double> hw_set;  // its env settings
  HardwareInputs hw_in;                  // evaluate, test_episodes, share, max_failed_episodes
  std::map<std::string, double> train_set = {{"epochs", 3},         {"cycles", 3},        {"episodes_per_cycle", 2},
                                             {"batches_per_cycle", 4}, {"test_episodes", 3}};
  std::map<std::string, std::string> train_strings;  // e.g. {"schedule", "overlapped"}
  std::string yaml = "seed: 7\nrun_dir: somewhere\nenv:\n  id: ExpPoint\n";

  int train(bool resume = false) { return with_inputs([&](const ExperimentInputs &in) { return run_train(in, resume); }); }
  int eval(const std::string &checkpoint) {
    return with_inputs([&](const ExperimentInputs &in) { return run_eval(in, checkpoint); });
  }

  template <class F>
  int with_inputs(F f) {
    const std::string eid = make_env_id.empty() ? env_id : make_env_id;
    const std::string aid = make_agent_id.empty() ? agent_id : make_agent_id;
    const aacher_descriptor *ed = plugins().descriptor(eid), *ad = plugins().descriptor(aid);
    const test_support::Settings es(ed, overrides(env_set)), as(ad, overrides(agent_set));
    const test_support::Settings hs(ed, overrides(hw_set));
    const test_support::Settings ts(train_params().data(), static_cast<uint32_t>(train_params().size()),
                                    overrides(train_set, train_strings));
    ExperimentInputs in;
    in.run_dir = run_dir;
    in.resolved_yaml = yaml;
    in.seed = seed;
    in.train = &ts.view;
    in.env_id = env_id;
    in.agent_id = agent_id;
    in.host = plugins().host;
    in.make_env = [&](std::string &error) { return create<aacher_env>(eid, es, error); };
    in.make_agent = [&](std::string &error) { return create<aacher_agent>(aid, as, error); };
    if (hardware) {
      in.hardware = hw_in;
      in.hardware.env_id = eid;
      in.hardware.plugin = "exp_test_plugins";
      in.hardware.make_env = [&](std::string &error) { return create<aacher_env>(eid, hs, error); };
    }
    return f(in);
  }
};

// The table without its timing columns (they hold wall-clock values).
std::vector<std::vector<std::string>> reproducible(const CsvTable &t) {
  std::vector<size_t> keep;
  for (size_t c = 0; c < t.header.size(); ++c)
    if (!is_timing_column(t.header[c])) keep.push_back(c);
  std::vector<std::vector<std::string>> out;
  auto pick = [&](const std::vector<std::string> &row) {
    std::vector<std::string> r;
    for (size_t c : keep) r.push_back(c < row.size() ? row[c] : "<missing>");
    out.push_back(r);
  };
  pick(t.header);
  for (const auto &row : t.rows) pick(row);
  return out;
}

CsvTable progress_of(const std::string &run_dir) { return read_csv((fs::path(run_dir) / "progress.csv").string()); }

size_t column(const CsvTable &t, const std::string &name) {
  for (size_t c = 0; c < t.header.size(); ++c)
    if (t.header[c] == name) return c;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

// Runs f while capturing stderr (where the host logs errors); returns f's result and the text.
template <class F>
int capture_stderr(F f, std::string &text) {
  testing::internal::CaptureStderr();
  const int rc = f();
  text = testing::internal::GetCapturedStderr();
  return rc;
}

// A scripted agent that heads straight for the goal: a = clip(5 (g - ag)), ag = first goal_dim obs entries.
class Oracle : public aacher::sdk::Agent {
 public:
  void setup(const aacher_agent_setup &s) override { setup_ = s; }
  void act(uint32_t n, const float *obs, const float *goal, bool, float *action, float *q) override {
    const uint32_t O = setup_.obs_dim, G = setup_.goal_dim, A = setup_.action_dim;
    for (uint32_t i = 0; i < n; ++i)
      for (uint32_t j = 0; j < A; ++j) {
        const float d = j < G ? goal[i * G + j] - obs[i * O + j] : 0.0f;
        action[i * A + j] = std::clamp(5.0f * d, setup_.action_low[j], setup_.action_high[j]);
        if (q) q[i] = -1.0f;
      }
  }
  void store_episodes(uint32_t, const aacher_episode *) override {}
  void train(uint32_t) override {}
  void update_targets() override {}
  std::vector<std::pair<std::string, double>> metrics() override { return {}; }
  void save(const std::string &, uint32_t) override {}
  void load(const std::string &) override {}

 private:
  aacher_agent_setup setup_{};
};

const aacher_descriptor kOracleDesc = {"Oracle", AACHER_KIND_AGENT, AACHER_AGENT_INTERFACE, "1.0.0", "", nullptr, 0, 0};

struct AgentPtr {
  aacher_agent *a = nullptr;
  ~AgentPtr() {
    if (a) a->destroy(a);
  }
};

std::unique_ptr<EnvBatch> make_batch(const std::string &id, uint32_t n, unsigned threads,
                                     const std::map<std::string, double> &set = {}) {
  const test_support::Settings s(plugins().descriptor(id), overrides(set));
  std::vector<aacher_env *> envs;
  for (uint32_t i = 0; i < n; ++i) {
    std::string error;
    envs.push_back(create<aacher_env>(id, s, error));
    if (!envs.back()) throw std::runtime_error(error);
  }
  return std::make_unique<EnvBatch>(std::move(envs), id, threads);
}

void setup_agent(aacher_agent *a, const GoalLayout &L, uint64_t seed) {
  aacher_agent_setup s{};
  s.obs_dim = L.obs_dim;
  s.goal_dim = L.goal_dim;
  s.action_dim = L.action_dim;
  s.action_low = L.action_low.data();
  s.action_high = L.action_high.data();
  s.max_episode_steps = L.max_episode_steps;
  s.env_id = "ExpPoint";
  s.seed = seed;
  s.threads = 1;
  ASSERT_EQ(a->setup(a, &s), AACHER_OK) << a->last_error(a);
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// progress.csv

TEST(Progress, FormatValueReadsBackExactly) {
  for (double v : {0.0, -0.0, 1.0, 0.1, -1.0 / 3.0, 1e-300, 123456789.123456789, 2.5e17}) {
    const std::string s = format_value(v);
    EXPECT_EQ(std::strtod(s.c_str(), nullptr), v) << s;
  }
  EXPECT_EQ(format_value(NAN), "nan");
  EXPECT_EQ(format_value(0.5), "0.5");
}

TEST(Progress, TimingColumns) {
  for (const char *c : {"time/epoch_s", "time/total_s", "train/updates_per_s", "env/steps_per_s"})
    EXPECT_TRUE(is_timing_column(c)) << c;
  for (const char *c : {"epoch", "test/success_rate", "test/mean_Q", "train/episode", "train/loss"})
    EXPECT_FALSE(is_timing_column(c)) << c;
}

TEST(Progress, HeaderFixedByFirstRowAndResumeDropsLaterRows) {
  const std::string path = work_dir("progress.csv");
  {
    ProgressCsv csv;
    csv.create(path);
    EXPECT_TRUE(csv.append({{"epoch", 0}, {"a,b", 1.5}}).empty());
    const auto unknown = csv.append({{"epoch", 1}, {"new", 2}});  // a_b missing, new unknown
    ASSERT_EQ(unknown.size(), 1u);
    EXPECT_EQ(unknown[0], "new");
    csv.append({{"epoch", 2}, {"a,b", 3}});
  }
  {
    std::ofstream f(path, std::ios::app);
    f << "3,4";  // a row cut off by a kill
  }
  CsvTable t = read_csv(path);
  ASSERT_EQ(t.header, (std::vector<std::string>{"epoch", "a_b"}));
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.rows[1], (std::vector<std::string>{"1", ""}));

  ProgressCsv csv;
  csv.resume(path, 2);
  csv.append({{"epoch", 2}, {"a,b", 9}});
  t = read_csv(path);
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.rows[2], (std::vector<std::string>{"2", "9"}));
  EXPECT_THROW(ProgressCsv().resume(path, 4), std::runtime_error);
}

// ---------------------------------------------------------------------------------------------------------
// host checkpoints

namespace {
HostState sample_state(int64_t epoch) {
  HostState s;
  s.epoch = epoch;
  s.seed = 42;
  s.env_id = "ExpPoint";
  s.agent_id = "ExpLinear";
  s.obs_dim = 2, s.goal_dim = 2, s.action_dim = 2, s.max_episode_steps = 12;
  s.episodes_per_cycle = 2, s.cycles = 3;
  s.config_hash = 0xfeedbeefull;
  s.train_episodes = 6 * (epoch + 1);
  s.total_time_s = 1.25;
  s.agent_file = checkpoint_stem(epoch) + ".agent";
  return s;
}
}  // namespace

TEST(Checkpoint, HostStateRoundTrip) {
  HostState s = sample_state(3);
  s.agent_file_size = 77;
  s.agent_file_hash = 0x0123456789abcdefull;
  const std::string text = serialize_host_state(s);
  const HostState r = parse_host_state(text, "x.state");
  EXPECT_EQ(serialize_host_state(r), text);
  EXPECT_EQ(r.epoch, 3);
  EXPECT_EQ(r.env_id, "ExpPoint");
  EXPECT_EQ(r.agent_file_hash, s.agent_file_hash);
}

TEST(Checkpoint, CorruptedTruncatedOrForeignStateRefused) {
  const std::string text = serialize_host_state(sample_state(1));
  auto message = [](const std::string &t) {
    try {
      parse_host_state(t, "bad.state");
    } catch (const std::runtime_error &e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  std::string flipped = text;
  flipped[flipped.find("train_episodes ") + 15] ^= 1;
  EXPECT_NE(message(flipped).find("corrupted (checksum mismatch)"), std::string::npos) << message(flipped);
  EXPECT_NE(message(text.substr(0, text.size() - 5)).find("truncated"), std::string::npos);
  EXPECT_NE(message(text.substr(0, text.size() / 2)).find("truncated"), std::string::npos);
  EXPECT_NE(message("hello\n").find("not an aacher host state"), std::string::npos);
  std::string v2 = text;
  v2.replace(v2.find(" 1\n"), 3, " 2\n");
  const size_t at = v2.rfind("checksum ");
  v2 = v2.substr(0, at);
  char sum[32];
  std::snprintf(sum, sizeof sum, "%016llx", static_cast<unsigned long long>(aacher::fnv1a64(v2.data(), v2.size())));
  v2 += std::string("checksum ") + sum + "\n";
  EXPECT_NE(message(v2).find("format version 2"), std::string::npos) << message(v2);
}

TEST(Checkpoint, CommitKeepsTheLastTwoEpochsAndChecksTheAgentFile) {
  const std::string run = work_dir("run");
  fs::create_directories(checkpoints_dir(run));
  for (int64_t e = 0; e < 4; ++e) {
    std::ofstream(fs::path(checkpoints_dir(run)) / (checkpoint_stem(e) + ".agent")) << "agent state " << e;
    commit_checkpoint(run, sample_state(e));
  }
  std::ofstream(fs::path(checkpoints_dir(run)) / "epoch_0009.agent.tmp") << "left by a kill";
  std::ofstream(fs::path(checkpoints_dir(run)) / "epoch_0004.state.tmp") << "left by a kill";
  std::ofstream(fs::path(checkpoints_dir(run)) / (checkpoint_stem(4) + ".agent")) << "agent state 4";
  commit_checkpoint(run, sample_state(4));
  std::set<std::string> names;
  for (const auto &e : fs::directory_iterator(checkpoints_dir(run))) names.insert(e.path().filename().string());
  EXPECT_EQ(names, (std::set<std::string>{"epoch_0003.agent", "epoch_0003.state", "epoch_0004.agent",
                                          "epoch_0004.state", "latest"}));
  EXPECT_EQ(read_latest(run), "epoch_0004");
  EXPECT_EQ(load_checkpoint(run, "epoch_0003").epoch, 3);
  std::ofstream(fs::path(checkpoints_dir(run)) / "epoch_0004.agent") << "agent state 5";  // same size, other bytes
  try {
    load_checkpoint(run, "epoch_0004");
    FAIL() << "a mismatched agent file was accepted";
  } catch (const std::runtime_error &e) {
    EXPECT_NE(std::string(e.what()).find("does not match host state"), std::string::npos) << e.what();
  }
}

TEST(Checkpoint, ConfigFingerprintIgnoresRunDir) {
  EXPECT_EQ(config_fingerprint("seed: 1\nrun_dir: a\ntrain:\n  epochs: 2\n"),
            config_fingerprint("seed: 1\nrun_dir: /x/b\ntrain:\n  epochs: 2\n"));
  EXPECT_NE(config_fingerprint("seed: 1\nrun_dir: a\n"), config_fingerprint("seed: 2\nrun_dir: a\n"));
}

// ---------------------------------------------------------------------------------------------------------
// rollouts

TEST(Rollout, DerivedSeedsAreDistinct) {
  std::set<uint64_t> seen;
  for (uint32_t rank = 0; rank < 2; ++rank)
    for (auto use : {SeedUse::train_episode, SeedUse::test_episode})
      for (uint64_t e = 0; e < 5; ++e)
        for (uint64_t c = 0; c < 5; ++c)
          for (uint64_t i = 0; i < 5; ++i) seen.insert(derive_seed(1, rank, use, e, c, i));
  EXPECT_EQ(seen.size(), 2u * 2 * 5 * 5 * 5);
  EXPECT_EQ(derive_seed(1, 0, SeedUse::train_episode, 2, 3, 4), derive_seed(1, 0, SeedUse::train_episode, 2, 3, 4));
  EXPECT_NE(derive_seed(1, 0, SeedUse::train_episode, 2, 3, 4), derive_seed(2, 0, SeedUse::train_episode, 2, 3, 4));
}

TEST(Rollout, OneOrThreeThreadsGiveIdenticalEpisodes) {
  std::vector<std::vector<Episode>> results;
  for (unsigned threads : {1u, 3u}) {
    auto batch = make_batch("ExpPoint", 5, threads, {{"step_delay_us", 50}});
    AgentPtr agent;
    std::string error;
    agent.a = create<aacher_agent>("ExpLinear", test_support::Settings(plugins().descriptor("ExpLinear")), error);
    ASSERT_TRUE(agent.a) << error;
    setup_agent(agent.a, batch->layout(), 11);
    std::vector<uint64_t> seeds = {1, 2, 3, 4, 5};
    std::vector<Episode> eps;
    batch->run(*agent.a, seeds, true, true, eps);  // exploring: the agent's noise stream is used too
    results.push_back(eps);
  }
  ASSERT_EQ(results[0].size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    const Episode &a = results[0][i], &b = results[1][i];
    EXPECT_EQ(a.steps, 12u);
    EXPECT_EQ(a.steps, b.steps);
    EXPECT_EQ(a.obs, b.obs);
    EXPECT_EQ(a.ag, b.ag);
    EXPECT_EQ(a.g, b.g);
    EXPECT_EQ(a.u, b.u);
    EXPECT_EQ(a.reward_sum, b.reward_sum);
    EXPECT_EQ(a.q_sum, b.q_sum);
  }
  EXPECT_NE(results[0][0].obs, results[0][1].obs);  // different seeds, different episodes
}

TEST(Rollout, EpisodesEndEarlyAndArraysLineUp) {
  auto batch = make_batch("ExpPoint", 6, 2, {{"terminate_at_success", 1}, {"max_steps", 30}});
  AgentPtr agent;
  agent.a = aacher::sdk::detail::wrap_agent(std::make_unique<Oracle>(), &kOracleDesc);
  setup_agent(agent.a, batch->layout(), 1);
  std::vector<Episode> eps;
  batch->run(*agent.a, {10, 11, 12, 13, 14, 15}, false, true, eps);
  std::set<uint32_t> lengths;
  for (const Episode &e : eps) {
    const uint32_t T = e.steps;
    lengths.insert(T);
    ASSERT_GT(T, 0u);
    EXPECT_LT(T, 30u);
    EXPECT_TRUE(e.success && e.terminated && !e.truncated);
    ASSERT_EQ(e.obs.size(), (T + 1) * 2u);
    ASSERT_EQ(e.ag.size(), (T + 1) * 2u);
    ASSERT_EQ(e.g.size(), T * 2u);
    ASSERT_EQ(e.u.size(), T * 2u);
    EXPECT_DOUBLE_EQ(e.q_sum, -double(T));
    EXPECT_DOUBLE_EQ(e.reward_sum, -double(T - 1));  // -1 per step until the last one reaches the goal
    for (uint32_t t = 0; t < T; ++t)  // the env's dynamics: obs[t+1] = obs[t] + 0.2 u[t] (inside the walls)
      for (int k = 0; k < 2; ++k) EXPECT_NEAR(e.obs[(t + 1) * 2 + k], e.obs[t * 2 + k] + 0.2f * e.u[t * 2 + k], 1e-5);
    EXPECT_LE(std::hypot(e.ag[T * 2] - e.g[(T - 1) * 2], e.ag[T * 2 + 1] - e.g[(T - 1) * 2 + 1]), 0.15f + 1e-6);
  }
  EXPECT_GT(lengths.size(), 1u);  // not all the same length: the live set really shrinks
}

TEST(Rollout, RefusesEnvWithoutGoalExtension) {
  try {
    make_batch("ExpPlain", 1, 1);
    FAIL() << "accepted";
  } catch (const std::runtime_error &e) {
    EXPECT_NE(std::string(e.what()).find("'ExpPlain' is not a goal env"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------------------------------------------------
// run_train / run_eval

TEST(Train, ProgressCsvColumnsRowsAndRunFolder) {
  Experiment x;
  x.run_dir = work_dir("run");
  ASSERT_EQ(x.train(), 0);
  const CsvTable t = progress_of(x.run_dir);
  const std::vector<std::string> first = {"epoch",      "test/success_rate", "test/mean_Q",
                                          "test/reward", "train/success_rate", "train/episode"};
  ASSERT_GE(t.header.size(), first.size() + 4);
  EXPECT_EQ(std::vector<std::string>(t.header.begin(), t.header.begin() + 6), first);
  const std::vector<std::string> last = {"time/epoch_s", "time/total_s", "train/updates_per_s", "env/steps_per_s",
                                         "time/act_s",   "time/env_s",   "time/store_s",        "time/train_s"};
  EXPECT_EQ(std::vector<std::string>(t.header.end() - 8, t.header.end()), last);
  for (const char *agent_metric : {"train/loss", "stats/d00", "buffer/transitions", "stats/target_updates"})
    EXPECT_NE(std::find(t.header.begin(), t.header.end(), agent_metric), t.header.end()) << agent_metric;
  ASSERT_EQ(t.rows.size(), 3u);
  for (size_t r = 0; r < 3; ++r) {
    ASSERT_EQ(t.rows[r].size(), t.header.size());
    EXPECT_EQ(t.rows[r][0], std::to_string(r));
    EXPECT_EQ(t.rows[r][column(t, "train/episode")], std::to_string(6 * (r + 1)));  // 3 cycles x 2 episodes
    EXPECT_EQ(t.rows[r][column(t, "buffer/transitions")], std::to_string(6 * 12 * (r + 1)));
    EXPECT_EQ(t.rows[r][column(t, "stats/target_updates")], std::to_string(3 * (r + 1)));  // one per cycle
    // The fraction of the 3 test episodes whose last step reached the goal. An episode that ends there earned 0
    // at its last step and at least -11 in all; one that does not ends on -1: so the mean summed reward lies
    // within -12 + success_rate and -(1 - success_rate).
    const double sr = std::stod(t.rows[r][column(t, "test/success_rate")]);
    const double successes = sr * 3;
    EXPECT_NEAR(successes, std::round(successes), 1e-9) << "test/success_rate " << sr << " is not k/3";
    EXPECT_GE(successes, -1e-9);
    EXPECT_LE(successes, 3 + 1e-9);
    const double reward = std::stod(t.rows[r][column(t, "test/reward")]);
    EXPECT_GE(reward, -12 + sr - 1e-9) << "test/success_rate " << sr;
    EXPECT_LE(reward, -(1 - sr) + 1e-9) << "test/success_rate " << sr;
    EXPECT_GT(std::stod(t.rows[r][column(t, "env/steps_per_s")]), 0);
    double phases = 0;  // the phases are parts of the epoch
    for (const char *phase : {"time/act_s", "time/env_s", "time/store_s", "time/train_s"}) {
      const double v = std::stod(t.rows[r][column(t, phase)]);
      EXPECT_GT(v, 0) << phase;
      phases += v;
    }
    EXPECT_LE(phases, std::stod(t.rows[r][column(t, "time/epoch_s")]));
  }
  EXPECT_EQ(aacher::read_file((fs::path(x.run_dir) / "config.yaml").string()), x.yaml);
  EXPECT_TRUE(fs::exists(fs::path(x.run_dir) / "log.txt"));
  const std::string machine = aacher::read_file((fs::path(x.run_dir) / "machine.txt").string());
  EXPECT_EQ(machine.rfind("epoch 0: ", 0), 0u) << machine;  // one line: the machine of the run's epochs 0-2
  EXPECT_EQ(std::count(machine.begin(), machine.end(), '\n'), 1) << machine;
  EXPECT_EQ(read_latest(x.run_dir), "epoch_0002");
  EXPECT_TRUE(fs::exists(fs::path(checkpoints_dir(x.run_dir)) / "epoch_0001.agent"));
  EXPECT_FALSE(fs::exists(fs::path(checkpoints_dir(x.run_dir)) / "epoch_0000.agent"));
}

TEST(Train, TheLinearAgentLearnsToReach) {
  Experiment x;
  x.run_dir = work_dir("run");
  x.train_set["epochs"] = 4;
  x.train_set["test_episodes"] = 10;
  ASSERT_EQ(x.train(), 0);
  const CsvTable t = progress_of(x.run_dir);
  EXPECT_NEAR(std::stod(t.rows.back()[column(t, "stats/d00")]), 0.2, 0.02);  // the true dynamics
  EXPECT_GE(std::stod(t.rows.back()[column(t, "test/success_rate")]), 0.8);
}

TEST(Train, SameSeedSameCsvOtherSeedOtherCsv) {
  Experiment a, b, c;
  a.run_dir = work_dir("a");
  b.run_dir = work_dir("b");
  c.run_dir = work_dir("c");
  c.seed = 8;
  ASSERT_EQ(a.train(), 0);
  ASSERT_EQ(b.train(), 0);
  ASSERT_EQ(c.train(), 0);
  EXPECT_EQ(reproducible(progress_of(a.run_dir)), reproducible(progress_of(b.run_dir)));
  EXPECT_NE(reproducible(progress_of(a.run_dir)), reproducible(progress_of(c.run_dir)));
}

TEST(Train, RolloutThreadsDoNotChangeResults) {
  Experiment a, b;
  a.run_dir = work_dir("one_thread");
  b.run_dir = work_dir("three_threads");
  for (Experiment *x : {&a, &b}) {
    x->train_set["episodes_per_cycle"] = 4;
    x->train_set["test_episodes"] = 6;  // two test batches, the last one partial
  }
  b.train_set["rollout_threads"] = 3;
  ASSERT_EQ(a.train(), 0);
  ASSERT_EQ(b.train(), 0);
  EXPECT_EQ(reproducible(progress_of(a.run_dir)), reproducible(progress_of(b.run_dir)));
}

// train.schedule: overlapped. The agent counts the snapshot acts that ran while its train() did: the next cycle's
// rollouts really run beside the batches (train sleeps 3 ms per batch, a step 1 ms: every cycle but the epoch's
// last has 12 ms of both). The results are reproducible, differ from the exact schedule's (older policy, the
// snapshot's own noise), and a resumed run ends as an uninterrupted one.
TEST(Train, OverlappedScheduleRollsOutBesideTrainReproduciblyAndResumes) {
  Experiment a;
  a.agent_set = {{"snapshot", 1}, {"train_sleep_us", 3000}};
  a.env_set = {{"step_delay_us", 1000}};
  a.train_strings = {{"schedule", "overlapped"}};
  a.train_set["epochs"] = 4;
  Experiment b = a, exact = a, cut = a;
  a.run_dir = work_dir("a");
  b.run_dir = work_dir("b");
  exact.run_dir = work_dir("exact");
  exact.train_strings.clear();
  ASSERT_EQ(a.train(), 0);
  ASSERT_EQ(b.train(), 0);
  ASSERT_EQ(exact.train(), 0);
  const CsvTable t = progress_of(a.run_dir);
  EXPECT_GT(std::stod(t.rows.back()[column(t, "stats/acts_beside_train")]), 0);
  // That count depends on thread timing; every other column must not.
  auto results = [](const std::string &run_dir) {
    CsvTable t = progress_of(run_dir);
    const size_t c = column(t, "stats/acts_beside_train");
    t.header.erase(t.header.begin() + long(c));
    for (auto &row : t.rows) row.erase(row.begin() + long(c));
    return reproducible(t);
  };
  EXPECT_GT(std::stod(t.rows.back()[column(t, "time/overlap_s")]), 0);
  EXPECT_EQ(t.rows.back()[column(t, "train/episode")], "24");  // 4 epochs x 3 cycles x 2 episodes, none lost
  EXPECT_EQ(t.rows.back()[column(t, "buffer/transitions")], std::to_string(24 * 12));
  EXPECT_EQ(t.rows.back()[column(t, "stats/target_updates")], "12");
  EXPECT_EQ(results(a.run_dir), results(b.run_dir));
  EXPECT_NE(results(a.run_dir), results(exact.run_dir));
  const CsvTable e = progress_of(exact.run_dir);
  EXPECT_EQ(std::find(e.header.begin(), e.header.end(), "time/overlap_s"), e.header.end());

  // Resumed from epoch 2's checkpoint, as after a kill during epoch 3.
  cut.run_dir = work_dir("cut");
  fs::copy(a.run_dir, cut.run_dir, fs::copy_options::recursive);
  fs::remove(fs::path(checkpoints_dir(cut.run_dir)) / "epoch_0003.state");
  aacher::write_file_atomic((fs::path(checkpoints_dir(cut.run_dir)) / "latest").string(), "epoch_0002\n");
  ASSERT_EQ(cut.train(true), 0);
  EXPECT_EQ(results(cut.run_dir), results(a.run_dir));
}

// An env failure on the rollout thread (instance 0's step 15: cycle 1's episodes, collected beside cycle 0's
// batches) ends the run as on the main thread: with the env's message, nothing of the epoch written.
TEST(Train, OverlappedScheduleReportsAnEnvFailureOfTheRolloutThread) {
  Experiment x;
  x.run_dir = work_dir("failing");
  x.agent_set = {{"snapshot", 1}};
  x.env_set = {{"fail_step", 15}};
  x.train_strings = {{"schedule", "overlapped"}};
  std::string err;
  EXPECT_EQ(capture_stderr([&] { return x.train(); }, err), 1);
  EXPECT_NE(err.find("step 15 failed (fail_step)"), std::string::npos) << err;
  EXPECT_TRUE(progress_of(x.run_dir).rows.empty());
}

TEST(Train, OverlappedScheduleRefusedWithoutTheSnapshotOrWithAHardwareShare) {
  Experiment plain;
  plain.run_dir = work_dir("plain");
  plain.train_strings = {{"schedule", "overlapped"}};
  std::string err;
  EXPECT_EQ(capture_stderr([&] { return plain.train(); }, err), 2);
  EXPECT_NE(err.find("train.schedule: overlapped needs the agent's 'aacher.policy_snapshot/1' extension, which "
                     "agent 'ExpLinear' does not offer"),
            std::string::npos)
      << err;
  EXPECT_FALSE(fs::exists(fs::path(plain.run_dir) / "progress.csv"));
  EXPECT_FALSE(fs::exists(fs::path(plain.run_dir) / "config.yaml"));

  Experiment hw;
  hw.run_dir = work_dir("hw");
  hw.agent_set = {{"snapshot", 1}};
  hw.train_strings = {{"schedule", "overlapped"}};
  hw.hardware = true;
  hw.hw_in.share = 0.5;
  EXPECT_EQ(capture_stderr([&] { return hw.train(); }, err), 2);
  EXPECT_NE(err.find("train.schedule: overlapped cannot collect hardware episodes (hardware.share > 0)"),
            std::string::npos)
      << err;
}

TEST(Train, ResumeFromAnEarlierCheckpointGivesTheSameCsv) {
  Experiment whole;
  whole.run_dir = work_dir("whole");
  whole.train_set["epochs"] = 4;
  ASSERT_EQ(whole.train(), 0);

  // The state a kill during epoch 3 leaves: the checkpoint of epoch 2 is the latest, progress.csv has a row
  // for epoch 3 cut off half way, and epoch 3's agent file was written but not committed.
  Experiment cut = whole;
  cut.run_dir = work_dir("cut");
  fs::copy(whole.run_dir, cut.run_dir, fs::copy_options::recursive);
  fs::remove(fs::path(checkpoints_dir(cut.run_dir)) / "epoch_0003.state");
  aacher::write_file_atomic((fs::path(checkpoints_dir(cut.run_dir)) / "latest").string(), "epoch_0002\n");
  const std::string csv = (fs::path(cut.run_dir) / "progress.csv").string();
  std::string text = aacher::read_file(csv);
  text.resize(text.rfind('\n', text.size() - 2) + 1 + 7);
  aacher::write_file_atomic(csv, text);

  ASSERT_EQ(cut.train(true), 0);
  EXPECT_EQ(reproducible(progress_of(cut.run_dir)), reproducible(progress_of(whole.run_dir)));
  EXPECT_EQ(progress_of(cut.run_dir).rows.size(), 4u);
  EXPECT_EQ(read_latest(cut.run_dir), "epoch_0003");
  // machine.txt gains a line for the resumed process, which ran epoch 3 on.
  const std::string machine_txt = (fs::path(cut.run_dir) / "machine.txt").string();
  const std::string first = aacher::read_file((fs::path(whole.run_dir) / "machine.txt").string());
  EXPECT_EQ(aacher::read_file(machine_txt), first + "epoch 3: " + first.substr(std::string("epoch 0: ").size()));

  // Resuming a complete run does nothing and keeps the CSV and machine.txt.
  const std::string before = aacher::read_file(machine_txt);
  ASSERT_EQ(cut.train(true), 0);
  EXPECT_EQ(reproducible(progress_of(cut.run_dir)), reproducible(progress_of(whole.run_dir)));
  EXPECT_EQ(aacher::read_file(machine_txt), before);
}

TEST(Train, ResumeBeforeTheFirstCheckpointStartsOver) {
  Experiment whole, early;
  whole.run_dir = work_dir("whole");
  early.run_dir = work_dir("early");
  ASSERT_EQ(whole.train(), 0);
  fs::create_directories(early.run_dir);
  std::ofstream(fs::path(early.run_dir) / "progress.csv") << "epoch,test/succ";  // killed in epoch 0
  ASSERT_EQ(early.train(true), 0);
  EXPECT_EQ(reproducible(progress_of(early.run_dir)), reproducible(progress_of(whole.run_dir)));
}

// A damaged latest checkpoint (epoch 2 of 3; epoch 1's is kept beside it): --resume names the file, continues
// from epoch 1 and ends where the uninterrupted run ended, progress.csv and the final agent file alike.
TEST(Train, ResumeFallsBackPastADamagedLatestCheckpoint) {
  Experiment whole;
  whole.run_dir = work_dir("whole");
  ASSERT_EQ(whole.train(), 0);
  const std::string final_agent = aacher::read_file(fs::path(checkpoints_dir(whole.run_dir)) / "epoch_0002.agent");
  auto replace = [](const fs::path &p, size_t at, char c) {
    std::string text = aacher::read_file(p.string());
    text[at] = c;
    aacher::write_file_atomic(p.string(), text);
  };
  auto cut = [](const fs::path &p, double keep) {
    const std::string text = aacher::read_file(p.string());
    aacher::write_file_atomic(p.string(), text.substr(0, size_t(double(text.size()) * keep)));
  };
  struct Damage {
    std::string name;
    std::function<void(const fs::path &)> apply;  // on the checkpoints folder
    std::string said;                             // what the warning must name
  };
  const std::vector<Damage> damages = {
      {"corrupt_state",
       [&](const fs::path &d) {
         const std::string text = aacher::read_file((d / "epoch_0002.state").string());
         replace(d / "epoch_0002.state", text.find("train_episodes ") + 15, '9');
       },
       "epoch_0002.state' is corrupted (checksum mismatch)"},
      {"truncated_state", [&](const fs::path &d) { cut(d / "epoch_0002.state", 0.8); },
       "epoch_0002.state' is truncated"},
      {"truncated_agent", [&](const fs::path &d) { cut(d / "epoch_0002.agent", 0.5); },
       "epoch_0002.agent' does not match host state"},
      {"corrupt_agent", [&](const fs::path &d) { replace(d / "epoch_0002.agent", 40, '#'); },
       "hash differs"},
      {"missing_agent", [&](const fs::path &d) { fs::remove(d / "epoch_0002.agent"); },
       "epoch_0002.agent': No such file"},
  };
  for (const Damage &damage : damages) {
    SCOPED_TRACE(damage.name);
    Experiment x = whole;
    x.run_dir = work_dir(damage.name);
    fs::copy(whole.run_dir, x.run_dir, fs::copy_options::recursive);
    damage.apply(checkpoints_dir(x.run_dir));
    std::string err;
    ASSERT_EQ(capture_stderr([&] { return x.train(true); }, err), 0) << err;
    EXPECT_NE(err.find("checkpoint 'epoch_0002' of '" + x.run_dir + "' cannot be used"), std::string::npos) << err;
    EXPECT_NE(err.find(damage.said), std::string::npos) << err;
    EXPECT_NE(err.find("continuing from the older checkpoint 'epoch_0001' instead of 'epoch_0002'"),
              std::string::npos) << err;
    EXPECT_EQ(reproducible(progress_of(x.run_dir)), reproducible(progress_of(whole.run_dir)));
    EXPECT_EQ(read_latest(x.run_dir), "epoch_0002");
    EXPECT_EQ(aacher::read_file(fs::path(checkpoints_dir(x.run_dir)) / "epoch_0002.agent"), final_agent);
  }

  // A `latest` that names nothing: every checkpoint kept is tried, newest first (epoch 2 is intact: complete).
  Experiment bad_latest = whole;
  bad_latest.run_dir = work_dir("bad_latest");
  fs::copy(whole.run_dir, bad_latest.run_dir, fs::copy_options::recursive);
  aacher::write_file_atomic((fs::path(checkpoints_dir(bad_latest.run_dir)) / "latest").string(), "epoch_00\x01");
  std::string err;
  ASSERT_EQ(capture_stderr([&] { return bad_latest.train(true); }, err), 0) << err;
  EXPECT_NE(err.find("does not name a checkpoint"), std::string::npos) << err;
  EXPECT_NE(err.find("the run is already complete (3 epochs)"), std::string::npos) << err;
  EXPECT_EQ(reproducible(progress_of(bad_latest.run_dir)), reproducible(progress_of(whole.run_dir)));

  // Both kept checkpoints damaged: refused, naming each, and nothing is changed.
  Experiment none = whole;
  none.run_dir = work_dir("none_intact");
  fs::copy(whole.run_dir, none.run_dir, fs::copy_options::recursive);
  cut(fs::path(checkpoints_dir(none.run_dir)) / "epoch_0002.state", 0.5);
  cut(fs::path(checkpoints_dir(none.run_dir)) / "epoch_0001.agent", 0.5);
  const std::string csv_before = aacher::read_file((fs::path(none.run_dir) / "progress.csv").string());
  EXPECT_EQ(capture_stderr([&] { return none.train(true); }, err), 1);
  EXPECT_NE(err.find("no checkpoint is intact (epoch_0002: host state '"), std::string::npos) << err;
  EXPECT_NE(err.find("; epoch_0001: agent checkpoint '"), std::string::npos) << err;
  EXPECT_EQ(aacher::read_file((fs::path(none.run_dir) / "progress.csv").string()), csv_before);
}

TEST(Train, ResumeRefusesAnotherEnvAgentOrSpec) {
  Experiment x;
  x.run_dir = work_dir("run");
  x.train_set["epochs"] = 1;
  ASSERT_EQ(x.train(), 0);
  std::string err;
  Experiment other_agent = x;
  other_agent.agent_id = "SomeOtherAgent";
  other_agent.make_agent_id = "ExpLinear";
  EXPECT_EQ(capture_stderr([&] { return other_agent.train(true); }, err), 1);
  EXPECT_NE(err.find("written by agent 'ExpLinear', this config uses 'SomeOtherAgent'"), std::string::npos) << err;

  Experiment other_env = x;
  other_env.env_id = "OtherPoint";
  other_env.make_env_id = "ExpPoint";
  EXPECT_EQ(capture_stderr([&] { return other_env.train(true); }, err), 1);
  EXPECT_NE(err.find("written for env 'ExpPoint', this config uses 'OtherPoint'"), std::string::npos) << err;

  Experiment other_spec = x;
  other_spec.env_set["max_steps"] = 20;
  EXPECT_EQ(capture_stderr([&] { return other_spec.train(true); }, err), 1);
  EXPECT_NE(err.find("the env spec differs"), std::string::npos) << err;

  Experiment other_seed = x;
  other_seed.seed = 99;
  EXPECT_EQ(capture_stderr([&] { return other_seed.train(true); }, err), 1);
  EXPECT_NE(err.find("it used seed 7, this config 99"), std::string::npos) << err;
}

TEST(Train, RefusesEnvWithoutGoalExtension) {
  Experiment x;
  x.run_dir = work_dir("run");
  x.env_id = "ExpPlain";
  std::string err;
  EXPECT_EQ(capture_stderr([&] { return x.train(); }, err), 1);
  EXPECT_NE(err.find("env 'ExpPlain' is not a goal env"), std::string::npos) << err;
}

// The hardware section with another ExpPoint instance standing in for an arm: 1 of the 2 training episodes of
// each cycle (share 0.5) runs on it, 3 epochs x 3 cycles = 9 hardware episodes.
Experiment with_hardware(const std::string &name) {
  Experiment x;
  x.run_dir = work_dir(name);
  x.hardware = true;
  x.hw_in.share = 0.5;
  x.hw_in.max_failed_episodes = 3;
  return x;
}

TEST(Hardware, FailedHardwareEpisodesAreSkippedWithAWarning) {
  Experiment x = with_hardware("run");
  // Its resets 1 and 2 fail, and its step 30 (reset 4's episode, steps 25..36).
  x.hw_set = {{"fail_resets_from", 1}, {"fail_resets", 2}, {"fail_step", 30}};
  std::string err;
  ASSERT_EQ(capture_stderr([&] { return x.train(); }, err), 0) << err;
  EXPECT_NE(err.find("hardware env 'ExpPoint' (exp_test_plugins): epoch 1/3 cycle 2 hardware training episode 1 "
                     "skipped (1 of hardware.max_failed_episodes 3): env 'ExpPoint' instance 0: reset failed: reset 1 "
                     "refused"), std::string::npos) << err;
  EXPECT_NE(err.find("skipped (2 of hardware.max_failed_episodes 3)"), std::string::npos) << err;
  EXPECT_NE(err.find("skipped (3 of hardware.max_failed_episodes 3): env 'ExpPoint' instance 0: step failed: step 30 "
                     "failed"), std::string::npos) << err;
  const CsvTable t = progress_of(x.run_dir);
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.rows[0][column(t, "train/episode")], "4");   // 3 sim + 1 hardware (2 failed)
  EXPECT_EQ(t.rows[1][column(t, "train/episode")], "9");   // + 3 sim + 2 hardware (1 failed)
  EXPECT_EQ(t.rows[2][column(t, "train/episode")], "15");  // + 3 + 3
  for (const auto &row : t.rows) {
    const double v = std::stod(row[column(t, "hardware/train_success_rate")]);
    EXPECT_TRUE(v >= 0 && v <= 1) << v;
  }

  // Test episodes on it after each epoch: a failed one is skipped the same way, the others are measured.
  Experiment tests = with_hardware("tests");
  tests.hw_in.share = 0;
  tests.hw_in.evaluate = "each_epoch";
  tests.hw_in.test_episodes = 2;
  tests.hw_set = {{"fail_resets_from", 1}, {"fail_resets", 1}};
  ASSERT_EQ(capture_stderr([&] { return tests.train(); }, err), 0) << err;
  EXPECT_NE(err.find("epoch 1/3 hardware test episode skipped (1 of hardware.max_failed_episodes 3)"),
            std::string::npos) << err;
  const CsvTable tt = progress_of(tests.run_dir);
  ASSERT_EQ(tt.rows.size(), 3u);
  EXPECT_NE(tt.rows[0][column(tt, "hardware/success_rate")], "nan");
}

TEST(Hardware, ARunWhoseHardwareKeepsFailingStopsWithItsLastCheckpointIntact) {
  Experiment x = with_hardware("run");
  x.hw_in.max_failed_episodes = 1;
  x.hw_set = {{"fail_resets_from", 4}};  // epoch 2's second hardware episode on: every reset fails
  std::string err;
  EXPECT_EQ(capture_stderr([&] { return x.train(); }, err), 1);
  EXPECT_NE(err.find("epoch 2/3 cycle 2 hardware training episode 1 skipped (1 of hardware.max_failed_episodes 1)"),
            std::string::npos) << err;
  const std::string ckpt = (fs::path(checkpoints_dir(x.run_dir)) / "epoch_0000").string();
  EXPECT_NE(err.find("hardware env 'ExpPoint' (exp_test_plugins): 2 hardware episodes failed, more than "
                     "hardware.max_failed_episodes 1; the last, epoch 2/3 cycle 3 hardware training episode 1: env "
                     "'ExpPoint' instance 0: reset failed: reset 5 refused (fail_resets_from). The run stops here; its "
                     "last checkpoint '" + ckpt + "' is intact: clear the fault, then `aacher train --resume " +
                     x.run_dir + "`"), std::string::npos) << err;
  EXPECT_EQ(read_latest(x.run_dir), "epoch_0000");
  EXPECT_NO_THROW(load_checkpoint(x.run_dir, "epoch_0000"));
  EXPECT_EQ(progress_of(x.run_dir).rows.size(), 1u);

  // The fault cleared, the run continues from that checkpoint to the end.
  x.hw_set.clear();
  ASSERT_EQ(capture_stderr([&] { return x.train(true); }, err), 0) << err;
  EXPECT_EQ(progress_of(x.run_dir).rows.size(), 3u);
  EXPECT_EQ(read_latest(x.run_dir), "epoch_0002");
}

// A persistent fault (every step a protective stop, reported as a truncation with a "reason") makes every
// hardware episode a failed one: the run stops after max_failed_episodes of them, its last checkpoint intact,
// instead of running to the end with one stop per episode. Test episodes ended by a fault are skipped alike.
TEST(Hardware, EpisodesEndedByAFaultCountAsFailed) {
  Experiment x = with_hardware("run");
  x.hw_in.max_failed_episodes = 3;
  x.hw_set = {{"fault_from_step", 1}};
  std::string err;
  EXPECT_EQ(capture_stderr([&] { return x.train(); }, err), 1);
  EXPECT_NE(err.find("epoch 1/3 cycle 1 hardware training episode 1 skipped (1 of hardware.max_failed_episodes 3): "
                     "env 'ExpPoint' instance 0: episode ended by a fault at step 1 of 12: protective stop "
                     "(fault_from_step)"), std::string::npos) << err;
  EXPECT_NE(err.find("4 hardware episodes failed, more than hardware.max_failed_episodes 3; the last, epoch 2/3 "
                     "cycle 1 hardware training episode 1"), std::string::npos) << err;
  ASSERT_EQ(progress_of(x.run_dir).rows.size(), 1u);
  const CsvTable t = progress_of(x.run_dir);
  EXPECT_EQ(t.rows[0][column(t, "train/episode")], "3");  // the sim episodes only: the faulted ones are not stored
  EXPECT_EQ(read_latest(x.run_dir), "epoch_0000");

  Experiment tests = with_hardware("tests");
  tests.hw_in.share = 0;
  tests.hw_in.evaluate = "each_epoch";
  tests.hw_in.test_episodes = 1;
  tests.hw_in.max_failed_episodes = 5;
  tests.hw_set = {{"fault_from_step", 20}};  // the second test episode (12 steps each) on
  ASSERT_EQ(capture_stderr([&] { return tests.train(); }, err), 0) << err;
  EXPECT_NE(err.find("epoch 2/3 hardware test episode skipped (1 of hardware.max_failed_episodes 5): env 'ExpPoint' "
                     "instance 0: episode ended by a fault at step 8 of 12"), std::string::npos) << err;
  const CsvTable tt = progress_of(tests.run_dir);
  ASSERT_EQ(tt.rows.size(), 3u);
  EXPECT_NE(tt.rows[0][column(tt, "hardware/success_rate")], "nan");
  EXPECT_EQ(tt.rows[1][column(tt, "hardware/success_rate")], "nan");  // its one episode was skipped
}

// A run folder must be one of its own, refused before anything is written: the root of the file system, the
// home folder, a folder of other files; and a symbolic link for checkpoints/ is never followed (a fresh start
// deletes the checkpoints it finds there).
TEST(Train, RefusesARunFolderThatIsNotOneOfItsOwn) {
  auto listing = [](const fs::path &dir) {
    std::set<std::string> out;
    for (const auto &e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
    return out;
  };
  Experiment x;
  std::string err;
  const std::set<std::string> root_before = listing("/");
  x.run_dir = "/";
  EXPECT_EQ(capture_stderr([&] { return x.train(); }, err), 2);
  EXPECT_NE(err.find("run_dir '/': it is the root of the file system"), std::string::npos) << err;
  const std::set<std::string> root_after = listing("/");
  for (const char *made : {"config.yaml", "progress.csv", "log.txt", "machine.txt", "checkpoints"})
    if (!root_before.count(made) && root_after.count(made)) {  // a run written into / (as root): cleaned up
      ADD_FAILURE() << "/" << made << " was written";
      fs::remove_all(fs::path("/") / made);
    }

  const fs::path home = work_dir("home");
  fs::create_directories(home / "notes");
  std::ofstream(home / "todo.txt") << "mine\n";
  const char *old_home = std::getenv("HOME");
  const std::string saved_home = old_home ? old_home : "";
  setenv("HOME", home.c_str(), 1);
  x.run_dir = home.string();
  EXPECT_EQ(capture_stderr([&] { return x.train(); }, err), 2);
  if (old_home) setenv("HOME", saved_home.c_str(), 1); else unsetenv("HOME");
  EXPECT_NE(err.find("it is the home folder"), std::string::npos) << err;
  EXPECT_EQ(listing(home), (std::set<std::string>{"notes", "todo.txt"}));

  x.run_dir = (home / "notes").string();  // not home, but a folder of other files
  std::ofstream(home / "notes" / "a.txt") << "mine\n";
  EXPECT_EQ(capture_stderr([&] { return x.train(); }, err), 2);
  EXPECT_NE(err.find("it is a folder that holds other files than a run's (a.txt) and no config.yaml"),
            std::string::npos) << err;
  EXPECT_EQ(listing(home / "notes"), (std::set<std::string>{"a.txt"}));

  // What a start cut short leaves (log.txt, an empty checkpoints/) and an empty folder are run folders.
  x.run_dir = work_dir("cut_short");
  fs::create_directories(fs::path(x.run_dir) / "checkpoints");
  std::ofstream(fs::path(x.run_dir) / "log.txt") << "started\n";
  EXPECT_EQ(capture_stderr([&] { return x.train(); }, err), 0) << err;
  x.run_dir = work_dir("empty");
  fs::create_directories(x.run_dir);
  EXPECT_EQ(capture_stderr([&] { return x.train(); }, err), 0) << err;

  // checkpoints/ a link to another run's: refused, and that run's checkpoints stay.
  Experiment other;
  other.run_dir = work_dir("other");
  ASSERT_EQ(other.train(), 0);
  std::map<std::string, std::string> kept;  // every file of the other run's checkpoints, with its bytes
  for (const auto &e : fs::directory_iterator(checkpoints_dir(other.run_dir)))
    kept[e.path().filename().string()] = aacher::read_file(e.path().string());
  x.run_dir = work_dir("linked");
  fs::create_directories(x.run_dir);
  fs::create_directory_symlink(checkpoints_dir(other.run_dir), checkpoints_dir(x.run_dir));
  EXPECT_EQ(capture_stderr([&] { return x.train(); }, err), 2);
  EXPECT_NE(err.find("its checkpoints/ is a symbolic link, which aacher never follows"), std::string::npos) << err;
  std::map<std::string, std::string> now;
  for (const auto &e : fs::directory_iterator(checkpoints_dir(other.run_dir)))
    now[e.path().filename().string()] = aacher::read_file(e.path().string());
  EXPECT_TRUE(now == kept) << "the other run's checkpoints were changed";
}

TEST(Eval, RunsTestEpisodesFromACheckpoint) {
  Experiment x;
  x.run_dir = work_dir("run");
  x.train_set["epochs"] = 4;
  ASSERT_EQ(x.train(), 0);
  x.train_set["test_episodes"] = 20;
  for (const std::string &ckpt :
       {x.run_dir, (fs::path(checkpoints_dir(x.run_dir)) / "epoch_0003.agent").string()}) {
    testing::internal::CaptureStdout();
    const int rc = x.eval(ckpt);
    const std::string out = testing::internal::GetCapturedStdout();
    ASSERT_EQ(rc, 0) << ckpt;
    EXPECT_NE(out.find("test/episodes 20\n"), std::string::npos) << out;
    const size_t at = out.find("test/success_rate ");
    ASSERT_NE(at, std::string::npos) << out;
    EXPECT_GE(std::stod(out.substr(at + 18)), 0.8) << out;  // the trained linear agent reaches
    EXPECT_NE(out.find("test/mean_Q "), std::string::npos);
    EXPECT_NE(out.find("test/reward "), std::string::npos);
  }
  std::string err;
  EXPECT_EQ(capture_stderr([&] { return x.eval(x.run_dir + "/nothing_here"); }, err), 1);
  EXPECT_NE(err.find("does not exist"), std::string::npos) << err;
  Experiment other = x;
  other.env_set["max_steps"] = 20;  // another env shape: the agent itself refuses the file
  EXPECT_EQ(capture_stderr([&] { return other.eval(x.run_dir); }, err), 1);
  EXPECT_NE(err.find("other shapes"), std::string::npos) << err;
}

// ---------------------------------------------------------------------------------------------------------
// `aacher train`, killed with SIGKILL mid-epoch, then `aacher train --resume`

namespace {

#ifdef EXP_AACHER_BIN
pid_t spawn_aacher(const std::vector<std::string> &args, const std::string &log) {
  std::vector<std::string> argv_s = {EXP_AACHER_BIN};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char *> argv;
  for (auto &s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_s = {"AACHER_PLUGIN_PATH=" + fs::path(EXP_TEST_PLUGIN).parent_path().string()};
  for (char **e = environ; *e; ++e)
    if (std::string(*e).rfind("AACHER_PLUGIN_PATH=", 0) != 0) env_s.push_back(*e);
  std::vector<char *> envp;
  for (auto &s : env_s) envp.push_back(s.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

int wait_exit(pid_t pid) {
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// How the process ended within `seconds` ("exit 143", "killed by signal 15"), or "still running" (then killed).
std::string wait_ending(pid_t pid, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return "still running";
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status))
                           : "killed by signal " + std::to_string(WTERMSIG(status));
}

// Waits until progress.csv in `run` has `rows` rows (at most 30 s).
void wait_for_rows(const std::string &run, size_t rows) {
  const std::string csv = (fs::path(run) / "progress.csv").string();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(csv) && read_csv(csv).rows.size() >= rows) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

size_t lines_of(const std::string &path) {
  std::ifstream f(path);
  size_t n = 0;
  for (std::string line; std::getline(f, line);) ++n;
  return n;
}

// The SIGKILL tests' run, written to <dir>/exp.yaml (its path returned): ExpPoint sleeping step_delay_us per step,
// ExpLinear 5 ms per batch, 5 epochs of 4 cycles x 2 episodes and 4 batches, 2 test episodes.
std::string write_sigkill_config(const std::string &dir, int seed, int step_delay_us) {
  fs::create_directories(dir);
  const std::string config = (fs::path(dir) / "exp.yaml").string();
  std::ofstream(config) << "seed: " << seed << "\nenv:\n  id: ExpPoint\n  step_delay_us: " << step_delay_us
                        << "\nagent:\n  id: ExpLinear\n  train_sleep_us: 5000\n"
                           "train:\n  epochs: 5\n  cycles: 4\n  episodes_per_cycle: 2\n  batches_per_cycle: 4\n"
                           "  test_episodes: 2\n";
  return config;
}
#endif

}  // namespace

TEST(Cli, ProfilePrintsEveryPhase) {
#ifndef EXP_AACHER_BIN
  GTEST_SKIP() << "the aacher binary is not built in this tree";
#else
  const std::string dir = work_dir("cli_profile");
  fs::create_directories(dir);
  const std::string config = (fs::path(dir) / "exp.yaml").string();
  std::ofstream(config) << "seed: 5\nenv:\n  id: ExpPoint\n  step_delay_us: 500\nagent:\n  id: ExpLinear\n"
                           "  train_sleep_us: 2000\ntrain:\n  epochs: 2\n  cycles: 2\n  episodes_per_cycle: 2\n"
                           "  batches_per_cycle: 2\n  test_episodes: 2\n";
  const std::string log = (fs::path(dir) / "aacher.log").string();
  const pid_t pid = spawn_aacher({"train", config, "--run-dir", (fs::path(dir) / "run").string(), "--profile"}, log);
  ASSERT_GT(pid, 0);
  ASSERT_EQ(wait_exit(pid), 0) << aacher::read_file(log);
  const std::string out = aacher::read_file(log);
  for (const char *line : {"profile: 2 epoch(s)", "act() (rollouts and tests)", "env reset/step (sim)", "store_episodes",
                           "train()", "checkpoints (save, fsync)", "the rest"})
    EXPECT_NE(out.find(line), std::string::npos) << line << " missing in:\n" << out;
#endif
}

TEST(Cli, SigkillMidEpochThenResumeGivesTheSameCsv) {
#ifndef EXP_AACHER_BIN
  GTEST_SKIP() << "the aacher binary is not built in this tree";
#else
  const std::string dir = work_dir("cli");
  // About 0.3 s per epoch: 4 cycles x 12 steps x 2 envs x 2 ms + 4 x 4 batches x 5 ms + test episodes.
  const std::string config = write_sigkill_config(dir, 5, 2000);
  const std::string whole = (fs::path(dir) / "whole").string(), killed = (fs::path(dir) / "killed").string();
  const std::string log = (fs::path(dir) / "aacher.log").string();
  auto log_text = [&] { return aacher::read_file(log); };

  pid_t pid = spawn_aacher({"train", config, "--run-dir", whole}, log);
  ASSERT_GT(pid, 0);
  ASSERT_EQ(wait_exit(pid), 0) << log_text();
  ASSERT_EQ(progress_of(whole).rows.size(), 5u);

  pid = spawn_aacher({"train", config, "--run-dir", killed}, log);
  ASSERT_GT(pid, 0);
  // Wait for epoch 1's row, then kill a little later: inside epoch 2.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  const std::string csv = (fs::path(killed) / "progress.csv").string();
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(csv) && read_csv(csv).rows.size() >= 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  kill(pid, SIGKILL);
  ASSERT_EQ(wait_exit(pid), 128 + SIGKILL) << log_text();
  const size_t rows_at_kill = read_csv(csv).rows.size();
  ASSERT_GE(rows_at_kill, 2u);
  ASSERT_LT(rows_at_kill, 5u) << "the run finished before the kill";

  // Starting the killed run afresh by mistake is refused and touches nothing; --overwrite starts it again.
  const std::string again = (fs::path(dir) / "again").string();
  fs::remove_all(again);
  fs::copy(killed, again, fs::copy_options::recursive);
  const std::string latest = aacher::read_file((fs::path(again) / "checkpoints" / "latest").string());
  pid = spawn_aacher({"train", config, "--run-dir", again}, log);
  ASSERT_GT(pid, 0);
  EXPECT_EQ(wait_exit(pid), 2) << log_text();
  EXPECT_NE(log_text().find("run folder '" + again + "' holds an unfinished run (" + std::to_string(rows_at_kill) +
                            " of 5 epochs, with a checkpoint): continue it with `aacher train --resume " + again +
                            "`, or give --overwrite"),
            std::string::npos)
      << log_text();
  EXPECT_EQ(read_csv((fs::path(again) / "progress.csv").string()).rows.size(), rows_at_kill);
  EXPECT_EQ(aacher::read_file((fs::path(again) / "checkpoints" / "latest").string()), latest);
  pid = spawn_aacher({"train", config, "--run-dir", again, "--overwrite"}, log);
  ASSERT_GT(pid, 0);
  ASSERT_EQ(wait_exit(pid), 0) << log_text();
  EXPECT_EQ(reproducible(progress_of(again)), reproducible(progress_of(whole))) << log_text();

  pid = spawn_aacher({"train", "--resume", killed}, log);
  ASSERT_GT(pid, 0);
  ASSERT_EQ(wait_exit(pid), 0) << log_text();
  EXPECT_EQ(reproducible(progress_of(killed)), reproducible(progress_of(whole))) << log_text();
  EXPECT_EQ(progress_of(killed).rows.size(), 5u);

  // eval through the CLI on the finished run
  pid = spawn_aacher({"eval", config, "--checkpoint", killed}, log);
  ASSERT_GT(pid, 0);
  EXPECT_EQ(wait_exit(pid), 0) << log_text();
  EXPECT_NE(log_text().find("test/success_rate "), std::string::npos);
#endif
}

// SIGTERM mid-epoch: every env is destroyed (a hardware env's destroy stops its arm), the process exits with
// 128 + 15 on its own, the run folder holds the last complete epoch (its progress.csv rows and checkpoint agree)
// and `--resume` ends as an uninterrupted run.
TEST(Cli, SigtermMidEpochStopsTheEnvsAndLeavesAResumableRun) {
#ifndef EXP_AACHER_BIN
  GTEST_SKIP() << "the aacher binary is not built in this tree";
#else
  const std::string dir = work_dir("cli");
  const std::string config = write_sigkill_config(dir, 5, 2000);
  const std::string destroyed = (fs::path(dir) / "destroyed").string();
  const std::string whole = (fs::path(dir) / "whole").string(), stopped = (fs::path(dir) / "stopped").string();
  const std::string log = (fs::path(dir) / "aacher.log").string();
  auto log_text = [&] { return aacher::read_file(log); };
  pid_t pid = spawn_aacher({"train", config, "--run-dir", whole}, log);
  ASSERT_GT(pid, 0);
  ASSERT_EQ(wait_exit(pid), 0) << log_text();

  pid = spawn_aacher({"train", config, "--run-dir", stopped, "--set", "env.destroy_log=" + destroyed}, log);
  ASSERT_GT(pid, 0);
  wait_for_rows(stopped, 2);
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  kill(pid, SIGTERM);
  ASSERT_EQ(wait_ending(pid, 20), "exit 143") << log_text();
  EXPECT_EQ(lines_of(destroyed), 2u) << "both env instances destroyed";
  EXPECT_NE(log_text().find("train: stopped by SIGTERM (exit status 143)"), std::string::npos) << log_text();
  EXPECT_NE(log_text().find("train: stopped before its end; its last checkpoint '"), std::string::npos) << log_text();
  const size_t rows = progress_of(stopped).rows.size();
  ASSERT_GE(rows, 2u);
  ASSERT_LT(rows, 5u) << "the run finished before the signal";
  EXPECT_EQ(read_latest(stopped), checkpoint_stem(int64_t(rows) - 1));  // the CSV and the checkpoint agree

  pid = spawn_aacher({"train", "--resume", stopped}, log);
  ASSERT_GT(pid, 0);
  ASSERT_EQ(wait_exit(pid), 0) << log_text();
  EXPECT_EQ(reproducible(progress_of(stopped)), reproducible(progress_of(whole))) << log_text();
#endif
}

#ifdef EXP_AACHER_BIN
// Runs `aacher args` (its log to `log`) until run_dir has a progress row, lets it reach its blocked step, sends
// SIGTERM: the run exits 143 within 5 s and both env instances were destroyed (each adds a line to `destroyed`).
void sigterm_ends_a_blocked_step(const std::vector<std::string> &args, const std::string &run_dir,
                                 const std::string &log, const std::string &destroyed) {
  const pid_t pid = spawn_aacher(args, log);
  ASSERT_GT(pid, 0);
  wait_for_rows(run_dir, 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  kill(pid, SIGTERM);
  ASSERT_EQ(wait_ending(pid, 20), "exit 143") << aacher::read_file(log);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  EXPECT_EQ(lines_of(destroyed), 2u);
}
#endif

// A step that blocks (a robot that does not answer) ends when SIGTERM comes: the host interrupts the env through
// its aacher.interrupt/1 extension. A second signal exits at once, even while an env's destroy still takes its
// time.
TEST(Cli, SigtermEndsABlockedStepAndASecondSignalExitsAtOnce) {
#ifndef EXP_AACHER_BIN
  GTEST_SKIP() << "the aacher binary is not built in this tree";
#else
  const std::string dir = work_dir("cli");
  const std::string config = write_sigkill_config(dir, 5, 0);
  const std::string destroyed = (fs::path(dir) / "destroyed").string();
  const std::string log = (fs::path(dir) / "aacher.log").string();
  auto log_text = [&] { return aacher::read_file(log); };
  // Instance 0 steps 60 times an epoch (4 cycles and one test episode of 12 steps): its step 70, in epoch 2, blocks
  // for up to 60 s unless interrupted.
  sigterm_ends_a_blocked_step({"train", config, "--run-dir", (fs::path(dir) / "blocked").string(), "--set",
                               "env.block_step=70", "--set", "env.destroy_log=" + destroyed},
                              (fs::path(dir) / "blocked").string(), log, destroyed);

  // The first SIGTERM during the run, the second while the envs' destroy sleeps (a slow hardware stop).
  fs::remove(destroyed);
  const pid_t pid = spawn_aacher({"train", config, "--run-dir", (fs::path(dir) / "twice").string(), "--set",
                      "env.destroy_delay_ms=30000", "--set", "env.destroy_log=" + destroyed},
                     log);
  ASSERT_GT(pid, 0);
  wait_for_rows((fs::path(dir) / "twice").string(), 1);
  kill(pid, SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto t1 = std::chrono::steady_clock::now();
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_ending(pid, 20), "exit 143") << log_text();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 2.0);
  EXPECT_FALSE(fs::exists(destroyed)) << "the second signal did not wait for destroy()";
  EXPECT_NE(log_text().find("aacher: a second signal: exiting at once"), std::string::npos) << log_text();
#endif
}

// train.schedule: overlapped: a step of the episodes collected beside train() (instance 0's step 75: epoch 2, cycle
// 1) blocks; SIGTERM interrupts it on the rollout thread and the run stops as the exact schedule does.
TEST(Cli, SigtermEndsABlockedStepOfTheOverlappedSchedule) {
#ifndef EXP_AACHER_BIN
  GTEST_SKIP() << "the aacher binary is not built in this tree";
#else
  const std::string dir = work_dir("cli");
  const std::string config = write_sigkill_config(dir, 5, 0);
  const std::string destroyed = (fs::path(dir) / "destroyed").string();
  const std::string log = (fs::path(dir) / "aacher.log").string();
  const std::string run = (fs::path(dir) / "overlapped").string();
  sigterm_ends_a_blocked_step({"train", config, "--run-dir", run, "--set", "train.schedule=overlapped", "--set",
                               "agent.snapshot=true", "--set", "env.block_step=75", "--set",
                               "env.destroy_log=" + destroyed},
                              run, log, destroyed);
  EXPECT_EQ(progress_of(run).rows.size(), 1u);
  EXPECT_NE(aacher::read_file(log).find("train: stopped by SIGTERM (exit status 143)"), std::string::npos)
      << aacher::read_file(log);
#endif
}

// `aacher train` killed with SIGKILL at random points, again and again, each time continued with `--resume` (or
// started again while the folder has no config.yaml yet, as a user would): the final progress.csv (timing columns
// aside), the final agent file and its host state (time aside) equal an uninterrupted run's. The kill points come
// from a seed, printed; AACHER_KILL_SEED=N repeats a failing sequence.
TEST(Cli, RepeatedSigkillAtRandomPointsThenResumeEndsAsAnUninterruptedRun) {
#ifndef EXP_AACHER_BIN
  GTEST_SKIP() << "the aacher binary is not built in this tree";
#else
  const std::string dir = work_dir("cli");
  // About 0.2 s per epoch (4 cycles x 12 steps x 2 envs x 1 ms + 4 x 4 batches x 5 ms + tests), 5 epochs.
  const std::string config = write_sigkill_config(dir, 3, 1000);
  const std::string whole = (fs::path(dir) / "whole").string(), killed = (fs::path(dir) / "killed").string();
  const std::string log = (fs::path(dir) / "aacher.log").string();
  auto log_text = [&] { return aacher::read_file(log); };
  const auto t0 = std::chrono::steady_clock::now();
  pid_t pid = spawn_aacher({"train", config, "--run-dir", whole}, log);
  ASSERT_GT(pid, 0);
  ASSERT_EQ(wait_exit(pid), 0) << log_text();
  // Kill points anywhere in a run as long as the uninterrupted one took here (start-up included: slower on a
  // loaded machine).
  const int whole_ms =
      int(std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0).count());

  const char *env_seed = std::getenv("AACHER_KILL_SEED");
  const uint64_t seed = env_seed ? std::strtoull(env_seed, nullptr, 10) : std::random_device{}();
  std::cout << "kill points from AACHER_KILL_SEED=" << seed << "\n";
  std::mt19937_64 rng(seed);
  auto start = [&] {
    return fs::exists(fs::path(killed) / "config.yaml") ? spawn_aacher({"train", "--resume", killed}, log)
                                                         : spawn_aacher({"train", config, "--run-dir", killed}, log);
  };
  const int kMaxKills = 10;
  int kills = 0;
  bool finished = false;
  std::string points;
  for (int k = 0; k < kMaxKills && !finished; ++k) {
    pid = start();
    ASSERT_GT(pid, 0);
    const int ms = std::uniform_int_distribution<int>(0, whole_ms)(rng);
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    kill(pid, SIGKILL);
    const int rc = wait_exit(pid);
    if (rc == 0) {
      finished = true;  // it ended before the kill
      break;
    }
    ASSERT_EQ(rc, 128 + SIGKILL) << log_text();
    ++kills;
    const std::string csv = (fs::path(killed) / "progress.csv").string();
    points += " " + std::to_string(ms) + " ms (" +
              (fs::exists(csv) ? std::to_string(read_csv(csv).rows.size()) : std::string("no")) + " rows)";
  }
  std::cout << kills << " kills in runs of " << whole_ms << " ms:" << points << "\n";
  if (!finished) {
    pid = start();
    ASSERT_GT(pid, 0);
    ASSERT_EQ(wait_exit(pid), 0) << log_text();
  }
  EXPECT_EQ(reproducible(progress_of(killed)), reproducible(progress_of(whole))) << log_text();
  ASSERT_EQ(progress_of(killed).rows.size(), 5u);
  const fs::path a = checkpoints_dir(whole), b = checkpoints_dir(killed);
  EXPECT_EQ(read_latest(killed), "epoch_0004");
  EXPECT_EQ(aacher::read_file(b / "epoch_0004.agent"), aacher::read_file(a / "epoch_0004.agent"));
  HostState sa = load_checkpoint(whole, "epoch_0004"), sb = load_checkpoint(killed, "epoch_0004");
  sa.total_time_s = sb.total_time_s = 0;
  EXPECT_EQ(serialize_host_state(sb), serialize_host_state(sa));
#endif
}
