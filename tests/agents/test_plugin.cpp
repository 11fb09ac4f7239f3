// The agent plugins through their C tables, loaded with dlopen like the host does.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "plugin_support.hpp"
#include "point_task.hpp"

namespace {

struct FakeHost {
  aacher_host host{};
  const aacher_collective *collective = nullptr;
  FakeHost() {
    host.abi = {AACHER_ABI_MAJOR, AACHER_ABI_MINOR, AACHER_ABI_PATCH};
    host.name = "agents test host";
    host.host_data = this;
    host.log = [](const aacher_host *, aacher_log_level, const char *, const char *) {};
    host.get_extension = [](const aacher_host *h, const char *id) -> const void * {
      auto *me = static_cast<FakeHost *>(h->host_data);
      return std::strcmp(id, AACHER_COLLECTIVE_EXTENSION) == 0 ? me->collective : nullptr;
    };
  }
};

// Pretends to be one of two workers holding identical data: the sum doubles every value.
struct TwoIdenticalWorkers {
  aacher_collective table{};
  int f32_calls = 0, f64_calls = 0, broadcasts = 0;
  TwoIdenticalWorkers() {
    table.rank = 0;
    table.size = 2;
    table.collective_data = this;
    table.allreduce_sum_f32 = [](const aacher_collective *c, float *d, uint64_t n) {
      static_cast<TwoIdenticalWorkers *>(c->collective_data)->f32_calls++;
      for (uint64_t i = 0; i < n; ++i) d[i] *= 2.0f;
      return AACHER_OK;
    };
    table.allreduce_sum_f64 = [](const aacher_collective *c, double *d, uint64_t n) {
      static_cast<TwoIdenticalWorkers *>(c->collective_data)->f64_calls++;
      for (uint64_t i = 0; i < n; ++i) d[i] *= 2.0;
      return AACHER_OK;
    };
    table.broadcast = [](const aacher_collective *c, void *, uint64_t) {
      static_cast<TwoIdenticalWorkers *>(c->collective_data)->broadcasts++;
      return AACHER_OK;
    };
  }
};

const aacher_param *find_param(const aacher_descriptor *d, const char *key) {
  for (uint32_t i = 0; i < d->param_count; ++i)
    if (std::strcmp(d->params[i].key, key) == 0) return &d->params[i];
  return nullptr;
}

// An agent of `id` created with the host `lib` was loaded with.
aacher_agent *create(const test_support::Library &lib, const char *id,
                     const test_support::Overrides &overrides, std::string *error = nullptr) {
  const test_support::Settings s(lib.descriptor(id), overrides);
  return static_cast<aacher_agent *>(test_support::create(lib, id, s, error));
}

struct PointSetup {
  point_task::Reward reward;
  float low[2] = {-1, -1}, high[2] = {1, 1};
  aacher_agent_setup s{};
  PointSetup() {
    s.obs_dim = 2;
    s.goal_dim = 2;
    s.action_dim = 2;
    s.action_low = low;
    s.action_high = high;
    s.max_episode_steps = 10;
    s.reward = &reward.table;
    s.env_id = "PointTest";
    s.seed = 3;
    s.threads = 2;
  }
};

std::vector<point_task::Episode> episodes(int n) {
  aacher::Rng rng(4);
  std::vector<point_task::Episode> out;
  for (int i = 0; i < n; ++i)
    out.push_back(point_task::run(rng, 10, 0.1f, [&](const float *, const float *, float *a) {
      a[0] = rng.uniform(-1, 1);
      a[1] = rng.uniform(-1, 1);
    }));
  return out;
}

void store(aacher_agent *a, const std::vector<point_task::Episode> &eps) {
  std::vector<aacher_episode> v;
  for (const auto &e : eps) v.push_back(e.view());
  ASSERT_EQ(a->store_episodes(a, uint32_t(v.size()), v.data()), AACHER_OK) << a->last_error(a);
}

}  // namespace

TEST(Plugin, DescriptorsAndSchemas) {
  FakeHost host;
  test_support::Library ddpg(AGENT_DDPG_HER_PATH, &host.host), aacher(AGENT_AACHER_PATH, &host.host);
  EXPECT_EQ(ddpg.entry->abi.major, uint32_t(AACHER_ABI_MAJOR));
  ASSERT_EQ(ddpg.factory->count(ddpg.factory), 1u);
  ASSERT_EQ(aacher.factory->count(aacher.factory), 1u);
  const aacher_descriptor *d = ddpg.descriptor("ddpg_her"), *e = aacher.descriptor("aacher");
  ASSERT_TRUE(d && e);
  EXPECT_STREQ(e->kind, AACHER_KIND_AGENT);
  EXPECT_STREQ(e->interface_id, AACHER_AGENT_INTERFACE);
  EXPECT_EQ(find_param(d, "actors"), nullptr);  // DDPG+HER is fixed at one actor, one critic
  ASSERT_NE(find_param(e, "actors"), nullptr);
  EXPECT_EQ(find_param(e, "actors")->default_value.i, 10);
  EXPECT_STREQ(find_param(e, "ensemble")->default_value.s, "");
  for (const aacher_descriptor *x : {d, e}) {
    EXPECT_DOUBLE_EQ(find_param(x, "polyak")->default_value.f, 0.99);
    EXPECT_DOUBLE_EQ(find_param(x, "gamma")->default_value.f, 0.98);
    EXPECT_EQ(find_param(x, "batch_size")->default_value.i, 256);
    EXPECT_EQ(find_param(x, "buffer_size")->default_value.i, 1000000);
    EXPECT_EQ(find_param(x, "layernorm")->default_value.b, 1);
    for (uint32_t i = 0; i < x->param_count; ++i) EXPECT_TRUE(x->params[i].doc && *x->params[i].doc);
  }
}

TEST(Plugin, EnsembleShorthandIsValidated) {
  FakeHost host;
  test_support::Library lib(AGENT_AACHER_PATH, &host.host);
  for (const char *bad : {"A0C3", "B3C3", "A3", "A3C", "A65C1", "A3C2x", "a3c3"}) {
    std::string error;
    aacher_agent *a = create(lib, "aacher", {{"ensemble", bad}}, &error);
    EXPECT_EQ(a, nullptr) << bad;
    EXPECT_NE(error.find("setting 'ensemble' = '" + std::string(bad) + "'"), std::string::npos) << error;
    if (a) a->destroy(a);
  }
  // A valid shorthand wins over actors/critics: a checkpoint of A3C2 loads into actors=3 critics=2 only.
  PointSetup su;
  aacher_agent *a = create(lib, "aacher", {{"ensemble", "A3C2"}, {"actors", "5"}, {"hidden", "8"}, {"layers", "1"}});
  ASSERT_NE(a, nullptr);
  ASSERT_EQ(a->setup(a, &su.s), AACHER_OK) << a->last_error(a);
  const std::string path = (std::filesystem::temp_directory_path() / "aacher_agents_plugin_a3c2.ckpt").string();
  ASSERT_EQ(a->save(a, path.c_str(), 0), AACHER_OK) << a->last_error(a);
  aacher_agent *b = create(lib, "aacher", {{"actors", "3"}, {"critics", "2"}, {"hidden", "8"}, {"layers", "1"}});
  ASSERT_EQ(b->setup(b, &su.s), AACHER_OK);
  EXPECT_EQ(b->load(b, path.c_str()), AACHER_OK) << b->last_error(b);
  aacher_agent *c = create(lib, "aacher", {{"actors", "3"}, {"critics", "3"}, {"hidden", "8"}, {"layers", "1"}});
  ASSERT_EQ(c->setup(c, &su.s), AACHER_OK);
  EXPECT_EQ(c->load(c, path.c_str()), AACHER_INVALID_ARGUMENT);
  EXPECT_NE(std::string(c->last_error(c)).find("ensemble size A3C2, this agent is A3C3"), std::string::npos)
      << c->last_error(c);
  for (aacher_agent *x : {a, b, c}) x->destroy(x);
  std::filesystem::remove(path);
}

TEST(Plugin, TableCallsAndErrors) {
  FakeHost host;
  test_support::Library ddpg(AGENT_DDPG_HER_PATH, &host.host), lib(AGENT_AACHER_PATH, &host.host);
  aacher_agent *a = create(ddpg, "ddpg_her", {{"hidden", "16"}, {"layers", "2"}, {"batch_size", "32"}});
  ASSERT_NE(a, nullptr);
  float obs[2] = {0, 0}, goal[2] = {0.1f, 0.1f}, act[2], q;
  EXPECT_NE(a->act(a, 1, obs, goal, 0, act, &q), AACHER_OK);  // before setup
  EXPECT_NE(std::string(a->last_error(a)).find("setup"), std::string::npos);
  PointSetup su;
  ASSERT_EQ(a->setup(a, &su.s), AACHER_OK) << a->last_error(a);
  EXPECT_NE(a->setup(a, &su.s), AACHER_OK);  // only once
  ASSERT_EQ(a->act(a, 1, obs, goal, 1, act, &q), AACHER_OK);
  EXPECT_LE(std::fabs(act[0]), 1.0f);
  EXPECT_TRUE(std::isfinite(q));
  store(a, episodes(4));
  ASSERT_EQ(a->train(a, 3), AACHER_OK) << a->last_error(a);
  ASSERT_EQ(a->update_targets(a), AACHER_OK);
  const aacher_metric *m = nullptr;
  uint32_t count = 0;
  ASSERT_EQ(a->metrics(a, &m, &count), AACHER_OK);
  std::map<std::string, double> metrics;
  for (uint32_t i = 0; i < count; ++i) metrics[m[i].name] = m[i].value;
  for (const char *k : {"train/critic_loss", "train/actor_loss", "stats_o/mean", "stats_o/std", "stats_g/mean",
                        "stats_g/std", "buffer/transitions", "train/updates"})
    EXPECT_TRUE(metrics.count(k)) << k;
  EXPECT_EQ(metrics["buffer/transitions"], 40.0);
  EXPECT_EQ(metrics["train/updates"], 3.0);
  EXPECT_TRUE(std::isfinite(metrics["train/critic_loss"]));
  // A bad episode is refused with a message.
  aacher_episode bad = episodes(1)[0].view();
  bad.steps = 11;
  EXPECT_EQ(a->store_episodes(a, 1, &bad), AACHER_INVALID_ARGUMENT);
  EXPECT_NE(std::string(a->last_error(a)).find("episode.steps = 11"), std::string::npos) << a->last_error(a);
  // A ddpg_her checkpoint is refused by an aacher agent, naming the agent.
  const std::string path = (std::filesystem::temp_directory_path() / "aacher_agents_plugin_ddpg.ckpt").string();
  ASSERT_EQ(a->save(a, path.c_str(), AACHER_SAVE_REPLAY), AACHER_OK) << a->last_error(a);
  aacher_agent *b = create(lib, "aacher", {{"actors", "1"}, {"critics", "1"}, {"hidden", "16"}, {"layers", "2"}, {"batch_size", "32"}});
  ASSERT_EQ(b->setup(b, &su.s), AACHER_OK);
  EXPECT_EQ(b->load(b, path.c_str()), AACHER_INVALID_ARGUMENT);
  EXPECT_NE(std::string(b->last_error(b)).find("written by agent 'ddpg_her'"), std::string::npos) << b->last_error(b);
  EXPECT_EQ(b->load(b, "/nonexistent/dir/x.ckpt"), AACHER_IO_ERROR);
  EXPECT_EQ(a->get_extension(a, "no.such/1"), nullptr);
  a->destroy(a);
  b->destroy(b);
  std::filesystem::remove(path);
}

// Both plugins offer the policy snapshot: it acts as act() did at take(), with the same exploration stream, and
// refuses to act before take() with its own message.
TEST(Plugin, PolicySnapshotActsWithTheFrozenPolicy) {
  FakeHost host;
  for (const char *id : {"ddpg_her", "aacher"}) {
    SCOPED_TRACE(id);
    test_support::Library lib(std::string(id) == "aacher" ? AGENT_AACHER_PATH : AGENT_DDPG_HER_PATH, &host.host);
    test_support::Overrides set = {{"hidden", "16"}, {"layers", "2"}, {"batch_size", "32"}};
    if (std::string(id) == "aacher") set.insert_or_assign("ensemble", "A2C2");
    aacher_agent *a = create(lib, id, set), *twin = create(lib, id, set);
    PointSetup su;
    ASSERT_EQ(a->setup(a, &su.s), AACHER_OK) << a->last_error(a);
    ASSERT_EQ(twin->setup(twin, &su.s), AACHER_OK);
    const auto *ext = static_cast<const aacher_policy_snapshot *>(a->get_extension(a, AACHER_POLICY_SNAPSHOT_EXTENSION));
    ASSERT_NE(ext, nullptr);
    float obs[2] = {0.2f, -0.1f}, goal[2] = {0.1f, 0.1f}, frozen[2], now[2], expected[2];
    EXPECT_EQ(ext->act(a, 1, obs, goal, 0, frozen), AACHER_ERROR);
    EXPECT_NE(std::string(ext->last_error(a)).find("no snapshot taken"), std::string::npos) << ext->last_error(a);
    for (aacher_agent *x : {a, twin}) store(x, episodes(4));
    ASSERT_EQ(twin->act(twin, 1, obs, goal, 1, expected, nullptr), AACHER_OK);
    ASSERT_EQ(ext->take(a), AACHER_OK);
    ASSERT_EQ(a->train(a, 5), AACHER_OK);
    ASSERT_EQ(ext->act(a, 1, obs, goal, 1, frozen), AACHER_OK) << ext->last_error(a);
    EXPECT_EQ(std::vector<float>(frozen, frozen + 2), std::vector<float>(expected, expected + 2));
    ASSERT_EQ(ext->act(a, 1, obs, goal, 0, frozen), AACHER_OK);
    ASSERT_EQ(a->act(a, 1, obs, goal, 0, now, nullptr), AACHER_OK);
    EXPECT_NE(std::vector<float>(frozen, frozen + 2), std::vector<float>(now, now + 2));  // train() moved on
    a->destroy(a);
    twin->destroy(twin);
  }
}

TEST(Plugin, UsesTheHostCollectiveWhenPresent) {
  FakeHost host;
  TwoIdenticalWorkers workers;
  host.collective = &workers.table;
  test_support::Library lib(AGENT_AACHER_PATH, &host.host);
  aacher_agent *a = create(lib, "aacher", {{"ensemble", "A2C2"}, {"hidden", "8"}, {"layers", "1"}, {"batch_size", "16"}});
  ASSERT_NE(a, nullptr);
  PointSetup su;
  ASSERT_EQ(a->setup(a, &su.s), AACHER_OK) << a->last_error(a);
  EXPECT_EQ(workers.broadcasts, 2);  // actors and critics from rank 0
  store(a, episodes(3));
  EXPECT_EQ(workers.f64_calls, 2);  // obs and goal normaliser sums
  const aacher_metric *m = nullptr;
  uint32_t count = 0;
  ASSERT_EQ(a->train(a, 4), AACHER_OK);
  EXPECT_EQ(workers.f32_calls, 8);  // critic and actor gradients per batch
  ASSERT_EQ(a->metrics(a, &m, &count), AACHER_OK);
  a->destroy(a);
}

// One-step episodes that end in a terminal state with reward -1 (the goal is out of reach): the critic's target
// there is r = -1, so Q settles near -1. Stored without their flag (through store_episodes), the same episodes
// bootstrap, y = -1 + gamma Q', and Q runs off towards -1/(1-gamma) = -50.
TEST(Plugin, TerminalEpisodesStopTheBootstrap) {
  FakeHost host;
  test_support::Library lib(AGENT_DDPG_HER_PATH, &host.host);
  aacher::Rng rng(9);
  std::vector<point_task::Episode> eps(16);
  for (auto &e : eps) {
    const float p[2] = {rng.uniform(-0.5f, 0.5f), rng.uniform(-0.5f, 0.5f)};
    const float next[2] = {p[0] + 0.05f, p[1]};
    e.steps = 1;
    e.obs = e.ag = {p[0], p[1], next[0], next[1]};
    e.g = {p[0] + 0.8f, p[1] - 0.8f};
    e.u = {rng.uniform(-1, 1), rng.uniform(-1, 1)};
  }
  std::vector<aacher_episode> views;
  for (const auto &e : eps) views.push_back(e.view());
  const std::vector<int32_t> terminated(eps.size(), 1);
  auto mean_q = [&](bool with_flags) {
    aacher_agent *a = create(lib, "ddpg_her",
                             {{"hidden", "32"}, {"layers", "2"}, {"batch_size", "64"}, {"replay_k", "0"},
                              {"polyak", "0"}, {"critic_lr", "0.01"}, {"threads", "1"}});
    EXPECT_NE(a, nullptr);
    if (!a) return 0.0;
    PointSetup su;
    su.s.max_episode_steps = 1;
    EXPECT_EQ(a->setup(a, &su.s), AACHER_OK) << a->last_error(a);
    const auto *ext = static_cast<const aacher_terminal_episodes *>(a->get_extension(a, AACHER_TERMINAL_EPISODES_EXTENSION));
    EXPECT_NE(ext, nullptr);
    if (with_flags && ext)
      EXPECT_EQ(ext->store_episodes(a, uint32_t(views.size()), views.data(), terminated.data()), AACHER_OK);
    else
      EXPECT_EQ(a->store_episodes(a, uint32_t(views.size()), views.data()), AACHER_OK);
    for (int cycle = 0; cycle < 40; ++cycle) {
      EXPECT_EQ(a->train(a, 20), AACHER_OK) << a->last_error(a);
      a->update_targets(a);
    }
    std::vector<float> obs, goal, act(2 * eps.size()), q(eps.size());
    for (const auto &e : eps) {
      obs.insert(obs.end(), e.obs.begin(), e.obs.begin() + 2);
      goal.insert(goal.end(), e.g.begin(), e.g.end());
    }
    EXPECT_EQ(a->act(a, uint32_t(eps.size()), obs.data(), goal.data(), 0, act.data(), q.data()), AACHER_OK);
    a->destroy(a);
    double sum = 0;
    for (float x : q) sum += x;
    return sum / double(q.size());
  };
  const double masked = mean_q(true), bootstrapped = mean_q(false);
  EXPECT_NEAR(masked, -1.0, 0.2);
  EXPECT_LT(bootstrapped, -3.0);
}
