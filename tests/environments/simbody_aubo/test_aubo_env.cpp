// The simbody_aubo plugin seen only through the C ABI, loaded with dlopen like a host would.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <aacher/env.h>
#include <aacher/plugin.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "plugin_support.hpp"

namespace {

using test_support::Overrides;

const test_support::Library &plugin() { return test_support::library(AUBO_PLUGIN); }

const aacher_descriptor *descriptor(const std::string &id) { return plugin().descriptor(id); }

struct Env {
  aacher_env *env = nullptr;
  std::string error;
  std::vector<float> obs, ag, dg;
  float *bufs[3];
  Env(const std::string &id, const Overrides &o = {}) {
    const aacher_descriptor *d = descriptor(id);
    if (!d) {
      error = "no descriptor " + id;
      return;
    }
    const test_support::Settings settings(d, o);
    env = static_cast<aacher_env *>(test_support::create(plugin(), id, settings, &error));
    if (!env) return;
    obs.resize(8);
    ag.resize(4);
    dg.resize(4);
    bufs[0] = obs.data();
    bufs[1] = ag.data();
    bufs[2] = dg.data();
  }
  ~Env() {
    if (env) env->destroy(env);
  }
  void reset(uint64_t seed) { ASSERT_EQ(env->reset(env, seed, bufs), AACHER_OK) << env->last_error(env); }
  aacher_step_result step(const std::vector<float> &a) {
    aacher_step_result r{};
    EXPECT_EQ(env->step(env, a.data(), bufs, &r), AACHER_OK) << env->last_error(env);
    return r;
  }
};

std::vector<float> action(uint64_t &state) {  // a cheap deterministic action stream in [-1.7, 1.7]
  std::vector<float> a(4);
  for (float &x : a) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    x = static_cast<float>((static_cast<double>(state >> 11) * 0x1.0p-53 * 2 - 1) * 1.7);
  }
  return a;
}

}  // namespace

TEST(Plugin, LoadsAndListsBothIds) {
  ASSERT_NE(plugin().handle, nullptr) << dlerror();
  ASSERT_NE(plugin().factory, nullptr);
  EXPECT_EQ(plugin().entry->abi.major, static_cast<uint32_t>(AACHER_ABI_MAJOR));
  const aacher_descriptor *d = descriptor("AuboReach");
  ASSERT_NE(d, nullptr);
  EXPECT_STREQ(d->kind, AACHER_KIND_ENV);
  EXPECT_STREQ(d->interface_id, AACHER_ENV_INTERFACE);
  ASSERT_NE(descriptor("AuboReachFixed"), nullptr);
  bool has_urdf = false;
  for (uint32_t k = 0; k < d->param_count; ++k) {
    if (std::string(d->params[k].key) == "urdf") {
      has_urdf = true;
      EXPECT_STREQ(d->params[k].default_value.s, AACHER_AUBO_URDF);
    }
    if (std::string(d->params[k].key) == "max_u") {
      EXPECT_DOUBLE_EQ(d->params[k].default_value.f, 1.7);
    }
  }
  EXPECT_TRUE(has_urdf);
}

TEST(Env, Shapes) {
  Env e("AuboReach");
  ASSERT_NE(e.env, nullptr) << e.error;
  const aacher_env_spec *s = e.env->spec(e.env);
  ASSERT_EQ(s->observation_count, 3u);
  EXPECT_STREQ(s->observations[0].name, "observation");
  EXPECT_EQ(s->observations[0].shape[0], 8);
  EXPECT_STREQ(s->observations[1].name, "achieved_goal");
  EXPECT_EQ(s->observations[1].shape[0], 4);
  EXPECT_STREQ(s->observations[2].name, "desired_goal");
  EXPECT_EQ(s->observations[2].shape[0], 4);
  EXPECT_EQ(s->action.rank, 1u);
  EXPECT_EQ(s->action.shape[0], 4);
  for (int j = 0; j < 4; ++j) {
    EXPECT_FLOAT_EQ(s->action.low[j], -1.7f);
    EXPECT_FLOAT_EQ(s->action.high[j], 1.7f);
  }
  EXPECT_EQ(s->max_episode_steps, 50u);
  const auto *g = static_cast<const aacher_goal_env *>(e.env->get_extension(e.env, AACHER_GOAL_ENV_EXTENSION));
  ASSERT_NE(g, nullptr);
  EXPECT_EQ(g->observation_index, 0u);
  EXPECT_EQ(g->achieved_goal_index, 1u);
  EXPECT_EQ(g->desired_goal_index, 2u);
  EXPECT_EQ(e.env->get_extension(e.env, "no.such/1"), nullptr);
  e.reset(3);
  for (int j = 0; j < 4; ++j) {
    EXPECT_LE(std::abs(e.ag[j]), 1.7f);
    EXPECT_LE(std::abs(e.dg[j]), 1.7f);
    EXPECT_EQ(e.obs[j], e.ag[j]);
    EXPECT_NEAR(e.obs[4 + j], e.ag[j] - e.dg[j], 1e-6);
  }
}

TEST(Env, EpisodeIs50StepsTruncatedRewardMatchesComputeReward) {
  for (const char *type : {"dense", "sparse"}) {
    const Overrides o{{"reward_type", type}, {"collisions", false}};
    Env e("AuboReach", o);
    ASSERT_NE(e.env, nullptr) << e.error;
    const auto *g = static_cast<const aacher_goal_env *>(e.env->get_extension(e.env, AACHER_GOAL_ENV_EXTENSION));
    aacher_goal_reward *reward = g->create_reward(e.env);
    ASSERT_NE(reward, nullptr);
    EXPECT_EQ(reward->goal_dim, 4u);
    e.reset(11);
    uint64_t rs = 5;
    for (int t = 1; t <= 50; ++t) {
      const aacher_step_result r = e.step(action(rs));
      float expect = 0, success = 0;
      ASSERT_EQ(reward->compute_reward(reward, 1, e.ag.data(), e.dg.data(), &expect), AACHER_OK);
      ASSERT_EQ(reward->is_success(reward, 1, e.ag.data(), e.dg.data(), &success), AACHER_OK);
      EXPECT_EQ(static_cast<float>(r.reward), expect) << type << " step " << t;
      EXPECT_EQ(r.success, success > 0.5f ? 1 : 0);
      double d = 0;
      for (int j = 0; j < 4; ++j) d += (e.ag[j] - e.dg[j]) * (e.ag[j] - e.dg[j]);
      d = std::sqrt(d);
      if (std::string(type) == "dense")
        EXPECT_NEAR(r.reward, -d, 1e-5);
      else
        EXPECT_EQ(r.reward, d > 0.1 ? -1.0 : 0.0);
      EXPECT_EQ(r.terminated, 0);
      EXPECT_EQ(r.truncated, t == 50 ? 1 : 0);
    }
    aacher_step_result r{};
    std::vector<float> a(4, 0.0f);
    EXPECT_NE(e.env->step(e.env, a.data(), e.bufs, &r), AACHER_OK);  // past the end without reset
    EXPECT_STRNE(e.env->last_error(e.env), "");
    e.env->destroy(e.env);
    e.env = nullptr;
    float out = 1;
    const float ach[4] = {0, 0, 0, 0}, des[4] = {0.05f, 0, 0, 0};
    ASSERT_EQ(reward->compute_reward(reward, 1, ach, des, &out), AACHER_OK);  // outlives the instance
    EXPECT_FLOAT_EQ(out, std::string(type) == "dense" ? -0.05f : 0.0f);
    reward->destroy(reward);
  }
}

TEST(Env, SeededResetReproducesBitForBit) {
  Env e("AuboReach");
  ASSERT_NE(e.env, nullptr) << e.error;
  auto run = [&](uint64_t seed) {
    e.reset(seed);
    std::vector<float> out(e.obs.begin(), e.obs.end());
    uint64_t rs = 9;
    for (int t = 0; t < 50; ++t) {
      const aacher_step_result r = e.step(action(rs));
      out.insert(out.end(), e.obs.begin(), e.obs.end());
      out.push_back(static_cast<float>(r.reward));
      if (r.truncated) break;
    }
    return out;
  };
  const auto a = run(42);
  const auto other = run(43);
  const auto b = run(42);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0);
  EXPECT_NE(a, other);
  Env fresh("AuboReach");  // and a new instance gives the same
  fresh.reset(42);
  for (int j = 0; j < 8; ++j) EXPECT_EQ(fresh.obs[j], a[j]);
}

TEST(Env, InstancesStepInParallelThreadsAsAlone) {
  // The host steps many instances from a thread pool: each must be independent of the others.
  auto episode = [](Env &e, uint64_t seed) {
    e.reset(seed);
    std::vector<float> out;
    uint64_t rs = seed;
    for (int t = 0; t < 30; ++t) {
      e.step(action(rs));
      out.insert(out.end(), e.ag.begin(), e.ag.end());
    }
    return out;
  };
  Env a("AuboReach"), b("AuboReach");
  ASSERT_NE(a.env, nullptr);
  ASSERT_NE(b.env, nullptr);
  const auto alone_a = episode(a, 21), alone_b = episode(b, 22);
  std::vector<float> par_a, par_b;
  std::thread ta([&] { par_a = episode(a, 21); }), tb([&] { par_b = episode(b, 22); });
  ta.join();
  tb.join();
  EXPECT_EQ(par_a, alone_a);
  EXPECT_EQ(par_b, alone_b);
}

TEST(Env, GoalsAndStartsAreUniformAndCollisionFree) {
  Env e("AuboReach");
  ASSERT_NE(e.env, nullptr) << e.error;
  double mean = 0, lo = 10, hi = -10;
  const int n = 200;
  for (int k = 0; k < n; ++k) {
    e.reset(1000 + k);
    mean += e.dg[0] + e.ag[0];
    lo = std::min<double>(lo, e.dg[0]);
    hi = std::max<double>(hi, e.dg[0]);
  }
  EXPECT_NEAR(mean / (2 * n), 0.0, 0.15);  // the yaw never collides: plain uniform in [-1.7, 1.7]
  EXPECT_LT(lo, -1.5);
  EXPECT_GT(hi, 1.5);
}

TEST(Env, FixedGoal) {
  Env e("AuboReachFixed");
  ASSERT_NE(e.env, nullptr) << e.error;
  const float goal[4] = {-0.503f, 0.605f, -1.676f, 1.391f};
  for (uint64_t seed : {1, 2, 3}) {
    e.reset(seed);
    for (int j = 0; j < 4; ++j) EXPECT_EQ(e.dg[j], goal[j]);
  }
}

TEST(Env, ActionsMoveTheArmTowardsTheGoal) {
  // A proportional policy in joint space reaches the goal well inside 50 steps: the servos follow.
  Env e("AuboReachFixed");
  ASSERT_NE(e.env, nullptr) << e.error;
  e.reset(5);
  aacher_step_result r{};
  int t = 0;
  for (; t < 50 && !r.success; ++t) {
    std::vector<float> a(4);
    for (int j = 0; j < 4; ++j) a[j] = std::clamp((e.dg[j] - e.ag[j]) / 0.05f, -1.7f, 1.7f);
    r = e.step(a);
    ASSERT_EQ(r.info, nullptr) << r.info;
  }
  EXPECT_TRUE(r.success);
  EXPECT_LT(t, 45);
}

TEST(Env, FloorCollisionTruncatesWithReason) {
  // Upper arm down to the horizontal, forearm folded down: the arm hits the floor before step 50.
  Env e("AuboReach");
  ASSERT_NE(e.env, nullptr) << e.error;
  e.reset(8);
  aacher_step_result r{};
  int t = 0;
  for (; t < 50 && !r.truncated; ++t) r = e.step({0.0f, 1.7f, -1.7f, 0.0f});
  ASSERT_LT(t, 50);
  ASSERT_NE(r.info, nullptr);
  const std::string info = r.info;
  EXPECT_EQ(info.rfind("{\"reason\":\"collision: ", 0), 0u) << info;
  EXPECT_NE(info.find("with floor"), std::string::npos) << info;
  EXPECT_EQ(r.terminated, 0);
  // With collisions off the same actions run the full 50 steps (through the floor).
  const Overrides o{{"collisions", false}};
  Env free_env("AuboReach", o);
  free_env.reset(8);
  r = {};
  for (t = 0; t < 50 && !r.truncated; ++t) r = free_env.step({0.0f, 1.7f, -1.7f, 0.0f});
  EXPECT_EQ(t, 50);
  EXPECT_EQ(r.info, nullptr);
}

TEST(Env, GravityWithServosOff) {
  const Overrides o{{"servo", false}, {"collisions", false}};
  Env e("AuboReachFixed", o);
  ASSERT_NE(e.env, nullptr) << e.error;
  e.reset(2);
  const std::vector<float> q0(e.ag.begin(), e.ag.end());
  for (int t = 0; t < 5; ++t) e.step({0, 0, 0, 0});  // 0.25 s, actions have no effect
  double moved = 0;
  for (int j = 1; j < 3; ++j) moved = std::max(moved, std::abs(static_cast<double>(e.ag[j] - q0[j])));
  EXPECT_GT(moved, 0.05);
}

TEST(Env, KinematicModeIsTheAuthorsEnv) {
  const Overrides o{{"physics", false}};
  Env e("AuboReachFixed", o);
  ASSERT_NE(e.env, nullptr) << e.error;
  e.reset(4);
  std::vector<double> q(e.ag.begin(), e.ag.end());  // float-rounded start: compare to 1e-6
  uint64_t rs = 3;
  for (int t = 0; t < 20; ++t) {
    const std::vector<float> a = action(rs);
    const aacher_step_result r = e.step(a);
    if (r.truncated) break;
    for (int j = 0; j < 4; ++j) {
      q[j] = std::clamp(q[j] + 0.05 * static_cast<double>(a[j]), -1.7, 1.7);
      EXPECT_NEAR(e.ag[j], q[j], 1e-6);  // q started from the float observation
    }
  }
}

TEST(Env, BadSettingsGiveClearErrors) {
  const Overrides o{{"urdf", "/nonexistent/aubo.urdf"}};
  Env e("AuboReach", o);
  EXPECT_EQ(e.env, nullptr);
  EXPECT_NE(e.error.find("/nonexistent/aubo.urdf"), std::string::npos) << e.error;
  EXPECT_NE(e.error.find("urdf"), std::string::npos) << e.error;
}
