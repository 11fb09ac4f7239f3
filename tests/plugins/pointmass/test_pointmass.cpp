// The plain-C example plugin, loaded as the host would load it (dlopen + entry symbol).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "plugin_support.hpp"

namespace {

using test_support::Settings;

// The library is initialised without a host (NULL), as a tool loads it.
const test_support::Library &library() {
  static const test_support::Library lib(AACHER_POINTMASS_SO, nullptr);
  return lib;
}

struct PointMass : ::testing::Test {
  const aacher_factory *factory = nullptr;
  const aacher_descriptor *desc = nullptr;
  void SetUp() override {
    factory = library().factory;
    ASSERT_NE(factory, nullptr);
    ASSERT_EQ(factory->count(factory), 1u);
    desc = factory->get_descriptor(factory, 0);
  }
  aacher_env *create(Settings &s) {
    std::string err;
    auto *env = static_cast<aacher_env *>(test_support::create(library(), "PointMass", s, &err));
    EXPECT_NE(env, nullptr) << err;
    return env;
  }
};

struct Buffers {
  std::vector<float> o, ag, g;
  float *ptrs[3];
  explicit Buffers(uint32_t dim) : o(dim), ag(dim), g(dim), ptrs{o.data(), ag.data(), g.data()} {}
};

float distance(const std::vector<float> &a, const std::vector<float> &b) {
  float s = 0;
  for (size_t k = 0; k < a.size(); ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(s);
}

// Success rate over `episodes` of a policy: greedy (straight to the goal) or uniform random.
double success_rate(aacher_env *env, float step_size, bool greedy, int episodes) {
  const uint32_t dim = static_cast<uint32_t>(env->spec(env)->action.shape[0]);
  Buffers b(dim);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  int successes = 0;
  for (int e = 0; e < episodes; ++e) {
    EXPECT_EQ(env->reset(env, 1000 + e, b.ptrs), AACHER_OK);
    aacher_step_result r{};
    std::vector<float> a(dim);
    do {
      for (uint32_t k = 0; k < dim; ++k) a[k] = greedy ? std::clamp((b.g[k] - b.ag[k]) / step_size, -1.f, 1.f) : u(rng);
      EXPECT_EQ(env->step(env, a.data(), b.ptrs, &r), AACHER_OK);
    } while (!r.truncated);
    successes += r.success;
  }
  return static_cast<double>(successes) / episodes;
}

}  // namespace

TEST_F(PointMass, DescriptorAndSpec) {
  EXPECT_STREQ(desc->id, "PointMass");
  EXPECT_STREQ(desc->kind, AACHER_KIND_ENV);
  EXPECT_EQ(desc->flags & AACHER_FLAG_NONDETERMINISTIC, 0u);
  Settings s(desc);
  s["dim"].i = 3;
  aacher_env *env = create(s);
  const aacher_env_spec *spec = env->spec(env);
  ASSERT_EQ(spec->observation_count, 3u);
  EXPECT_STREQ(spec->observations[0].name, "observation");
  EXPECT_STREQ(spec->observations[1].name, "achieved_goal");
  EXPECT_STREQ(spec->observations[2].name, "desired_goal");
  EXPECT_EQ(spec->action.shape[0], 3);
  EXPECT_EQ(spec->max_episode_steps, 25u);
  auto *goal = static_cast<const aacher_goal_env *>(env->get_extension(env, AACHER_GOAL_ENV_EXTENSION));
  ASSERT_NE(goal, nullptr);
  EXPECT_EQ(goal->desired_goal_index, 2u);
  EXPECT_EQ(env->get_extension(env, "aacher.render/1"), nullptr);
  env->destroy(env);
}

TEST_F(PointMass, SeededResetIsReproducibleAndRewardMatchesComputeReward) {
  Settings s(desc);
  s["reward_type"].s = "dense";
  aacher_env *env = create(s), *twin = create(s);
  auto *goal = static_cast<const aacher_goal_env *>(env->get_extension(env, AACHER_GOAL_ENV_EXTENSION));
  aacher_goal_reward *reward = goal->create_reward(env);
  Buffers a(2), b(2);
  ASSERT_EQ(env->reset(env, 42, a.ptrs), AACHER_OK);
  ASSERT_EQ(twin->reset(twin, 42, b.ptrs), AACHER_OK);
  EXPECT_EQ(a.o, b.o);
  EXPECT_EQ(a.g, b.g);
  const float action[2] = {0.3f, -0.7f};
  aacher_step_result ra{}, rb{};
  for (int t = 0; t < 25; ++t) {
    ASSERT_EQ(env->step(env, action, a.ptrs, &ra), AACHER_OK);
    ASSERT_EQ(twin->step(twin, action, b.ptrs, &rb), AACHER_OK);
    EXPECT_EQ(a.o, b.o);
    float r = 0, ok = 0;
    ASSERT_EQ(reward->compute_reward(reward, 1, a.ag.data(), a.g.data(), &r), AACHER_OK);
    ASSERT_EQ(reward->is_success(reward, 1, a.ag.data(), a.g.data(), &ok), AACHER_OK);
    EXPECT_EQ(static_cast<float>(ra.reward), r);
    EXPECT_FLOAT_EQ(r, -distance(a.ag, a.g));
    EXPECT_EQ(ra.success, ok == 1.0f);
    EXPECT_EQ(ra.truncated, t == 24);
    EXPECT_EQ(ra.terminated, 0);
  }
  EXPECT_EQ(env->step(env, action, a.ptrs, &ra), AACHER_INVALID_ARGUMENT);
  EXPECT_NE(std::string(env->last_error(env)).find("reset"), std::string::npos);
  ASSERT_EQ(env->reset(env, 43, a.ptrs), AACHER_OK);
  EXPECT_NE(a.g, b.g);
  env->destroy(env);
  twin->destroy(twin);
  reward->destroy(reward);
}

TEST_F(PointMass, GreedyPolicySolvesItAndRandomDoesNot) {
  Settings s(desc);
  aacher_env *env = create(s);
  const float step = static_cast<float>(s["step_size"].f);
  EXPECT_EQ(success_rate(env, step, true, 50), 1.0);
  EXPECT_LT(success_rate(env, step, false, 200), 0.05);
  env->destroy(env);
}

TEST_F(PointMass, StepBeforeResetIsRefused) {
  Settings s(desc);
  aacher_env *env = create(s);
  Buffers b(2);
  const float action[2] = {0, 0};
  aacher_step_result r{};
  EXPECT_EQ(env->step(env, action, b.ptrs, &r), AACHER_INVALID_ARGUMENT);
  EXPECT_STREQ(env->last_error(env), "step before reset: call reset first");
  env->destroy(env);
}
