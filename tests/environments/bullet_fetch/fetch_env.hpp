// One Fetch env instance of bullet_fetch.so (or another Fetch plugin, e.g. mujoco_fetch.so), loaded with the
// test support library, with its observation buffers and the named parts of the observation.
#pragma once

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "plugin_support.hpp"

#ifndef BULLET_FETCH_PLUGIN
#error "BULLET_FETCH_PLUGIN must name the plugin file"
#endif

namespace fetch_test {

// One env instance with its observation buffers, created with the schema's defaults and `overrides`.
class Env {
 public:
  explicit Env(const std::string &id, const test_support::Overrides &overrides = {},
               const std::string &plugin = BULLET_FETCH_PLUGIN)
      : instance_(test_support::library(plugin), id, overrides) {}

  aacher_env *raw() const { return env_; }
  const aacher_env_spec &spec() const { return *env_->spec(env_); }
  void reset(uint64_t seed) {
    if (env_->reset(env_, seed, ptrs_.data()) != AACHER_OK) throw std::runtime_error(env_->last_error(env_));
  }
  aacher_step_result step(const std::array<float, 4> &a) {
    aacher_step_result r{};
    if (env_->step(env_, a.data(), ptrs_.data(), &r) != AACHER_OK) throw std::runtime_error(env_->last_error(env_));
    return r;
  }
  const std::vector<float> &obs() const { return bufs_[0]; }
  const std::vector<float> &achieved() const { return bufs_[1]; }
  const std::vector<float> &desired() const { return bufs_[2]; }
  // Named parts of the observation (25-element layout; Reach uses grip and gripper only).
  std::array<float, 3> grip() const { return {bufs_[0][0], bufs_[0][1], bufs_[0][2]}; }
  std::array<float, 3> object() const { return {bufs_[0][3], bufs_[0][4], bufs_[0][5]}; }
  float goal_distance() const {
    double s = 0;
    for (int k = 0; k < 3; ++k) s += (double(bufs_[1][k]) - bufs_[2][k]) * (double(bufs_[1][k]) - bufs_[2][k]);
    return static_cast<float>(std::sqrt(s));
  }

 private:
  test_support::EnvInstance instance_;
  aacher_env *const env_ = instance_.env;
  const std::vector<std::vector<float>> &bufs_ = instance_.buffers;
  const std::vector<float *> &ptrs_ = instance_.pointers;
};

// An action that moves the grip site towards `target` (per-axis gain, clipped to [-1, 1]).
inline std::array<float, 4> towards(const std::array<float, 3> &from, const std::array<float, 3> &target, float gripper,
                                    float gain = 10.0f) {
  std::array<float, 4> a{};
  for (int k = 0; k < 3; ++k) a[k] = std::fmax(-1.0f, std::fmin(1.0f, gain * (target[k] - from[k])));
  a[3] = gripper;
  return a;
}

}  // namespace fetch_test
