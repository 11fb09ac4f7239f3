// The C++ helper turns every exception into a status + last_error at the C boundary.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "aacher/plugin.hpp"

namespace sdk = aacher::sdk;

namespace {

struct Reward : sdk::GoalReward {
  uint32_t goal_dim() const override { return 1; }
  void compute_reward(uint32_t n, const float *a, const float *d, float *r) const override {
    for (uint32_t i = 0; i < n; ++i) r[i] = -std::fabs(a[i] - d[i]);
  }
  void is_success(uint32_t n, const float *, const float *, float *) const override {
    if (n > 0) throw std::runtime_error("is_success failed");
  }
};

// reset(seed) throws a different kind of exception per seed.
struct ThrowingEnv : sdk::GoalEnv {
  aacher_tensor_spec obs[3]{};
  aacher_env_spec s{};
  ThrowingEnv() {
    s.observation_count = 3;
    s.observations = obs;
  }
  const aacher_env_spec &spec() const override { return s; }
  void reset(uint64_t seed, float *const *) override {
    if (seed == 1) throw std::runtime_error("the simulator exploded");
    if (seed == 2) throw std::invalid_argument("seed 2 is not allowed");
    if (seed == 3) throw sdk::Error(AACHER_IO_ERROR, "lost the robot");
    if (seed == 4) throw 42;
  }
  void step(const float *, float *const *, aacher_step_result &r) override { r.reward = -1; }
  Indices goal_indices() const override { return {0, 1, 2}; }
  std::unique_ptr<sdk::GoalReward> make_reward() const override { return std::make_unique<Reward>(); }
};

struct ThrowingAgent : sdk::Agent {
  void setup(const aacher_agent_setup &) override { throw std::runtime_error("setup refused"); }
  void act(uint32_t, const float *, const float *, bool, float *, float *) override {}
  void store_episodes(uint32_t, const aacher_episode *) override {}
  void train(uint32_t) override { throw std::bad_alloc(); }
  void update_targets() override {}
  std::vector<std::pair<std::string, double>> metrics() override { return {{"train/x", 1.5}}; }
  void save(const std::string &path, uint32_t) override { throw sdk::Error(AACHER_IO_ERROR, "cannot write " + path); }
  void load(const std::string &) override {}
};

const aacher_param kParams[] = {sdk::param_int("size", 3, 1, 10, "a size")};

const sdk::Registry &registry() {
  static const sdk::Registry r = [] {
    sdk::Registry reg;
    aacher_descriptor env{};
    env.id = "Throwing";
    env.version = "1.0.0";
    env.description = "throws";
    reg.add_env(env, [](const aacher_host *, const sdk::Settings &s) -> std::unique_ptr<sdk::Env> {
      if (s.get_int("size") > 5) throw std::invalid_argument("size must be <= 5 for this env");
      return std::make_unique<ThrowingEnv>();
    });
    aacher_descriptor agent = env;
    agent.id = "ThrowingAgent";
    reg.add_agent(agent, [](const aacher_host *, const sdk::Settings &) { return std::make_unique<ThrowingAgent>(); });
    return reg;
  }();
  return r;
}

}  // namespace

AACHER_DEFINE_PLUGIN(registry)

namespace {

aacher_settings settings_with_size(int64_t size, aacher_setting &item) {
  item.key = "size";
  item.value = aacher_value{};
  item.value.type = AACHER_PARAM_INT;
  item.value.i = size;
  return aacher_settings{1, &item};
}

aacher_env *make_env() {
  const aacher_factory *f = aacher_plugin_entry.get_factory(AACHER_FACTORY_ID);
  aacher_setting item;
  aacher_settings s = settings_with_size(3, item);
  char err[256] = "";
  auto *env = static_cast<aacher_env *>(f->create(f, nullptr, "Throwing", &s, err, sizeof err));
  EXPECT_NE(env, nullptr) << err;
  return env;
}

}  // namespace

TEST(CppHelper, EntryDescribesTheRegistry) {
  EXPECT_EQ(aacher_plugin_entry.abi.major, static_cast<uint32_t>(AACHER_ABI_MAJOR));
  EXPECT_EQ(aacher_plugin_entry.get_factory("aacher.factory/999"), nullptr);
  const aacher_factory *f = aacher_plugin_entry.get_factory(AACHER_FACTORY_ID);
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(f->count(f), 2u);
  EXPECT_STREQ(f->get_descriptor(f, 0)->kind, AACHER_KIND_ENV);
  EXPECT_STREQ(f->get_descriptor(f, 0)->interface_id, AACHER_ENV_INTERFACE);
  EXPECT_STREQ(f->get_descriptor(f, 1)->interface_id, AACHER_AGENT_INTERFACE);
  EXPECT_EQ(f->get_descriptor(f, 2), nullptr);
}

TEST(CppHelper, ExceptionsBecomeStatusAndMessage) {
  aacher_env *env = make_env();
  ASSERT_NE(env, nullptr);
  float *no_buffers[3] = {nullptr, nullptr, nullptr};
  EXPECT_EQ(env->reset(env, 1, no_buffers), AACHER_ERROR);
  EXPECT_STREQ(env->last_error(env), "the simulator exploded");
  EXPECT_EQ(env->reset(env, 2, no_buffers), AACHER_INVALID_ARGUMENT);
  EXPECT_STREQ(env->last_error(env), "seed 2 is not allowed");
  EXPECT_EQ(env->reset(env, 3, no_buffers), AACHER_IO_ERROR);
  EXPECT_STREQ(env->last_error(env), "lost the robot");
  EXPECT_EQ(env->reset(env, 4, no_buffers), AACHER_INTERNAL);
  EXPECT_STREQ(env->last_error(env), "unknown exception");
  EXPECT_EQ(env->reset(env, 5, no_buffers), AACHER_OK);
  EXPECT_STREQ(env->last_error(env), "");
  EXPECT_EQ(env->step(env, nullptr, no_buffers, nullptr), AACHER_INVALID_ARGUMENT);
  EXPECT_EQ(env->get_extension(env, "aacher.no_such_extension/1"), nullptr);
  env->destroy(env);
}

TEST(CppHelper, CreateFailureArrivesAsMessage) {
  const aacher_factory *f = aacher_plugin_entry.get_factory(AACHER_FACTORY_ID);
  aacher_setting item;
  aacher_settings s = settings_with_size(9, item);
  char err[256] = "";
  EXPECT_EQ(f->create(f, nullptr, "Throwing", &s, err, sizeof err), nullptr);
  EXPECT_STREQ(err, "size must be <= 5 for this env");
  EXPECT_EQ(f->create(f, nullptr, "Throwing", nullptr, err, sizeof err), nullptr);
  EXPECT_STREQ(err, "setting 'size' was not given");
  EXPECT_EQ(f->create(f, nullptr, "Nope", &s, err, sizeof err), nullptr);
  EXPECT_STREQ(err, "no descriptor with id 'Nope' in this library");
  char tiny[8];
  EXPECT_EQ(f->create(f, nullptr, "Nope", &s, tiny, sizeof tiny), nullptr);
  EXPECT_STREQ(tiny, "no desc");  // truncated, still terminated
}

TEST(CppHelper, RewardOutlivesTheEnvAndReportsFailures) {
  aacher_env *env = make_env();
  ASSERT_NE(env, nullptr);
  auto *goal = static_cast<const aacher_goal_env *>(env->get_extension(env, AACHER_GOAL_ENV_EXTENSION));
  ASSERT_NE(goal, nullptr);
  EXPECT_EQ(goal->achieved_goal_index, 1u);
  aacher_goal_reward *reward = goal->create_reward(env);
  ASSERT_NE(reward, nullptr);
  env->destroy(env);
  const float a[2] = {0.f, 1.f}, d[2] = {0.5f, 1.f};
  float r[2];
  ASSERT_EQ(reward->compute_reward(reward, 2, a, d, r), AACHER_OK);
  EXPECT_FLOAT_EQ(r[0], -0.5f);
  EXPECT_FLOAT_EQ(r[1], 0.f);
  EXPECT_EQ(reward->is_success(reward, 2, a, d, r), AACHER_ERROR);
  EXPECT_EQ(reward->compute_reward(reward, 2, nullptr, d, r), AACHER_INVALID_ARGUMENT);
  reward->destroy(reward);
}

TEST(CppHelper, AgentExceptionsBecomeStatusAndMessage) {
  const aacher_factory *f = aacher_plugin_entry.get_factory(AACHER_FACTORY_ID);
  char err[256] = "";
  auto *agent = static_cast<aacher_agent *>(f->create(f, nullptr, "ThrowingAgent", nullptr, err, sizeof err));
  ASSERT_NE(agent, nullptr) << err;
  aacher_agent_setup setup{};
  EXPECT_EQ(agent->setup(agent, &setup), AACHER_ERROR);
  EXPECT_STREQ(agent->last_error(agent), "setup refused");
  EXPECT_EQ(agent->train(agent, 3), AACHER_OUT_OF_MEMORY);
  EXPECT_EQ(agent->save(agent, "/x/y", 0), AACHER_IO_ERROR);
  EXPECT_STREQ(agent->last_error(agent), "cannot write /x/y");
  EXPECT_EQ(agent->save(agent, nullptr, 0), AACHER_INVALID_ARGUMENT);
  const aacher_metric *m = nullptr;
  uint32_t n = 0;
  ASSERT_EQ(agent->metrics(agent, &m, &n), AACHER_OK);
  ASSERT_EQ(n, 1u);
  EXPECT_STREQ(m[0].name, "train/x");
  EXPECT_DOUBLE_EQ(m[0].value, 1.5);
  agent->destroy(agent);
}

namespace {

// spec() throws: the thunk catches it like every other.
struct SpecThrows : ThrowingEnv {
  const aacher_env_spec &spec() const override { throw std::runtime_error("no spec before the robot is found"); }
};

// Stores nothing; with `terminal` it takes the terminal flags and records them.
struct Recorder : ThrowingAgent {
  bool terminal = false;
  std::vector<int32_t> flags;
  uint32_t plain_calls = 0;
  void store_episodes(uint32_t, const aacher_episode *) override { ++plain_calls; }
  bool takes_terminal() const override { return terminal; }
  void store_terminal_episodes(uint32_t n, const aacher_episode *, const int32_t *t) override { flags.assign(t, t + n); }
};

const aacher_descriptor kDesc = {"X", AACHER_KIND_ENV, AACHER_ENV_INTERFACE, "1.0.0", "x", nullptr, 0, 0};

}  // namespace

TEST(CppHelper, SpecDestroyAndLastErrorNeverThrow) {
  aacher_env *env = sdk::detail::wrap_env(std::make_unique<SpecThrows>(), &kDesc);
  EXPECT_EQ(env->spec(env), nullptr);
  EXPECT_STREQ(env->last_error(env), "no spec before the robot is found");
  EXPECT_STREQ(env->last_error(nullptr), "");
  env->destroy(nullptr);
  env->destroy(env);
}

TEST(CppHelper, AMakerThatReturnsNullIsACreateFailure) {
  sdk::Registry reg;
  reg.add_env(kDesc, [](const aacher_host *, const sdk::Settings &) { return std::unique_ptr<sdk::Env>(); });
  aacher_descriptor agent = kDesc;
  agent.id = "Y";
  reg.add_agent(agent, [](const aacher_host *, const sdk::Settings &) { return std::unique_ptr<sdk::Agent>(); });
  char err[256] = "";
  EXPECT_EQ(reg.create(nullptr, "X", nullptr, err, sizeof err), nullptr);
  EXPECT_STREQ(err, "the env maker returned no instance (a null pointer)");
  EXPECT_EQ(reg.create(nullptr, "Y", nullptr, err, sizeof err), nullptr);
  EXPECT_STREQ(err, "the agent maker returned no instance (a null pointer)");
  EXPECT_THROW(sdk::detail::wrap_env(nullptr, &kDesc), sdk::Error);
}

// The terminal-episodes extension is offered exactly when the agent takes the flags, and carries them.
TEST(CppHelper, TerminalEpisodesExtension) {
  auto plain = std::make_unique<Recorder>();
  aacher_agent *a = sdk::detail::wrap_agent(std::move(plain), &kDesc);
  EXPECT_EQ(a->get_extension(a, AACHER_TERMINAL_EPISODES_EXTENSION), nullptr);
  a->destroy(a);
  auto taking = std::make_unique<Recorder>();
  taking->terminal = true;
  Recorder *rec = taking.get();
  a = sdk::detail::wrap_agent(std::move(taking), &kDesc);
  const auto *ext = static_cast<const aacher_terminal_episodes *>(a->get_extension(a, AACHER_TERMINAL_EPISODES_EXTENSION));
  ASSERT_NE(ext, nullptr);
  const aacher_episode eps[3] = {};
  const int32_t flags[3] = {0, 1, 0};
  ASSERT_EQ(ext->store_episodes(a, 3, eps, flags), AACHER_OK);
  EXPECT_EQ(rec->flags, (std::vector<int32_t>{0, 1, 0}));
  EXPECT_EQ(ext->store_episodes(a, 3, eps, nullptr), AACHER_INVALID_ARGUMENT);
  EXPECT_EQ(rec->plain_calls, 0u);
  a->destroy(a);
}

namespace {

// With `snapshot` it offers the policy snapshot; its act() writes the snapshot's count, or throws before take().
struct Snapshotting : ThrowingAgent {
  bool snapshot = false;
  int taken = 0;
  bool has_policy_snapshot() const override { return snapshot; }
  void take_policy_snapshot() override { ++taken; }
  void act_with_snapshot(uint32_t n, const float *, const float *, bool explore, float *action) override {
    if (taken == 0) throw std::logic_error("no snapshot taken");
    for (uint32_t k = 0; k < n; ++k) action[k] = float(taken) + (explore ? 0.5f : 0.0f);
  }
};

}  // namespace

// The policy snapshot extension is offered exactly when the agent has one; its failures go to its own
// last_error(), so a rollout thread never writes the message of the call running beside it.
TEST(CppHelper, PolicySnapshotExtension) {
  aacher_agent *a = sdk::detail::wrap_agent(std::make_unique<Snapshotting>(), &kDesc);
  EXPECT_EQ(a->get_extension(a, AACHER_POLICY_SNAPSHOT_EXTENSION), nullptr);
  a->destroy(a);
  auto with = std::make_unique<Snapshotting>();
  with->snapshot = true;
  a = sdk::detail::wrap_agent(std::move(with), &kDesc);
  EXPECT_EQ(a->get_extension(a, AACHER_TERMINAL_EPISODES_EXTENSION), nullptr);
  const auto *ext = static_cast<const aacher_policy_snapshot *>(a->get_extension(a, AACHER_POLICY_SNAPSHOT_EXTENSION));
  ASSERT_NE(ext, nullptr);
  const float obs[2] = {}, goal[2] = {};
  float action[2] = {};
  EXPECT_EQ(a->train(a, 1), AACHER_OUT_OF_MEMORY);
  EXPECT_EQ(ext->act(a, 2, obs, goal, 0, action), AACHER_ERROR);
  EXPECT_STREQ(ext->last_error(a), "no snapshot taken");
  EXPECT_STREQ(a->last_error(a), "out of memory");  // the instance's message is untouched
  EXPECT_EQ(ext->act(a, 2, nullptr, goal, 0, action), AACHER_INVALID_ARGUMENT);
  ASSERT_EQ(ext->take(a), AACHER_OK);
  ASSERT_EQ(ext->act(a, 2, obs, goal, 1, action), AACHER_OK);
  EXPECT_STREQ(ext->last_error(a), "");
  EXPECT_EQ(action[0], 1.5f);
  EXPECT_EQ(action[1], 1.5f);
  a->destroy(a);
}

TEST(CppHelper, GoalSpacesDescribeFlatTensorsAndABoundedAction) {
  const sdk::GoalSpaces spaces(25, 3, 4, 1.5f, 50);
  const aacher_env_spec &s = spaces.spec();
  ASSERT_EQ(s.observation_count, 3u);
  const char *names[3] = {"observation", "achieved_goal", "desired_goal"};
  const int64_t dims[3] = {25, 3, 3};
  for (int k = 0; k < 3; ++k) {
    EXPECT_STREQ(s.observations[k].name, names[k]);
    EXPECT_EQ(s.observations[k].dtype, AACHER_DTYPE_F32);
    EXPECT_EQ(s.observations[k].rank, 1u);
    EXPECT_EQ(s.observations[k].shape[0], dims[k]);
    EXPECT_EQ(s.observations[k].low, nullptr);
  }
  EXPECT_STREQ(s.action.name, "action");
  EXPECT_EQ(s.action.rank, 1u);
  ASSERT_EQ(s.action.shape[0], 4);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(s.action.low[k], -1.5f);
    EXPECT_EQ(s.action.high[k], 1.5f);
  }
  EXPECT_EQ(s.max_episode_steps, 50u);
}

TEST(CppHelper, DistanceRewardSparseDenseAndSuccess) {
  // Two 3-D pairs: 0.03 apart (inside the 0.05 threshold) and 0.1 apart (outside).
  const float a[6] = {1.0f, 2.0f, 3.0f, 0.0f, 0.0f, 0.0f};
  const float d[6] = {1.0f, 2.0f, 3.03f, 0.0f, 0.06f, 0.08f};
  const sdk::DistanceReward sparse(3, false, 0.05), dense(3, true, 0.05);
  EXPECT_EQ(sparse.goal_dim(), 3u);
  float r[2], ok[2];
  sparse.compute_reward(2, a, d, r);
  EXPECT_EQ(r[0], 0.0f);
  EXPECT_EQ(r[1], -1.0f);
  dense.compute_reward(2, a, d, r);
  EXPECT_NEAR(r[0], -0.03, 1e-6);
  EXPECT_NEAR(r[1], -0.1, 1e-6);
  sparse.is_success(2, a, d, ok);
  EXPECT_EQ(ok[0], 1.0f);
  EXPECT_EQ(ok[1], 0.0f);
  // The per-pair calls step() uses agree with the batched ones, and the goal size is the one given.
  EXPECT_EQ(dense.reward(a + 3, d + 3), r[1]);
  EXPECT_FALSE(sparse.success(a + 3, d + 3));
  const sdk::DistanceReward one(1, true, 0.5);
  EXPECT_EQ(one.reward(a + 2, d + 2), -std::fabs(3.0f - 3.03f));
}

// The compatibility rule and the kind-to-interface map the host applies, as the SDK ships them.
TEST(Abi, CompatibleVersionsAndTheInterfaceOfEachKind) {
  EXPECT_EQ(aacher_abi_compatible(aacher_version{AACHER_ABI_MAJOR, 0, 0}), 1);
  EXPECT_EQ(aacher_abi_compatible(aacher_version{AACHER_ABI_MAJOR, AACHER_ABI_MINOR + 5, 7}), 1);
  EXPECT_EQ(aacher_abi_compatible(aacher_version{AACHER_ABI_MAJOR + 1, 0, 0}), 0);
  EXPECT_EQ(aacher_abi_compatible(aacher_version{0, 9, 0}), 0);
  EXPECT_STREQ(aacher_kind_interface(AACHER_KIND_ENV), "aacher.env/1");
  EXPECT_STREQ(aacher_kind_interface(AACHER_KIND_AGENT), "aacher.agent/1");
  EXPECT_EQ(aacher_kind_interface("robot"), nullptr);
  EXPECT_EQ(aacher_kind_interface(nullptr), nullptr);
}
