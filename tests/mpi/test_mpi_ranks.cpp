// Runs under `mpirun -np 2` (see CMakeLists.txt): the collective of libaacher_mpi.so itself, and the learning
// core on top of it (gradient sums, grad_reduce: mean, normaliser sums, identical parameters after steps).
// Every rank runs every test in the same order; a failure on any rank fails the mpirun.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "aacher/learning/learner.hpp"
#include "aacher/learning/normaliser.hpp"
#include "aacher_mpi.h"

extern "C" const aacher_mpi_api aacher_mpi_api_v1;

namespace {

const aacher_collective *g_coll = nullptr;

const aacher_collective &coll() { return *g_coll; }

// Rank 0's copy of `v` broadcast, compared with this rank's, bit for bit.
template <class V>
bool same_on_all_ranks(const V &v) {
  using T = typename V::value_type;
  V root = v;
  EXPECT_EQ(coll().broadcast(&coll(), root.data(), root.size() * sizeof(T)), AACHER_OK);
  double differs = std::memcmp(root.data(), v.data(), v.size() * sizeof(T)) == 0 ? 0.0 : 1.0;
  EXPECT_EQ(coll().allreduce_sum_f64(&coll(), &differs, 1), AACHER_OK);
  return differs == 0.0;
}

TEST(MpiCollective, RankAndSize) {
  ASSERT_EQ(coll().size, 2u) << "run this test with mpirun -np 2";
  EXPECT_LT(coll().rank, coll().size);
}

TEST(MpiCollective, AllreduceSumsFloatsAndDoubles) {
  const uint32_t r = coll().rank;
  std::vector<float> f(1001);
  std::vector<double> d(777);
  for (size_t i = 0; i < f.size(); ++i) f[i] = float(i) * 0.25f + float(r + 1);  // exact in float
  for (size_t i = 0; i < d.size(); ++i) d[i] = double(i) * (r == 0 ? 1.5 : -0.5) + 1e9 * r;
  ASSERT_EQ(coll().allreduce_sum_f32(&coll(), f.data(), f.size()), AACHER_OK);
  ASSERT_EQ(coll().allreduce_sum_f64(&coll(), d.data(), d.size()), AACHER_OK);
  for (size_t i = 0; i < f.size(); ++i) ASSERT_EQ(f[i], float(i) * 0.5f + 3.0f) << i;
  for (size_t i = 0; i < d.size(); ++i) ASSERT_EQ(d[i], double(i) * 1.0 + 1e9) << i;
}

TEST(MpiCollective, BroadcastCopiesRankZerosBytes) {
  std::vector<unsigned char> b(1000003, static_cast<unsigned char>(coll().rank + 7));
  ASSERT_EQ(coll().broadcast(&coll(), b.data(), b.size()), AACHER_OK);
  for (size_t i = 0; i < b.size(); ++i) ASSERT_EQ(b[i], 7) << i;
}

TEST(MpiCollective, RefusesBadArguments) {
  EXPECT_EQ(coll().allreduce_sum_f32(&coll(), nullptr, 0), AACHER_OK);  // nothing to do
  EXPECT_EQ(coll().allreduce_sum_f32(&coll(), nullptr, 3), AACHER_INVALID_ARGUMENT);
  EXPECT_EQ(coll().broadcast(&coll(), nullptr, 3), AACHER_INVALID_ARGUMENT);
  aacher_collective other = coll();
  float x = 1;
  EXPECT_EQ(coll().allreduce_sum_f32(&other, &x, 1), AACHER_ERROR);  // not the library's table
}

// ----- the learning core over the collective -----

const aacher_goal_reward *reward() {
  static aacher_goal_reward r = [] {
    aacher_goal_reward g{};
    g.goal_dim = 2;
    g.compute_reward = [](const aacher_goal_reward *, uint32_t n, const float *a, const float *d, float *out) {
      for (uint32_t k = 0; k < n; ++k) {
        const float dx = a[2 * k] - d[2 * k], dy = a[2 * k + 1] - d[2 * k + 1];
        out[k] = dx * dx + dy * dy < 0.01f ? 0.0f : -1.0f;
      }
      return AACHER_OK;
    };
    return g;
  }();
  return &r;
}

aacher::learning::EnvShape shape() {
  aacher::learning::EnvShape e;
  e.obs_dim = 3;
  e.goal_dim = 2;
  e.action_dim = 2;
  e.max_episode_steps = 10;
  e.action_low = {-1, -1};
  e.action_high = {1, 1};
  e.env_id = "MpiTest";
  return e;
}

aacher::learning::LearnerConfig config(bool mean) {
  aacher::learning::LearnerConfig c;
  c.actors = 2;
  c.critics = 3;
  c.hidden = {16, 16};
  c.batch_size = 32;
  c.buffer_size = 1000;
  c.grad_mean = mean;
  return c;
}

// The batch rank `r` trains on, the same wherever it is built.
aacher::learning::Batch batch_of(uint32_t r) {
  aacher::learning::Batch b;
  const aacher::learning::EnvShape e = shape();
  b.resize(32, e.obs_dim, e.goal_dim, e.action_dim);
  std::mt19937 rng(1234 + r);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  for (auto *v : {&b.o, &b.o2, &b.ag, &b.ag2, &b.g, &b.u})
    for (float &x : *v) x = U(rng);
  for (float &x : b.r) x = U(rng) < 0 ? -1.0f : 0.0f;
  return b;
}

void check_gradient_reduce(bool mean) {
  using aacher::learning::Learner;
  const uint32_t r = coll().rank;
  // Different seeds: the ranks agree only because setup broadcasts rank 0's networks.
  Learner on_ranks("ddpg_her", config(mean), shape(), reward(), 100 + r, g_coll);
  Learner alone("ddpg_her", config(mean), shape(), reward(), 100, nullptr);  // rank 0's seed, no collective
  ASSERT_TRUE(std::equal(on_ranks.actor_params().begin(), on_ranks.actor_params().end(), alone.actor_params().begin()));
  ASSERT_TRUE(std::equal(on_ranks.critic_params().begin(), on_ranks.critic_params().end(), alone.critic_params().begin()));

  // Each rank's gradient computed separately, on one process.
  alone.compute_gradients(batch_of(0));
  const auto a0 = alone.actor_grad(), c0 = alone.critic_grad();
  alone.compute_gradients(batch_of(1));
  const auto a1 = alone.actor_grad(), c1 = alone.critic_grad();

  on_ranks.train_batch(batch_of(r));  // all-reduces, then the Adam step
  const float s = mean ? 0.5f : 1.0f;
  for (size_t i = 0; i < a0.size(); ++i) ASSERT_EQ(on_ranks.actor_grad()[i], (a0[i] + a1[i]) * s) << "actor " << i;
  for (size_t i = 0; i < c0.size(); ++i) ASSERT_EQ(on_ranks.critic_grad()[i], (c0[i] + c1[i]) * s) << "critic " << i;

  // More steps: every rank keeps bit-identical networks and optimiser moments.
  for (int k = 0; k < 5; ++k) on_ranks.train_batch(batch_of(10 * k + r));
  EXPECT_TRUE(same_on_all_ranks(on_ranks.actor_params()));
  EXPECT_TRUE(same_on_all_ranks(on_ranks.critic_params()));
  EXPECT_FALSE(same_on_all_ranks(std::vector<float>{float(r)})) << "the comparison itself must be able to fail";
}

TEST(MpiLearner, GradientSumEqualsSumOfPerRankGradients) { check_gradient_reduce(false); }
TEST(MpiLearner, GradReduceMeanHalvesTheSum) { check_gradient_reduce(true); }

TEST(MpiLearner, NormaliserEqualsOneOverBothRanksData) {
  const uint32_t r = coll().rank;
  auto data_of = [](uint32_t rank) {  // rank 1 has more rows and another distribution
    std::mt19937 rng(77 + rank);
    std::normal_distribution<float> N(rank == 0 ? 1.0f : -2.0f, rank == 0 ? 0.5f : 3.0f);
    std::vector<float> x(size_t(rank == 0 ? 50 : 130) * 3);
    for (float &v : x) v = N(rng);
    return x;
  };
  aacher::learning::Normaliser on_ranks(3, 0.01, 5.0), both(3, 0.01, 5.0);
  const std::vector<float> mine = data_of(r), d0 = data_of(0), d1 = data_of(1);
  on_ranks.add(mine.data(), uint32_t(mine.size() / 3));
  on_ranks.recompute(g_coll);
  both.add(d0.data(), uint32_t(d0.size() / 3));
  both.add(d1.data(), uint32_t(d1.size() / 3));
  both.recompute(nullptr);
  EXPECT_EQ(on_ranks.count, 180.0);
  EXPECT_EQ(on_ranks.count, both.count);
  for (uint32_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(on_ranks.sum[k], both.sum[k], 1e-9 * (1 + std::abs(both.sum[k])));
    EXPECT_NEAR(on_ranks.sumsq[k], both.sumsq[k], 1e-9 * both.sumsq[k]);
    EXPECT_NEAR(on_ranks.mean()[k], both.mean()[k], 1e-6);
    EXPECT_NEAR(on_ranks.std()[k], both.std()[k], 1e-6);
  }
  EXPECT_TRUE(same_on_all_ranks(on_ranks.mean()));
  EXPECT_TRUE(same_on_all_ranks(on_ranks.std()));
}

}  // namespace

int main(int argc, char **argv) {
  ::testing::InitGoogleTest(&argc, argv);
  char error[512] = {0};
  if (!aacher_mpi_api_v1.init(error, sizeof error)) {
    std::fprintf(stderr, "MPI init failed: %s\n", error);
    return 1;
  }
  g_coll = aacher_mpi_api_v1.collective();
  if (g_coll->rank != 0 && !std::getenv("MPI_TEST_VERBOSE")) {  // one report is enough; a failure still fails the job
    auto &listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int rc = RUN_ALL_TESTS();
  // Every rank's verdict decides: a failure on rank 1 must not hide behind rank 0's pass.
  double failed = rc == 0 ? 0.0 : 1.0;
  g_coll->allreduce_sum_f64(g_coll, &failed, 1);
  if (g_coll->rank == 0 && failed > 0) std::fprintf(stderr, "%g rank(s) failed\n", failed);
  aacher_mpi_api_v1.finalize();
  return failed > 0 ? 1 : 0;
}
