// The AuboReach task reward (DESIGN.md section 4), shared by the Simbody env and the hardware bridge so a policy
// meets the same reward on both, and by step() and the detached compute_reward so the two agree bit for bit.
#pragma once

#include <cmath>
#include <cstdint>

#include <aacher/plugin.hpp>

namespace aacher::aubo_reach {

inline constexpr int kGoalDim = 4;  // the driven joints: shoulder, upperArm, foreArm, wrist1

struct Reward {
  bool sparse = false;     // -(d > threshold) instead of -d
  double threshold = 0.1;  // rad; success when d < threshold
  static float distance(const float *a, const float *d) {
    double s = 0;
    for (int j = 0; j < kGoalDim; ++j) {
      const double e = static_cast<double>(a[j]) - static_cast<double>(d[j]);
      s += e * e;
    }
    return static_cast<float>(std::sqrt(s));
  }
  float reward(const float *a, const float *d) const {
    const float dist = distance(a, d);
    return sparse ? -static_cast<float>(dist > threshold) : -dist;
  }
  float success(const float *a, const float *d) const { return distance(a, d) < threshold ? 1.0f : 0.0f; }
};

class GoalReward : public aacher::sdk::GoalReward {
 public:
  explicit GoalReward(Reward r) : r_(r) {}
  uint32_t goal_dim() const override { return kGoalDim; }
  void compute_reward(uint32_t n, const float *a, const float *d, float *out) const override {
    for (uint32_t k = 0; k < n; ++k) out[k] = r_.reward(a + k * kGoalDim, d + k * kGoalDim);
  }
  void is_success(uint32_t n, const float *a, const float *d, float *out) const override {
    for (uint32_t k = 0; k < n; ++k) out[k] = r_.success(a + k * kGoalDim, d + k * kGoalDim);
  }

 private:
  Reward r_;
};

}  // namespace aacher::aubo_reach
