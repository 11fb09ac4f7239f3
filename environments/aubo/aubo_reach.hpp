// The AuboReach task (docs/design.md, "AuboReach") as far as the Simbody env and the hardware bridge must agree on
// it, so a policy meets the same task on both: the action-to-target step, the joint range, the fixed goal, the task
// settings, the spaces, the observation, the reward (also shared by step() and the detached compute_reward, so the
// two agree bit for bit) and the seeded draw of starts and goals. The driven joints are aubo::kDriven/Joints.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <aacher/plugin.hpp>

#include "joints.hpp"

namespace aacher::aubo_reach {

inline constexpr double kStepScale = 0.05;  // rad of joint-target change per unit of action
inline constexpr double kFixedGoal[aubo::kDriven] = {-0.503, 0.605, -1.676, 1.391};  // AuboReachFixed (paper IV-C)
inline const char *const kRewardTypes[] = {"dense", "sparse"};

// The task's joint range, rad (the authors' env): the Simbody env's limits within the URDF's, the bridge's default
// lower/upper.
inline constexpr double kRange = 1.7;
inline constexpr double kLower[aubo::kDriven] = {-kRange, -kRange, -kRange, -kRange};
inline constexpr double kUpper[aubo::kDriven] = {kRange, kRange, kRange, kRange};

// One step's joint-target change for action value a: kStepScale a, a clipped to [-max_u, max_u], 0 if not finite.
inline double target_change(float a, double max_u) {
  return kStepScale * (std::isfinite(a) ? std::clamp<double>(a, -max_u, max_u) : 0.0);
}

// A list setting of one value per driven joint (goal, home, lower, ...), else std::invalid_argument naming it.
inline aubo::Joints joints_setting(const aacher::sdk::Settings &s, const char *key) {
  const std::vector<double> v = s.get_list(key);
  if (v.size() != aubo::kDriven)
    throw std::invalid_argument(std::string("setting '") + key + "' needs " + std::to_string(aubo::kDriven) +
                                " values, got " + std::to_string(v.size()));
  aubo::Joints q{};
  for (int j = 0; j < aubo::kDriven; ++j) q[j] = v[j];
  return q;
}

// The task settings both plugins offer, with the same defaults and ranges (one entry list of an aacher_param array).
#define AUBO_REACH_TASK_PARAMS                                                                                          \
  aacher::sdk::param_float("max_u", 1.7, 1e-3, 100.0, "action bound: |a| <= max_u, target change 0.05 a rad"),        \
      aacher::sdk::param_string("reward_type", "dense", aacher::aubo_reach::kRewardTypes, 2,                            \
                                "dense: -||q - g||; sparse: -(||q - g|| > thr)"),                                       \
      aacher::sdk::param_float("distance_threshold", 0.1, 1e-6, 10.0, "success when ||q - g|| < this, rad")

// The reward: dense -||q - g||, sparse -(||q - g|| > threshold), success ||q - g|| < threshold (rad).
inline aacher::sdk::DistanceReward make_reward(const aacher::sdk::Settings &s) {
  const bool dense = s.get_string("reward_type") == "dense";
  return aacher::sdk::DistanceReward(aubo::kDriven, dense, s.get_float("distance_threshold"));
}

// The spaces: observation [q, q - g] (8), achieved goal q, desired goal g (4 each), action 4-D in [-max_u, max_u].
class Spaces : public aacher::sdk::GoalSpaces {
 public:
  Spaces(double max_u, uint32_t max_steps)
      : GoalSpaces(2 * aubo::kDriven, aubo::kDriven, aubo::kDriven, static_cast<float>(max_u), max_steps) {}
};

inline void require_buffers(float *const *obs, const char *where) {
  if (!obs || !obs[0] || !obs[1] || !obs[2]) throw std::invalid_argument(std::string(where) + ": NULL observation buffer");
}

// The observation buffers for joints q and goal g (obs: observation, achieved goal, desired goal).
inline void write_observation(const aubo::Joints &q, const aubo::Joints &g, float *const *obs) {
  for (int j = 0; j < aubo::kDriven; ++j) {
    obs[0][j] = static_cast<float>(q[j]);
    obs[0][aubo::kDriven + j] = static_cast<float>(q[j] - g[j]);
    obs[1][j] = static_cast<float>(q[j]);
    obs[2][j] = static_cast<float>(g[j]);
  }
}

// A step's reward and success from the observation just written; never terminated (the task has no terminal state).
inline void score(const aacher::sdk::DistanceReward &reward, float *const *obs, aacher_step_result &r) {
  r.reward = reward.reward(obs[1], obs[2]);
  r.success = reward.success(obs[1], obs[2]) ? 1 : 0;
  r.terminated = 0;
}

// The registry of an AuboReach plugin: AuboReach (random goals) and AuboReachFixed (the fixed goal), each an Env
// made from its settings and whether the goal is fixed. docs: the two descriptions, in that order.
template <class Env, size_t R, size_t F>
aacher::sdk::Registry registry_of(uint32_t flags, const char *const (&docs)[2], const aacher_param (&reach)[R],
                                  const aacher_param (&fixed)[F]) {
  aacher::sdk::Registry reg;
  aacher_descriptor d{};
  d.version = "1.0.0";
  d.flags = flags;
  d.id = "AuboReach";
  d.description = docs[0];
  d.params = reach;
  d.param_count = R;
  reg.add_env(d, [](const aacher_host *, const aacher::sdk::Settings &s) { return std::make_unique<Env>(s, false); });
  d.id = "AuboReachFixed";
  d.description = docs[1];
  d.params = fixed;
  d.param_count = F;
  reg.add_env(d, [](const aacher_host *, const aacher::sdk::Settings &s) { return std::make_unique<Env>(s, true); });
  return reg;
}

// SplitMix64 seeding a xoshiro256** stream: portable, so a seed gives the same episode on every platform (a
// standard library's distributions are not). Both plugins draw with it: the same seed gives the same goals.
class Rng {
 public:
  void seed(uint64_t s) {
    for (auto &w : s_) {
      s += 0x9E3779B97F4A7C15ull;
      uint64_t z = s;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      w = z ^ (z >> 31);
    }
  }
  double uniform(double lo, double hi) {  // [lo, hi)
    const uint64_t r = next();
    return lo + (hi - lo) * static_cast<double>(r >> 11) * 0x1.0p-53;
  }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t next() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  uint64_t s_[4] = {1, 2, 3, 4};
};

// Uniform in [lo, hi) per joint, drawn again while collides(q) (uniform over the free part of the box).
template <class Collides>
aubo::Joints sample_free(Rng &rng, const aubo::Joints &lo, const aubo::Joints &hi, Collides collides) {
  for (int tries = 0; tries < 10000; ++tries) {
    aubo::Joints q{};
    for (int j = 0; j < aubo::kDriven; ++j) q[j] = rng.uniform(lo[j], hi[j]);
    if (!collides(q)) return q;
  }
  throw std::runtime_error("no collision-free configuration found in 10000 draws");
}

}  // namespace aacher::aubo_reach
