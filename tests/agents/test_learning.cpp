// End-to-end learning on the in-test point task through the plugin tables: DDPG+HER and AACHER (A3C3) must hold
// a test success of 0.9 over the last epochs of a small budget; a random policy stays far below.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "plugin_support.hpp"
#include "point_task.hpp"

namespace {

constexpr uint32_t kT = 20;       // steps per episode
constexpr float kStep = 0.1f;     // metres per unit action

double test_success(aacher_agent *a, aacher::Rng &rng, int episodes) {
  int ok = 0;
  for (int i = 0; i < episodes; ++i) {
    const auto e = point_task::run(rng, kT, kStep, [&](const float *o, const float *g, float *u) {
      EXPECT_EQ(a->act(a, 1, o, g, 0, u, nullptr), AACHER_OK);
    });
    ok += e.success();
  }
  return double(ok) / episodes;
}

// Trains `epochs` epochs of 10 cycles x (2 episodes, 20 updates, target update); returns each epoch's test success
// (50 episodes).
std::vector<double> learn(const char *path, const char *id, const test_support::Overrides &overrides,
                          int epochs) {
  const test_support::Library lib(path, test_support::null_host());
  const test_support::Settings settings(lib.descriptor(id), overrides);
  std::string err;
  auto *a = static_cast<aacher_agent *>(test_support::create(lib, id, settings, &err));
  if (!a) {
    ADD_FAILURE() << err;
    return {};
  }
  point_task::Reward reward;
  const float low[2] = {-1, -1}, high[2] = {1, 1};
  aacher_agent_setup s{};
  s.obs_dim = 2;
  s.goal_dim = 2;
  s.action_dim = 2;
  s.action_low = low;
  s.action_high = high;
  s.max_episode_steps = kT;
  s.reward = &reward.table;
  s.env_id = "PointTest";
  s.seed = 1;
  s.threads = 1;
  EXPECT_EQ(a->setup(a, &s), AACHER_OK) << a->last_error(a);
  aacher::Rng rng(77), test_rng(78);
  const auto start = std::chrono::steady_clock::now();
  std::vector<double> curve;
  for (int epoch = 0; epoch < epochs; ++epoch) {
    for (int cycle = 0; cycle < 10; ++cycle) {
      std::vector<point_task::Episode> eps;
      for (int k = 0; k < 2; ++k)
        eps.push_back(point_task::run(rng, kT, kStep, [&](const float *o, const float *g, float *u) {
          EXPECT_EQ(a->act(a, 1, o, g, 1, u, nullptr), AACHER_OK);
        }));
      std::vector<aacher_episode> views = {eps[0].view(), eps[1].view()};
      EXPECT_EQ(a->store_episodes(a, 2, views.data()), AACHER_OK) << a->last_error(a);
      EXPECT_EQ(a->train(a, 20), AACHER_OK) << a->last_error(a);
      EXPECT_EQ(a->update_targets(a), AACHER_OK);
    }
    const double success = test_success(a, test_rng, 50);
    curve.push_back(success);
    std::printf("%s epoch %d: test success %.2f (%.1f s)\n", id, epoch, success,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  a->destroy(a);
  return curve;
}

// Learned and kept: the last 5 epochs average at least 0.9 and none falls below 0.8. Both agents measured 0.92-1.0
// in each of epochs 13-17 with the AVX-512, AVX2 and portable kernels; a random policy succeeds in under 0.15.
void expect_learned(const std::vector<double> &curve) {
  ASSERT_GE(curve.size(), 5u);
  double sum = 0, low = 1;
  for (size_t e = curve.size() - 5; e < curve.size(); ++e) {
    sum += curve[e];
    low = std::min(low, curve[e]);
  }
  EXPECT_GE(sum / 5, 0.9) << "mean test success over the last 5 epochs";
  EXPECT_GE(low, 0.8) << "lowest test success over the last 5 epochs";
}

const test_support::Overrides kSmall = {
    {"hidden", "64"}, {"layers", "2"}, {"batch_size", "128"}, {"buffer_size", "100000"}, {"polyak", "0.95"}};

}  // namespace

TEST(Learning, RandomPolicyStaysFarBelow) {
  aacher::Rng rng(5);
  int ok = 0;
  for (int i = 0; i < 200; ++i)
    ok += point_task::run(rng, kT, kStep, [&](const float *, const float *, float *u) {
            u[0] = rng.uniform(-1, 1);
            u[1] = rng.uniform(-1, 1);
          }).success();
  EXPECT_LT(ok / 200.0, 0.15);
}

constexpr int kEpochs = 18;

TEST(Learning, DdpgHerReachesTheGoal) { expect_learned(learn(AGENT_DDPG_HER_PATH, "ddpg_her", kSmall, kEpochs)); }

TEST(Learning, AacherA3C3ReachesTheGoal) {
  auto settings = kSmall;
  settings.insert_or_assign("ensemble", "A3C3");
  expect_learned(learn(AGENT_AACHER_PATH, "aacher", settings, kEpochs));
}
