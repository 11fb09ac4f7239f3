// Rollouts at the edges of what a plugin may hand the host: a spec too large to size buffers for, a NULL
// last_error(), an episode cut short with a reason, episodes that end in a terminal state.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "aacher/plugin.hpp"
#include "run/rollout.hpp"

using namespace aacher::host;
namespace sdk = aacher::sdk;

namespace {

struct Reward : sdk::GoalReward {
  uint32_t goal_dim() const override { return 2; }
  void compute_reward(uint32_t n, const float *, const float *, float *r) const override {
    for (uint32_t k = 0; k < n; ++k) r[k] = -1.f;
  }
  void is_success(uint32_t n, const float *, const float *, float *s) const override {
    for (uint32_t k = 0; k < n; ++k) s[k] = 0.f;
  }
};

// A goal env whose shapes and endings the test picks: obs, goal and action sizes, T, a step at which the
// episode ends early (terminated, or truncated with `info`), a reset that fails.
struct Edge : sdk::GoalEnv {
  aacher_tensor_spec specs[3]{};
  aacher_env_spec s{};
  float low[2] = {-1, -1}, high[2] = {1, 1};
  uint32_t end_at = 0;      // 0: only the time limit
  bool terminate = false;   // at end_at: terminated (else truncated with info)
  std::string info;         // for a truncation at end_at
  bool fail_reset = false;
  uint32_t t = 0;
  Edge(int64_t obs_numel, uint32_t T) {
    specs[0] = {"observation", AACHER_DTYPE_F32, 1, {obs_numel}, nullptr, nullptr};
    specs[1] = {"achieved_goal", AACHER_DTYPE_F32, 1, {2}, nullptr, nullptr};
    specs[2] = {"desired_goal", AACHER_DTYPE_F32, 1, {2}, nullptr, nullptr};
    s.observation_count = 3;
    s.observations = specs;
    s.action = {"action", AACHER_DTYPE_F32, 1, {2}, low, high};
    s.max_episode_steps = T;
  }
  const aacher_env_spec &spec() const override { return s; }
  Indices goal_indices() const override { return {0, 1, 2}; }
  std::unique_ptr<sdk::GoalReward> make_reward() const override { return std::make_unique<Reward>(); }
  void reset(uint64_t, float *const *obs) override {
    if (fail_reset) throw std::runtime_error("reset failed");
    t = 0;
    write(obs);
  }
  void step(const float *, float *const *obs, aacher_step_result &r) override {
    ++t;
    write(obs);
    r.reward = -1;
    r.truncated = t >= s.max_episode_steps;
    if (t == end_at) {
      r.terminated = terminate;
      r.truncated = !terminate;
      r.info = terminate || info.empty() ? nullptr : info.c_str();
    }
  }
  void write(float *const *obs) {
    for (int64_t k = 0; k < specs[0].shape[0]; ++k) obs[0][k] = float(t);
    obs[1][0] = obs[1][1] = obs[2][0] = obs[2][1] = 0.f;
  }
};

const aacher_descriptor kEnvDesc = {"Edge", AACHER_KIND_ENV, AACHER_ENV_INTERFACE, "1.0.0", "", nullptr, 0, 0};
const aacher_descriptor kAgentDesc = {"Zero", AACHER_KIND_AGENT, AACHER_AGENT_INTERFACE, "1.0.0", "", nullptr, 0, 0};

// Acts with zeros; with `terminal` it takes the terminal flags and records them.
struct Zero : sdk::Agent {
  bool terminal = false;
  std::vector<int32_t> flags;
  uint32_t plain_calls = 0;
  void setup(const aacher_agent_setup &) override {}
  void act(uint32_t n, const float *, const float *, bool, float *u, float *q) override {
    for (uint32_t k = 0; k < 2 * n; ++k) u[k] = 0.f;
    for (uint32_t k = 0; q && k < n; ++k) q[k] = 0.f;
  }
  void store_episodes(uint32_t, const aacher_episode *) override { ++plain_calls; }
  bool takes_terminal() const override { return terminal; }
  void store_terminal_episodes(uint32_t n, const aacher_episode *, const int32_t *t) override { flags.assign(t, t + n); }
  void train(uint32_t) override {}
  void update_targets() override {}
  std::vector<std::pair<std::string, double>> metrics() override { return {}; }
  void save(const std::string &, uint32_t) override {}
  void load(const std::string &) override {}
};

struct AgentPtr {
  aacher_agent *a;
  Zero *impl;
  explicit AgentPtr(bool terminal) {
    auto z = std::make_unique<Zero>();
    z->terminal = terminal;
    impl = z.get();
    a = sdk::detail::wrap_agent(std::move(z), &kAgentDesc);
  }
  ~AgentPtr() { a->destroy(a); }
};

std::unique_ptr<EnvBatch> batch_of(std::vector<std::unique_ptr<Edge>> envs) {
  std::vector<aacher_env *> tables;
  for (auto &e : envs) tables.push_back(sdk::detail::wrap_env(std::move(e), &kEnvDesc));
  return std::make_unique<EnvBatch>(std::move(tables), "Edge", 1);
}

std::string refusal(int64_t obs_numel, uint32_t T) {
  std::vector<std::unique_ptr<Edge>> envs;
  envs.push_back(std::make_unique<Edge>(obs_numel, T));
  try {
    batch_of(std::move(envs));
  } catch (const std::runtime_error &e) {
    return e.what();
  }
  return "(accepted)";
}

}  // namespace

// Sizes come from the plugin: they are checked before anything is allocated from them.
TEST(Rollout, ShapesBeyondTheLimitsAreRefusedBeforeAllocating) {
  EXPECT_EQ(refusal(int64_t(1) << 30, 50),
            "env 'Edge': observation tensor 'observation' has shape [1073741824]: more than 16777216 elements, the "
            "host's limit (AACHER_MAX_TENSOR_NUMEL)");
  EXPECT_NE(refusal(int64_t(1) << 62, 50).find("[4611686018427387904]: more than 16777216 elements"), std::string::npos);
  EXPECT_EQ(refusal(0, 50), "env 'Edge': observation tensor 'observation' has shape [0]: every dimension must be >= 1");
  EXPECT_EQ(refusal(4, 1u << 30),
            "env 'Edge': max_episode_steps is 1073741824, more than the host's limit 1048576 (AACHER_MAX_EPISODE_STEPS)");
  EXPECT_EQ(refusal(1 << 12, 1u << 20),
            "env 'Edge': one episode of 1048576 steps holds 4301262850 floats ((T+1) x (obs + goal) + T x (goal + "
            "action)), more than the host's limit 268435456 (AACHER_MAX_EPISODE_FLOATS)");
  EXPECT_EQ(refusal(1 << 12, 1000), "(accepted)");
}

// A plugin whose last_error() returns NULL: the host says "(no message)" instead of reading address 0.
TEST(Rollout, ANullLastErrorReadsAsNoMessage) {
  std::vector<std::unique_ptr<Edge>> envs;
  envs.push_back(std::make_unique<Edge>(4, 10));
  envs.back()->fail_reset = true;
  auto batch = batch_of(std::move(envs));
  batch->env(0).last_error = [](const aacher_env *) -> const char * { return nullptr; };
  AgentPtr agent(false);
  std::vector<Episode> out;
  try {
    batch->run(*agent.a, {1}, false, false, out);
    FAIL() << "a failed reset was not reported";
  } catch (const std::runtime_error &e) {
    EXPECT_STREQ(e.what(), "env 'Edge' instance 0: reset failed: (no message)");
  }
  EXPECT_EQ(env_error(batch->env(0)), "(no message)");
}

// An episode cut short before the time limit is logged with the step's info; one at the limit is not.
TEST(Rollout, AnEpisodeCutShortIsLoggedWithItsInfo) {
  std::vector<std::unique_ptr<Edge>> envs;
  for (int k = 0; k < 3; ++k) envs.push_back(std::make_unique<Edge>(4, 10));
  envs[0]->end_at = 3;
  envs[0]->info = R"({"reason":"protective stop"})";
  envs[2]->end_at = 5;  // cut short without info
  auto batch = batch_of(std::move(envs));
  AgentPtr agent(false);
  std::vector<Episode> out;
  testing::internal::CaptureStderr();
  batch->run(*agent.a, {1, 2, 3}, false, false, out);
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_EQ(out[0].steps, 3u);
  EXPECT_EQ(out[0].info, R"({"reason":"protective stop"})");
  EXPECT_NE(log.find(R"(env 'Edge' instance 0: episode cut short at step 3 of 10: {"reason":"protective stop"})"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("env 'Edge' instance 2: episode cut short at step 5 of 10: (no info)"), std::string::npos) << log;
  EXPECT_EQ(log.find("instance 1"), std::string::npos) << log;
}

// Terminal flags go to an agent that offers the extension; an agent without it gets store_episodes() and the
// run is warned once.
TEST(Rollout, TerminalFlagsReachTheAgent) {
  std::vector<std::unique_ptr<Edge>> envs;
  for (int k = 0; k < 3; ++k) envs.push_back(std::make_unique<Edge>(4, 10));
  envs[1]->end_at = 4;
  envs[1]->terminate = true;
  envs[2]->end_at = 6;  // truncated early: not terminal
  auto batch = batch_of(std::move(envs));
  AgentPtr taking(true), plain(false);
  std::vector<Episode> out;
  batch->run(*taking.a, {1, 2, 3}, false, false, out);
  ASSERT_TRUE(out[1].terminated);
  bool warned = false;
  store_episodes(*taking.a, out, warned);
  EXPECT_EQ(taking.impl->flags, (std::vector<int32_t>{0, 1, 0}));
  EXPECT_EQ(taking.impl->plain_calls, 0u);
  EXPECT_FALSE(warned);
  testing::internal::CaptureStderr();
  store_episodes(*plain.a, out, warned);
  store_episodes(*plain.a, out, warned);
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_EQ(plain.impl->plain_calls, 2u);
  EXPECT_TRUE(warned);
  const std::string warning = "agent 'Zero' has no 'aacher.terminal_episodes/1' extension";
  ASSERT_NE(log.find(warning), std::string::npos) << log;
  EXPECT_EQ(log.find(warning, log.find(warning) + 1), std::string::npos) << "warned twice: " << log;
}
