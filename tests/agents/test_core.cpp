// Unit tests of the learning core: gradients, Adam, Polyak, normaliser, HER replay, checkpoints, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "aacher/file_io.hpp"
#include "aacher/learning/adam.hpp"
#include "aacher/learning/learner.hpp"
#include "aacher/learning/mlp.hpp"
#include "aacher/learning/normaliser.hpp"
#include "aacher/learning/replay.hpp"
#include "aacher/thread_pool.hpp"
#include "point_task.hpp"

using namespace aacher::learning;
using aacher::Rng;
using aacher::ThreadPool;

namespace {

// |a - b| <= atol + rtol * max(|a|, |b|)
::testing::AssertionResult close(double a, double b, double atol, double rtol) {
  if (std::fabs(a - b) <= atol + rtol * std::max(std::fabs(a), std::fabs(b))) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << a << " vs " << b;
}

std::string temp_path(const std::string &name) {
  return (std::filesystem::temp_directory_path() / ("aacher_agents_" + std::to_string(::getpid()) + "_" + name)).string();
}

Backward whole(uint32_t ncols, const float *dout, float *grad, float *dx) {
  Backward b;
  b.ncols = ncols;
  b.dout = dout;
  b.grad = grad;
  b.dx = dx;
  return b;
}

// Checks backward() of member m against central differences of L = sum(c .* out_m).
void check_mlp_gradients(bool layernorm) {
  const uint32_t members = 2, in = 5, B = 4;
  EnsembleMlp net(members, MlpShape{in, 3, {7, 6}, layernorm});
  Rng rng(7);
  std::vector<float> p(net.size());
  net.init(p.data(), rng);
  for (float &v : p) v += 0.1f * rng.normal();  // non-trivial biases and LayerNorm gains
  std::vector<float> x(in * B), c(3 * B);
  for (float &v : x) v = rng.normal();
  for (float &v : c) v = rng.normal();
  auto trace = net.make_trace(B);
  auto loss = [&](uint32_t m) {
    net.forward(m, p.data(), x.data(), B, trace);
    const float *out = net.output(m, trace);
    double s = 0.0;
    for (size_t k = 0; k < c.size(); ++k) s += double(c[k]) * out[k];
    return s;
  };
  for (uint32_t m = 0; m < members; ++m) {
    std::vector<float> grad(net.member_size()), dx(in * B);
    loss(m);
    net.backward(m, p.data(), x.data(), trace, whole(B, c.data(), grad.data(), dx.data()));
    const float eps = 1e-3f;
    for (size_t k = 0; k < net.member_size(); ++k) {
      float &w = p[m * net.member_size() + k];
      const float keep = w;
      w = keep + eps;
      const double lp = loss(m);
      w = keep - eps;
      const double lm = loss(m);
      w = keep;
      EXPECT_TRUE(close((lp - lm) / (2 * eps), grad[k], 2e-3, 2e-2)) << "member " << m << " param " << k;
    }
    for (size_t k = 0; k < x.size(); ++k) {
      const float keep = x[k];
      x[k] = keep + eps;
      const double lp = loss(m);
      x[k] = keep - eps;
      const double lm = loss(m);
      x[k] = keep;
      EXPECT_TRUE(close((lp - lm) / (2 * eps), dx[k], 2e-3, 2e-2)) << "member " << m << " input " << k;
    }
    // A column sub-range gives the gradient of that part of the batch alone.
    std::vector<float> c2(c);
    std::fill(c2.begin(), c2.begin() + 3, 0.0f);
    std::fill(c2.begin() + 3 * 3, c2.end(), 0.0f);  // only samples 1 and 2 contribute
    std::vector<float> full(net.member_size()), part(net.member_size());
    loss(m);
    net.backward(m, p.data(), x.data(), trace, whole(B, c2.data(), full.data(), nullptr));
    Backward sub = whole(2, c2.data() + 3, part.data(), nullptr);
    sub.col0 = 1;
    net.backward(m, p.data(), x.data(), trace, sub);
    for (size_t k = 0; k < full.size(); ++k) EXPECT_TRUE(close(full[k], part[k], 1e-6, 1e-5)) << k;
  }
}

LearnerConfig small_config(uint32_t actors, uint32_t critics) {
  LearnerConfig c;
  c.actors = actors;
  c.critics = critics;
  c.hidden = {8, 8};
  c.layernorm = true;
  c.batch_size = 6;
  c.buffer_size = 2000;
  c.max_u = 1.5f;
  c.action_l2 = 0.7f;
  c.threads = 2;
  return c;
}

EnvShape small_env(uint32_t obs = 3) {
  EnvShape e;
  e.obs_dim = obs;
  e.goal_dim = 2;
  e.action_dim = 2;
  e.max_episode_steps = 10;
  e.action_low = {-10.0f, -10.0f};  // wider than max_u, so act() returns the mean action unclipped
  e.action_high = {10.0f, 10.0f};
  e.env_id = "PointTest";
  return e;
}

Batch random_batch(const EnvShape &e, uint32_t n, uint64_t seed) {
  Batch b;
  b.resize(n, e.obs_dim, e.goal_dim, e.action_dim);
  Rng rng(seed);
  for (auto *v : {&b.o, &b.o2, &b.g, &b.ag, &b.ag2})
    for (float &x : *v) x = rng.normal();
  for (float &x : b.u) x = rng.uniform(-1.5f, 1.5f);
  for (float &x : b.r) x = rng.uniform() < 0.5f ? -1.0f : 0.0f;
  return b;
}

// Random-walk episodes of the point task, truncated to varying lengths.
std::vector<point_task::Episode> random_episodes(uint32_t count, uint32_t T, uint64_t seed, bool vary_length) {
  Rng rng(seed);
  std::vector<point_task::Episode> eps;
  for (uint32_t i = 0; i < count; ++i) {
    auto e = point_task::run(rng, T, 0.1f, [&](const float *, const float *, float *a) {
      a[0] = rng.uniform(-1, 1);
      a[1] = rng.uniform(-1, 1);
    });
    if (vary_length && i % 3 == 1) {  // truncate to steps = T/2
      e.steps = T / 2;
      e.obs.resize((e.steps + 1) * 2);
      e.ag.resize((e.steps + 1) * 2);
      e.g.resize(e.steps * 2);
      e.u.resize(e.steps * 2);
    }
    eps.push_back(std::move(e));
  }
  return eps;
}

void store(Learner &L, const std::vector<point_task::Episode> &eps) {
  std::vector<aacher_episode> views;
  for (const auto &e : eps) views.push_back(e.view());
  L.store_episodes(uint32_t(views.size()), views.data());
}

EnvShape point_env(uint32_t T) {
  EnvShape e = small_env(2);
  e.max_episode_steps = T;
  e.action_low = {-1.0f, -1.0f};
  e.action_high = {1.0f, 1.0f};
  return e;
}

}  // namespace

TEST(Mlp, GradientsMatchFiniteDifferences) { check_mlp_gradients(false); }
TEST(Mlp, GradientsMatchFiniteDifferencesWithLayerNorm) { check_mlp_gradients(true); }

TEST(Mlp, LayerNormMakesHiddenLayersScaleInvariant) {
  // With LayerNorm after the first Linear, scaling a sample's input by a positive factor (and zero first-layer
  // biases, as initialised) leaves every output unchanged, up to LayerNorm's eps.
  EnsembleMlp net(1, MlpShape{4, 1, {16}, true});
  Rng rng(3);
  std::vector<float> p(net.size()), x(4 * 3);
  net.init(p.data(), rng);
  for (float &v : x) v = 3.0f * rng.normal() + 2.0f;
  auto tr = net.make_trace(3);
  net.forward(0, p.data(), x.data(), 3, tr);
  const std::vector<float> out1(net.output(0, tr), net.output(0, tr) + 3);
  for (float &v : x) v *= 10.0f;
  net.forward(0, p.data(), x.data(), 3, tr);
  for (int b = 0; b < 3; ++b) EXPECT_NEAR(net.output(0, tr)[b], out1[b], 1e-3f);
  EnsembleMlp plain(1, MlpShape{4, 1, {16}, false});  // and without LayerNorm it is not
  std::vector<float> q(plain.size());
  plain.init(q.data(), rng);
  auto tq = plain.make_trace(3);
  plain.forward(0, q.data(), x.data(), 3, tq);
  const float big = plain.output(0, tq)[0];
  for (float &v : x) v /= 10.0f;
  plain.forward(0, q.data(), x.data(), 3, tq);
  EXPECT_GT(std::fabs(big - plain.output(0, tq)[0]), 1e-2f);
}

TEST(Mlp, InferGivesTheForwardsOutputsBitForBit) {
  // infer() keeps no activations (target nets, acting); on the same columns it must give forward()'s outputs
  // exactly, on shapes that take the tiled products and their epilogues, and write no other column.
  for (bool layernorm : {false, true}) {
    const uint32_t in = 11, out = 3, B = 45;
    EnsembleMlp net(2, MlpShape{in, out, {40, 37}, layernorm});
    Rng rng(11);
    std::vector<float> p(net.size()), x(in * B);
    net.init(p.data(), rng);
    for (float &v : p) v += 0.1f * rng.normal();
    for (float &v : x) v = rng.normal();
    auto trace = net.make_trace(B);
    for (uint32_t m = 0; m < 2; ++m)
      for (auto [col0, ncols] : {std::pair<uint32_t, uint32_t>{0, B}, {7, 13}, {30, 15}, {44, 1}}) {
        net.forward(m, p.data(), x.data(), col0, ncols, trace);
        const float *want = net.output(m, trace);
        std::vector<float> got(size_t(out) * B, -7.0f);
        net.infer(m, p.data(), x.data(), col0, ncols, got.data());
        for (uint32_t c = 0; c < B; ++c)
          for (uint32_t k = 0; k < out; ++k) {
            const size_t at = size_t(c) * out + k;
            if (c >= col0 && c < col0 + ncols)
              EXPECT_EQ(std::memcmp(&got[at], &want[at], sizeof(float)), 0) << layernorm << " " << m << " " << c;
            else
              EXPECT_EQ(got[at], -7.0f) << "column " << c << " is outside the range";
          }
      }
  }
}

TEST(Adam, MatchesHandComputedSteps) {
  Adam adam;
  adam.lr = 0.1f;
  adam.resize(2);
  std::vector<float> p = {1.0f, -2.0f};
  const float g1[2] = {0.5f, -0.1f}, g2[2] = {-0.3f, 0.2f};
  adam.update(p.data(), g1, nullptr);
  // a = 0.1 * sqrt(1 - 0.999) / (1 - 0.9) = 0.0316228; m = (0.05, -0.01); v = (0.00025, 0.00001)
  EXPECT_NEAR(adam.m[0], 0.05f, 1e-7f);
  EXPECT_NEAR(adam.v[1], 1e-5f, 1e-5f * 1e-4f);
  EXPECT_NEAR(p[0], 0.90000006f, 1e-6f);
  EXPECT_NEAR(p[1], -1.90000032f, 1e-6f);
  ThreadPool pool(2);
  adam.update(p.data(), g2, &pool);
  // a = 0.1 * sqrt(1 - 0.999^2) / (1 - 0.9^2) = 0.0235317; m = (0.015, 0.011); v = (0.00033975, 0.00004999)
  EXPECT_EQ(adam.step, 2u);
  EXPECT_NEAR(adam.m[0], 0.015f, 1e-7f);
  EXPECT_NEAR(adam.v[0], 0.00033975f, 0.00033975f * 1e-4f);
  EXPECT_NEAR(p[0], 0.88085027f, 2e-6f);
  EXPECT_NEAR(p[1], -1.93661062f, 2e-6f);
}

TEST(Polyak, MovesTargetsTowardsMain) {
  std::vector<float> target = {1.0f, 2.0f, -1.0f}, main = {3.0f, 4.0f, -1.0f};
  polyak_update(target.data(), main.data(), 3, 0.9f, nullptr);
  EXPECT_FLOAT_EQ(target[0], 1.2f);
  EXPECT_FLOAT_EQ(target[1], 2.2f);
  EXPECT_FLOAT_EQ(target[2], -1.0f);
}

TEST(Normaliser, MatchesDirectComputation) {
  Normaliser n(3, 0.01, 5.0);
  Rng rng(11);
  std::vector<float> rows(3 * 50);
  for (size_t i = 0; i < rows.size(); ++i) rows[i] = (i % 3 == 2) ? 4.0f : 2.0f * rng.normal() + float(i % 3);
  n.add(rows.data(), 20);
  n.add(rows.data() + 3 * 20, 30);
  EXPECT_EQ(n.count, 0.0);  // pending until recompute
  n.recompute(nullptr);
  EXPECT_EQ(n.count, 50.0);
  for (int d = 0; d < 3; ++d) {
    double s = 0, q = 0;
    for (int r = 0; r < 50; ++r) s += rows[r * 3 + d];
    const double mean = s / 50;
    for (int r = 0; r < 50; ++r) q += (rows[r * 3 + d] - mean) * (rows[r * 3 + d] - mean);
    const double sd = std::max(0.01, std::sqrt(q / 50));
    EXPECT_NEAR(n.mean()[d], mean, 1e-5);
    EXPECT_NEAR(n.std()[d], sd, 1e-4) << d;
  }
  EXPECT_FLOAT_EQ(n.std()[2], 0.01f);  // constant column: std floored at eps
  const float x[3] = {1000.0f, n.mean()[1] + n.std()[1], 4.0f};
  float out[3];
  n.normalise(x, out);
  EXPECT_FLOAT_EQ(out[0], 5.0f);  // clipped
  EXPECT_NEAR(out[1], 1.0f, 1e-5f);
  EXPECT_FLOAT_EQ(out[2], 0.0f);
}

TEST(Replay, HerFutureSamplingRelabelsWithinTheEpisode) {
  const uint32_t T = 10;
  Replay replay(2, 2, 2, T, 1000);
  // Achieved goal at index t of episode e is (e, t): which episode and step a goal came from is readable.
  for (uint32_t e = 0; e < 6; ++e) {
    const uint32_t steps = e == 3 ? 4 : T;
    std::vector<float> obs, ag, g, u;
    for (uint32_t t = 0; t <= steps; ++t) {
      obs.insert(obs.end(), {float(e), float(t)});
      ag.insert(ag.end(), {float(e), float(t)});
    }
    for (uint32_t t = 0; t < steps; ++t) {
      g.insert(g.end(), {-1.0f, -1.0f});
      u.insert(u.end(), {0.1f * t, 0.0f});
    }
    replay.store(aacher_episode{steps, obs.data(), ag.data(), g.data(), u.data()});
  }
  EXPECT_EQ(replay.transitions(), 5u * T + 4u);
  point_task::Reward reward;
  Rng rng(5);
  const uint32_t n = 20000;
  Batch b;
  b.resize(n, 2, 2, 2);
  replay.sample(rng, n, 0.8f, &reward.table, b);
  EXPECT_EQ(reward.calls.load(), 1u);  // one vectorised call
  EXPECT_EQ(reward.rows.load(), n);
  uint32_t relabelled = 0;
  for (uint32_t k = 0; k < n; ++k) {
    const uint32_t e = b.episode[k], t = b.t[k];
    const uint32_t steps = e == 3 ? 4 : T;
    ASSERT_LT(t, steps);
    EXPECT_EQ(b.o[2 * k], float(e));
    EXPECT_EQ(b.o[2 * k + 1], float(t));
    EXPECT_EQ(b.o2[2 * k + 1], float(t + 1));
    EXPECT_EQ(b.ag2[2 * k + 1], float(t + 1));
    EXPECT_FLOAT_EQ(b.u[2 * k], 0.1f * t);
    if (b.goal_t[k] != UINT32_MAX) {
      ++relabelled;
      ASSERT_GE(b.goal_t[k], t + 1);
      ASSERT_LE(b.goal_t[k], steps);
      EXPECT_EQ(b.g[2 * k], float(e));  // the same episode's achieved goal
      EXPECT_EQ(b.g[2 * k + 1], float(b.goal_t[k]));
    } else {
      EXPECT_EQ(b.g[2 * k], -1.0f);
    }
    // The reward is recomputed for (ag at t+1, goal): 0 exactly when the goal is the next achieved goal.
    const bool reached = b.g[2 * k] == float(e) && b.g[2 * k + 1] == float(t + 1);
    EXPECT_EQ(b.r[k], reached ? 0.0f : -1.0f);
  }
  // future_p = 0.8; std of the ratio is sqrt(0.16 / 20000) = 0.0028.
  EXPECT_NEAR(double(relabelled) / n, 0.8, 0.015);
}

TEST(Replay, CircularByEpisodeAndValidated) {
  Replay replay(1, 1, 1, 5, 15);  // 3 episodes
  EXPECT_EQ(replay.capacity_episodes(), 3u);
  std::vector<float> obs(6, 0.0f), ag(6, 0.0f), g(5, 0.0f), u(5, 0.0f);
  for (int i = 0; i < 4; ++i) replay.store(aacher_episode{uint32_t(2 + i), obs.data(), ag.data(), g.data(), u.data()});
  EXPECT_EQ(replay.episodes(), 3u);
  EXPECT_EQ(replay.transitions(), 3u + 4u + 5u);  // the first (2 steps) was overwritten
  EXPECT_THROW(replay.store(aacher_episode{6, obs.data(), ag.data(), g.data(), u.data()}), std::invalid_argument);
  EXPECT_THROW(replay.store(aacher_episode{3, nullptr, ag.data(), g.data(), u.data()}), std::invalid_argument);
  obs[1] = NAN;
  EXPECT_THROW(replay.store(aacher_episode{3, obs.data(), ag.data(), g.data(), u.data()}), std::invalid_argument);
}

TEST(Replay, ARefusedEpisodeLeavesItsSlotAsItWas) {
  // The NaN is in the last array copied: nothing of the episode may reach the slot it would overwrite.
  Replay replay(1, 1, 1, 4, 8);  // 2 episodes
  std::vector<float> obs(5, 1.0f), ag(5, 2.0f), g(4, 3.0f), u(4, 0.5f);
  replay.store(aacher_episode{4, obs.data(), ag.data(), g.data(), u.data()});
  replay.store(aacher_episode{4, obs.data(), ag.data(), g.data(), u.data()});  // full: slot 0 is next
  std::vector<float> obs2(5, 9.0f), ag2(5, 9.0f), g2(4, 9.0f), u2(4, 0.25f);
  u2[2] = NAN;  // the last action of the 3-step episode
  EXPECT_THROW(replay.store(aacher_episode{3, obs2.data(), ag2.data(), g2.data(), u2.data()}), std::invalid_argument);
  EXPECT_EQ(replay.transitions(), 8u);
  Batch b;
  b.resize(64, 1, 1, 1);
  Rng rng(1);
  point_task::Reward reward(1);
  replay.sample(rng, 64, 0.0f, &reward.table, b, 0);
  for (uint32_t k = 0; k < 64; ++k) {
    EXPECT_EQ(b.o[k], 1.0f);
    EXPECT_EQ(b.u[k], 0.5f);
  }
}

// An episode stored as terminated marks its last transition done, whatever goal it is sampled with; every other
// transition, and every transition of an episode cut off by the time limit, bootstraps.
TEST(Replay, TerminalFlagMarksTheLastTransitionOnly) {
  Replay replay(1, 1, 1, 6, 60);
  std::vector<float> obs(7), ag(7), g(6), u(6);
  for (uint32_t k = 0; k < 7; ++k) obs[k] = ag[k] = float(k);
  replay.store(aacher_episode{4, obs.data(), ag.data(), g.data(), u.data()}, true);   // slot 0: terminated at 4
  replay.store(aacher_episode{6, obs.data(), ag.data(), g.data(), u.data()}, false);  // slot 1: time limit
  Batch b;
  b.resize(4000, 1, 1, 1);
  Rng rng(3);
  point_task::Reward reward(1);
  replay.sample(rng, 4000, 0.8f, &reward.table, b);
  uint32_t done = 0;
  for (uint32_t k = 0; k < b.n; ++k) {
    const bool last_of_terminated = b.episode[k] == 0 && b.t[k] == 3;
    EXPECT_EQ(b.done[k], last_of_terminated ? 1.0f : 0.0f) << "slot " << b.episode[k] << " t " << b.t[k];
    done += b.done[k] == 1.0f;
  }
  EXPECT_GT(done, 300u);  // a quarter of slot 0's samples: about 500
  // Stored again over an old terminated slot, a time-limited episode clears the flag.
  Replay small(1, 1, 1, 6, 6);  // one slot
  small.store(aacher_episode{4, obs.data(), ag.data(), g.data(), u.data()}, true);
  small.store(aacher_episode{4, obs.data(), ag.data(), g.data(), u.data()}, false);
  small.sample(rng, 200, 0.8f, &reward.table, b);
  for (uint32_t k = 0; k < 200; ++k) EXPECT_EQ(b.done[k], 0.0f);
}

TEST(Learner, StoreEpisodesStoresNoneWhenOneIsRefused) {
  point_task::Reward reward;
  const EnvShape env = point_env(5);
  Learner L("ddpg_her", small_config(1, 1), env, &reward.table, 1);
  auto eps = random_episodes(2, 5, 3, false);
  eps[1].u[3] = NAN;
  std::vector<aacher_episode> views = {eps[0].view(), eps[1].view()};
  EXPECT_THROW(L.store_episodes(2, views.data()), std::invalid_argument);
  EXPECT_EQ(L.replay().episodes(), 0u);
  EXPECT_EQ(L.obs_stats().count, 0.0);
}

// Every coordinate of the analytic gradients against finite differences of the float losses with steps of
// 1e-3. Where no ReLU changes sign within the step, the loss is smooth there and the central difference must
// match (its error, about 1e-5 from the third derivative plus 1e-4 from float rounding, is well inside the
// tolerance). A ReLU input can lie closer to 0 than the step changes it: actor 0's second hidden layer has
// one at -1.2e-4 on a sample of this batch, and with LayerNorm a step in any parameter that feeds the layer
// moves it (through the layer's mean and variance): 14 of A1C1's 170 actor gradients and 10 of A2C3's 340
// differed from the central difference by 6-150 %. Such a kink shows itself as one-sided differences that disagree; there the
// gradient must match the one-sided difference on the side without the kink (the ReLU's derivative at 0 is
// that of one side, so a kink at the point itself is covered too).
void check_ensemble_gradients(uint32_t D, uint32_t P, bool layernorm) {
  SCOPED_TRACE("A" + std::to_string(D) + "C" + std::to_string(P) + (layernorm ? " layernorm" : ""));
  point_task::Reward reward;
  const EnvShape env = small_env();
  LearnerConfig cfg = small_config(D, P);
  cfg.layernorm = layernorm;
  cfg.clip_return = false;  // keep the target away from the clip kinks for the check
  Learner L("aacher", cfg, env, &reward.table, 3);
  // Move the target networks away from the main ones so the target term matters.
  Rng rng(9);
  for (float &v : L.target_critic_params()) v += 0.05f * rng.normal();
  for (float &v : L.target_actor_params()) v += 0.05f * rng.normal();
  const Batch batch = random_batch(env, cfg.batch_size, 21);
  L.compute_gradients(batch);
  const AlignedFloats gc = L.critic_grad(), ga = L.actor_grad(), gu = LearnerProbe(L).mean_action_grad();
  const float eps = 1e-3f;
  auto check = [&](AlignedFloats &x, const AlignedFloats &g, const char *what, auto &&loss) {
    ASSERT_EQ(x.size(), g.size());
    const double l0 = loss();
    size_t kinks = 0;
    for (size_t k = 0; k < x.size(); ++k) {
      const float keep = x[k];
      x[k] = keep + eps;
      const double lp = loss();
      x[k] = keep - eps;
      const double lm = loss();
      x[k] = keep;
      const double right = (lp - l0) / eps, left = (l0 - lm) / eps, central = (lp - lm) / (2 * eps);
      if (close(right, left, 3e-3, 3e-2)) {
        EXPECT_TRUE(close(central, g[k], 3e-3, 3e-2)) << what << " " << k;
      } else {
        ++kinks;
        EXPECT_TRUE(close(right, g[k], 3e-3, 3e-2) || close(left, g[k], 3e-3, 3e-2))
            << what << " " << k << " (a kink within the step): " << g[k] << " vs one-sided " << left << ", " << right;
      }
    }
    EXPECT_LE(kinks, x.size() / 4) << what << ": kinks near most coordinates would leave the check weak";
  };
  check(L.critic_params(), gc, "critic param", [&] { return double(LearnerProbe(L).evaluate(batch).critic); });
  check(L.actor_params(), ga, "actor param", [&] { return double(LearnerProbe(L).evaluate(batch).actor); });
  // The actor loss wrt the mean action, at the mean action the actors give.
  AlignedFloats u(size_t(batch.n) * env.action_dim);
  L.act(batch.n, batch.o.data(), batch.g.data(), false, u.data(), nullptr);
  check(u, gu, "mean action", [&] { return double(LearnerProbe(L).actor_loss_at(batch, u.data())); });
  // The critic loss does not depend on the (main) actors.
  const Losses before = LearnerProbe(L).evaluate(batch);
  L.actor_params()[0] += 0.5f;
  EXPECT_EQ(LearnerProbe(L).evaluate(batch).critic, before.critic);
}

TEST(Learner, EnsembleLossGradientsMatchFiniteDifferences) {
  check_ensemble_gradients(1, 1, false);
  check_ensemble_gradients(2, 3, false);
}

TEST(Learner, EnsembleLossGradientsMatchFiniteDifferencesWithLayerNorm) {
  check_ensemble_gradients(1, 1, true);
  check_ensemble_gradients(2, 3, true);
}

// One critic, gamma 0.5 (clip range [-2, 0]), a random batch with reward 0: the critic-target tests move the target
// critic's output bias (its last parameter) and compare the losses.
struct TargetCase {
  point_task::Reward reward;
  LearnerConfig cfg = [] {
    LearnerConfig c = small_config(1, 1);
    c.gamma = 0.5f;
    return c;
  }();
  Learner L{"aacher", cfg, small_env(), &reward.table, 3};
  Batch batch = random_batch(small_env(), cfg.batch_size, 4);
  TargetCase() {
    for (float &r : batch.r) r = 0.0f;
  }
  float &target_bias() { return L.target_critic_params().back(); }
  float critic_loss() { return LearnerProbe(L).evaluate(batch).critic; }
};

TEST(Learner, CriticTargetIsClipped) {
  TargetCase c;
  Learner &L = c.L;
  Batch &batch = c.batch;
  auto &tp = L.target_critic_params();
  tp[tp.size() - 1] += 100.0f;  // the target critic's output huge: last parameter = its output bias
  // Q(s,a) from the main critic is ~0, target clipped to 0: loss = mean(Q^2), small.
  const float with_big_target = LearnerProbe(L).evaluate(batch).critic;
  EXPECT_LT(with_big_target, 1.0f);
  tp[tp.size() - 1] -= 200.0f;  // target -> -100*0.5 = -50, clipped to -2
  const float with_low_target = LearnerProbe(L).evaluate(batch).critic;
  EXPECT_GT(with_low_target, 2.0f);
  EXPECT_LT(with_low_target, 6.5f);
}

// y = r + gamma * (1 - done) * Q': at a terminal transition the target is r alone (then clipped as always).
TEST(Learner, BootstrapStopsAtTerminalTransitions) {
  TargetCase c;
  c.target_bias() -= 100.0f;  // the target critic says about -100: y = r + 0.5 Q' is clipped to -2
  for (float &d : c.batch.done) d = 0.0f;
  const float bootstrapped = c.critic_loss();  // mean((-2 - Q)^2), Q about 0
  EXPECT_GT(bootstrapped, 2.0f);
  for (float &d : c.batch.done) d = 1.0f;
  const float terminal = c.critic_loss();  // y = r = 0: mean(Q^2)
  EXPECT_LT(terminal, 1.0f);
  for (float &r : c.batch.r) r = -1.0f;  // y = r = -1, inside the clip range
  const float terminal_r = c.critic_loss();
  EXPECT_GT(terminal_r, terminal);
  EXPECT_LT(terminal_r, bootstrapped);
}

TEST(Learner, TerminalFlagsAreZeroOrOne) {
  point_task::Reward reward;
  Learner L("aacher", small_config(1, 1), point_env(10), &reward.table, 1);
  const auto eps = random_episodes(2, 10, 2, false);
  const aacher_episode views[2] = {eps[0].view(), eps[1].view()};
  const int32_t bad[2] = {0, 2};
  try {
    L.store_episodes(2, views, bad);
    FAIL() << "accepted a terminated flag of 2";
  } catch (const std::invalid_argument &e) {
    EXPECT_STREQ(e.what(), "store_episodes: terminated[1] = 2: expected 0 or 1");
  }
  EXPECT_EQ(L.replay().episodes(), 0u);
  const int32_t good[2] = {1, 0};
  L.store_episodes(2, views, good);
  EXPECT_EQ(L.replay().episodes(), 2u);
}

TEST(Learner, ActUsesTheMeanActionAndExploresWithinBounds) {
  point_task::Reward reward;
  EnvShape env = small_env();
  env.action_low = {-0.5f, -2.0f};
  env.action_high = {0.5f, 2.0f};
  LearnerConfig cfg = small_config(3, 2);
  Learner L("aacher", cfg, env, &reward.table, 5);
  const Batch b = random_batch(env, 6, 8);
  std::vector<float> a1(12), a2(12), q(6);
  L.act(6, b.o.data(), b.g.data(), false, a1.data(), q.data());
  L.act(6, b.o.data(), b.g.data(), false, a2.data(), nullptr);
  EXPECT_EQ(a1, a2);  // deterministic without exploration
  for (size_t k = 0; k < 12; ++k) EXPECT_LE(std::fabs(a1[k]), k % 2 ? 1.5f : 0.5f);
  for (float v : q) EXPECT_TRUE(std::isfinite(v));
  int differ = 0;
  for (int rep = 0; rep < 50; ++rep) {
    L.act(6, b.o.data(), b.g.data(), true, a2.data(), nullptr);
    for (size_t k = 0; k < 12; ++k) {
      EXPECT_GE(a2[k], env.action_low[k % 2]);
      EXPECT_LE(a2[k], env.action_high[k % 2]);
      EXPECT_LE(std::fabs(a2[k]), cfg.max_u);
      differ += a2[k] != a1[k];
    }
  }
  EXPECT_GT(differ, 500);
}

// The snapshot acts as act() did when it was taken (its exploration from the same stream), on its own thread while
// train() and update_targets() run, and keeps doing so, whatever the networks and normalisers do, until it is
// taken again.
TEST(Learner, PolicySnapshotActsAsActDidWhileTrainRunsBeside) {
  point_task::Reward reward;
  LearnerConfig cfg = small_config(3, 2);
  cfg.threads = 2;
  const EnvShape env = point_env(10);
  Learner L("aacher", cfg, env, &reward.table, 5), twin("aacher", cfg, env, &reward.table, 5);
  EXPECT_THROW(L.act_snapshot(1, nullptr, nullptr, false, nullptr), std::logic_error);
  for (Learner *l : {&L, &twin}) {
    store(*l, random_episodes(5, 10, 2, true));
    l->train(3);
  }
  const Batch b = random_batch(env, 4, 8);
  const size_t na = size_t(4) * env.action_dim;
  std::vector<float> mean(na), expected(na * 20), got(na * 20);
  L.act(4, b.o.data(), b.g.data(), false, mean.data(), nullptr);
  for (int rep = 0; rep < 20; ++rep) twin.act(4, b.o.data(), b.g.data(), true, &expected[rep * na], nullptr);
  L.take_snapshot();
  std::thread rollout([&] {
    for (int rep = 0; rep < 20; ++rep) L.act_snapshot(4, b.o.data(), b.g.data(), true, &got[rep * na]);
  });
  L.train(10);
  L.update_targets();
  rollout.join();
  EXPECT_EQ(got, expected);
  store(L, random_episodes(2, 10, 7, true));  // the normalisers move on too
  std::vector<float> after(na), frozen(na);
  L.act(4, b.o.data(), b.g.data(), false, after.data(), nullptr);
  L.act_snapshot(4, b.o.data(), b.g.data(), false, frozen.data());
  EXPECT_NE(after, mean);   // the networks moved on
  EXPECT_EQ(frozen, mean);  // the snapshot did not
  L.take_snapshot();
  L.act_snapshot(4, b.o.data(), b.g.data(), false, frozen.data());
  EXPECT_EQ(frozen, after);
}

TEST(Learner, StoreEpisodesUpdatesTheNormaliserFromHerSamples) {
  point_task::Reward reward;
  const uint32_t T = 10;
  Learner L("aacher", small_config(1, 1), point_env(T), &reward.table, 1);
  const auto eps = random_episodes(4, T, 3, true);
  store(L, eps);
  const uint32_t total = 10 + 5 + 10 + 10;  // episode 1 was truncated to 5 steps
  EXPECT_EQ(L.replay().transitions(), total);
  EXPECT_EQ(L.obs_stats().count, double(total));  // steps samples per episode
  EXPECT_EQ(L.goal_stats().count, double(total));
  EXPECT_EQ(reward.calls.load(), 4u);
  // Obs means lie within the range of the stored observations.
  EXPECT_LT(std::fabs(L.obs_stats().mean()[0]), 1.0f);
}

TEST(Learner, SameSeedGivesIdenticalParameters) {
  // Each run also shifts the heap, so buffer addresses (and their alignment) differ between runs.
  std::vector<std::unique_ptr<char[]>> shifts;
  auto run = [&](uint32_t threads, uint64_t seed) {
    shifts.emplace_back(new char[24 * shifts.size() + 8]);
    point_task::Reward reward;
    LearnerConfig cfg = small_config(3, 3);
    cfg.threads = threads;
    Learner L("aacher", cfg, point_env(10), &reward.table, seed);
    store(L, random_episodes(5, 10, 2, true));
    L.train(5);
    L.update_targets();
    AlignedFloats all = L.actor_params();
    all.insert(all.end(), L.critic_params().begin(), L.critic_params().end());
    all.insert(all.end(), L.target_critic_params().begin(), L.target_critic_params().end());
    return all;
  };
  const auto a = run(2, 42), b = run(2, 42), c = run(1, 42), d = run(2, 43);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0);
  for (int rep = 0; rep < 5; ++rep) EXPECT_EQ(run(2, 42), a) << rep;
  EXPECT_EQ(std::memcmp(a.data(), c.data(), a.size() * sizeof(float)), 0);  // thread count does not matter either
  EXPECT_NE(std::memcmp(a.data(), d.data(), a.size() * sizeof(float)), 0);
}

TEST(Learner, CollectiveOfOneWorkerGivesTheSameBits) {
  // With a collective, Adam runs as one pass after the all-reduce; without, per member inside the gradient
  // tasks. One worker whose all-reduce changes nothing must give exactly the same parameters.
  aacher_collective one{};
  one.rank = 0;
  one.size = 1;
  one.allreduce_sum_f32 = [](const aacher_collective *, float *, uint64_t) { return AACHER_OK; };
  one.allreduce_sum_f64 = [](const aacher_collective *, double *, uint64_t) { return AACHER_OK; };
  one.broadcast = [](const aacher_collective *, void *, uint64_t) { return AACHER_OK; };
  auto run = [&](const aacher_collective *c) {
    point_task::Reward reward;
    Learner L("aacher", small_config(3, 2), point_env(10), &reward.table, 5, c);
    store(L, random_episodes(5, 10, 2, true));
    L.train(6);
    AlignedFloats all = L.actor_params();
    all.insert(all.end(), L.critic_params().begin(), L.critic_params().end());
    all.insert(all.end(), L.critic_adam().v.begin(), L.critic_adam().v.end());
    return all;
  };
  EXPECT_EQ(run(nullptr), run(&one));
}

TEST(Checkpoint, RoundTripContinuesIdentically) {
  point_task::Reward reward;
  const std::string path = temp_path("roundtrip.ckpt");
  LearnerConfig cfg = small_config(2, 2);
  Learner a("aacher", cfg, point_env(10), &reward.table, 1);
  store(a, random_episodes(6, 10, 2, true));
  a.train(4);
  a.update_targets();
  a.save(path, true);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  Learner b("aacher", cfg, point_env(10), &reward.table, 99);
  b.load(path);
  EXPECT_EQ(a.actor_params(), b.actor_params());
  EXPECT_EQ(a.target_critic_params(), b.target_critic_params());
  EXPECT_EQ(a.critic_adam().v, b.critic_adam().v);
  EXPECT_EQ(a.actor_adam().step, b.actor_adam().step);
  EXPECT_EQ(a.obs_stats().sumsq, b.obs_stats().sumsq);
  EXPECT_EQ(a.replay().transitions(), b.replay().transitions());
  EXPECT_EQ(a.updates(), b.updates());
  // Both continue alike: same replay contents and RNG streams.
  const auto more = random_episodes(2, 10, 8, false);
  for (Learner *L : {&a, &b}) {
    store(*L, more);
    L->train(3);
    L->update_targets();
  }
  EXPECT_EQ(a.actor_params(), b.actor_params());
  EXPECT_EQ(a.critic_params(), b.critic_params());
  std::vector<float> ua(2), ub(2);
  const float o[2] = {0.1f, 0.2f}, g[2] = {0.3f, -0.1f};
  a.act(1, o, g, true, ua.data(), nullptr);
  b.act(1, o, g, true, ub.data(), nullptr);
  EXPECT_EQ(ua, ub);
  // Without the replay buffer the file is smaller and the buffer is left as it is.
  const std::string lean = temp_path("lean.ckpt");
  a.save(lean, false);
  EXPECT_LT(std::filesystem::file_size(lean), std::filesystem::file_size(path));
  Learner c("aacher", cfg, point_env(10), &reward.table, 5);
  c.load(lean);
  EXPECT_EQ(c.critic_params(), a.critic_params());
  EXPECT_EQ(c.replay().transitions(), 0u);
  std::filesystem::remove(path);
  std::filesystem::remove(lean);
}

// The replay's terminal flags survive a checkpoint: both learners then train alike on terminated episodes.
TEST(Checkpoint, KeepsTheTerminalFlags) {
  point_task::Reward reward;
  const std::string path = temp_path("terminal.ckpt");
  LearnerConfig cfg = small_config(1, 1);
  cfg.batch_size = 256;
  Learner a("aacher", cfg, point_env(10), &reward.table, 1);
  const auto eps = random_episodes(4, 10, 2, true);
  std::vector<aacher_episode> views;
  for (const auto &e : eps) views.push_back(e.view());
  const int32_t flags[4] = {1, 0, 1, 0};
  a.store_episodes(4, views.data(), flags);
  a.save(path, true);
  Learner b("aacher", cfg, point_env(10), &reward.table, 2);
  b.load(path);
  Batch ba, bb;
  a.sample_batch(ba);
  b.sample_batch(bb);
  EXPECT_EQ(ba.done, bb.done);
  EXPECT_GT(std::count(ba.done.begin(), ba.done.end(), 1.0f), 0);
  a.train(3);
  b.train(3);
  EXPECT_EQ(a.critic_params(), b.critic_params());
  std::filesystem::remove(path);
}

// The replay's serialised form changed with the terminal flags (format version 2): a file of version 1 (or any
// other than 2 and 3) is refused, saying which versions.
TEST(Checkpoint, RefusesOtherFormatVersions) {
  point_task::Reward reward;
  const std::string path = temp_path("version.ckpt");
  Learner a("aacher", small_config(1, 1), point_env(10), &reward.table, 1);
  a.save(path, false);
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  EXPECT_EQ(version, 3u);
  for (uint32_t other : {1u, 4u}) {
    std::memcpy(bytes.data() + 8, &other, 4);
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
    try {
      a.load(path);
      ADD_FAILURE() << "loaded a file of format version " << other;
    } catch (const std::runtime_error &e) {
      EXPECT_NE(std::string(e.what()).find("refused: format version " + std::to_string(other) +
                                           ", this agent reads versions 2 to 3 only"),
                std::string::npos)
          << e.what();
    }
  }
  std::filesystem::remove(path);
}

// Every setting that scales what the networks see or output is in the file (format version 3), and a learner with
// another value refuses it naming both: a policy trained with max_u 1.5 would otherwise act 1.7/1.5 times as large
// under max_u 1.7. A version 2 file, which has none of them, still loads.
TEST(Checkpoint, RefusesOtherScalesAndReadsVersionTwo) {
  point_task::Reward reward;
  const std::string path = temp_path("scales.ckpt");
  const LearnerConfig cfg = small_config(1, 1);
  Learner a("aacher", cfg, point_env(10), &reward.table, 1);
  store(a, random_episodes(3, 10, 2, false));
  a.train(2);
  a.save(path, false);
  auto refusal = [&](const LearnerConfig &c, const EnvShape &e) {
    Learner other("aacher", c, e, &reward.table, 2);
    try {
      other.load(path);
    } catch (const std::runtime_error &err) {
      return std::string(err.what());
    }
    return std::string("(loaded)");
  };
  auto with = [&](float LearnerConfig::*field, float value) {
    LearnerConfig c = cfg;
    c.*field = value;
    return refusal(c, point_env(10));
  };
  auto expect_has = [](const std::string &text, const std::string &part) {
    EXPECT_NE(text.find(part), std::string::npos) << text;
  };
  expect_has(with(&LearnerConfig::max_u, 1.7f), "refused: it was trained with max_u 1.5, this agent has max_u 1.7");
  expect_has(with(&LearnerConfig::clip_obs, 100.0f), "trained with clip_obs 200, this agent has clip_obs 100");
  expect_has(with(&LearnerConfig::norm_eps, 0.001f), "trained with norm_eps 0.01, this agent has norm_eps 0.001");
  expect_has(with(&LearnerConfig::norm_clip, 3.0f), "trained with norm_clip 5, this agent has norm_clip 3");
  EnvShape wide = point_env(10);
  wide.action_low = {-1.7f, -1.0f};
  wide.action_high = {1.7f, 1.0f};
  expect_has(refusal(cfg, wide), "trained on actions in [-1..1, -1..1], this env's are in [-1.7..1.7, -1..1]");
  EXPECT_EQ(refusal(cfg, point_env(10)), "(loaded)");

  // The same file as version 2 wrote it: without the scales block, which sits after the flags field.
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const size_t header = 8 + 4 + 8 + (8 + 6) + 3 * 4 + (8 + 2 * 4) + 4 * 4 + (8 + 9) + 4;  // "aacher", {8, 8}, "PointTest"
  const size_t scales = 4 * 4 + 2 * (8 + 2 * 4);
  float max_u = 0;
  std::memcpy(&max_u, bytes.data() + header, 4);
  ASSERT_EQ(max_u, 1.5f) << "the scales block is not where this test expects it";
  std::string v2 = bytes.substr(0, header) + bytes.substr(header + scales, bytes.size() - 8 - header - scales);
  const uint32_t two = 2;
  const uint64_t size = v2.size() + 8;
  std::memcpy(v2.data() + 8, &two, 4);
  std::memcpy(v2.data() + 12, &size, 8);
  const uint64_t sum = aacher::fnv1a64(v2.data(), v2.size());
  v2.append(reinterpret_cast<const char *>(&sum), 8);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << v2;
  LearnerConfig other = cfg;
  other.max_u = 1.7f;  // unchecked: the file does not say
  Learner b("aacher", other, point_env(10), &reward.table, 3);
  b.load(path);
  EXPECT_EQ(b.actor_params(), a.actor_params());
  EXPECT_EQ(b.obs_stats().sumsq, a.obs_stats().sumsq);
  std::filesystem::remove(path);
}

TEST(Checkpoint, RefusesOtherAgentsShapesAndDamagedFiles) {
  point_task::Reward reward;
  const std::string path = temp_path("refuse.ckpt");
  LearnerConfig cfg = small_config(2, 2);
  Learner a("aacher", cfg, point_env(10), &reward.table, 1);
  store(a, random_episodes(3, 10, 2, false));
  a.train(2);
  a.save(path, true);

  auto expect_refusal = [&](Learner &L, const std::string &file, const std::string &needle) {
    const AlignedFloats before = L.critic_params();
    const uint64_t updates = L.updates();
    try {
      L.load(file);
      ADD_FAILURE() << "load accepted " << file << " (expected: " << needle << ")";
    } catch (const std::runtime_error &e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_EQ(L.critic_params(), before);  // unchanged
    EXPECT_EQ(L.updates(), updates);
  };
  {
    Learner other("ddpg_her", cfg, point_env(10), &reward.table, 1);
    expect_refusal(other, path, "written by agent 'aacher', this agent is 'ddpg_her'");
  }
  {
    Learner other("aacher", small_config(2, 3), point_env(10), &reward.table, 1);
    expect_refusal(other, path, "ensemble size A2C2, this agent is A2C3");
  }
  {
    LearnerConfig c2 = cfg;
    c2.hidden = {8, 9};
    Learner other("aacher", c2, point_env(10), &reward.table, 1);
    expect_refusal(other, path, "network shape");
  }
  {
    EnvShape e = point_env(10);
    e.obs_dim = 3;
    Learner other("aacher", cfg, e, &reward.table, 1);
    expect_refusal(other, path, "env shape obs 2 goal 2 action 2, this agent has obs 3");
  }
  {
    EnvShape e = point_env(10);
    e.env_id = "FetchPush";
    Learner other("aacher", cfg, e, &reward.table, 1);
    expect_refusal(other, path, "trained on env 'PointTest'");
  }
  Learner b("aacher", cfg, point_env(10), &reward.table, 7);
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto write = [](const std::string &p, const std::string &content) {
    std::ofstream(p, std::ios::binary | std::ios::trunc) << content;
  };
  const std::string bad = temp_path("bad.ckpt");
  write(bad, bytes.substr(0, bytes.size() / 2));
  expect_refusal(b, bad, "truncated");
  write(bad, bytes.substr(0, 10));
  expect_refusal(b, bad, "truncated");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;
  write(bad, flipped);
  expect_refusal(b, bad, "corrupted (checksum mismatch)");
  write(bad, "not a checkpoint at all");
  expect_refusal(b, bad, "bad magic");
  expect_refusal(b, temp_path("missing.ckpt"), "cannot read");
  b.load(path);  // the good file still loads
  EXPECT_EQ(b.critic_params(), a.critic_params());
  std::filesystem::remove(path);
  std::filesystem::remove(bad);
}

