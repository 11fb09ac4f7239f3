// aacher._aacher.Env: one env instance behind the host's plugin loading, goal layout and reward function.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "convert.hpp"
#include "run/rollout.hpp"
#include "run/session.hpp"

namespace aacher::host::binding {

struct RewardDeleter {
  void operator()(aacher_goal_reward *r) const {
    if (r) r->destroy(r);
  }
};
using SharedReward = std::shared_ptr<aacher_goal_reward>;

class Env {
 public:
  Env(const std::string &id, const py::object &plugin, const py::dict &settings) : host_(plugin_host()) {
    resolved_ = resolve("aacher.make", "env", AACHER_KIND_ENV, id, plugin, settings, *host_);
    env_ = static_cast<aacher_env *>(create(resolved_, "env", *host_));
    try {
      layout_ = goal_layout(*env_, id);
      reward_ = SharedReward(make_reward(*env_, layout_, id), RewardDeleter{});
    } catch (...) {
      env_->destroy(env_);
      throw;
    }
    const aacher_env_spec *spec = env_->spec(env_);
    for (uint32_t k = 0; k < spec->observation_count; ++k) {
      const aacher_tensor_spec &t = spec->observations[k];
      names_.push_back(t.name && *t.name ? t.name : "tensor_" + std::to_string(k));
      shapes_.push_back(shape_of(t));
    }
  }
  ~Env() { close(); }

  // A hardware env's destroy stops its arm, which takes up to its stop deadline: without the GIL, so other Python
  // threads run meanwhile.
  void close() {
    std::unique_ptr<py::gil_scoped_release> nogil;
    if (PyGILState_Check()) nogil = std::make_unique<py::gil_scoped_release>();
    std::lock_guard<std::mutex> lock(mutex_);
    if (env_) env_->destroy(env_);
    env_ = nullptr;
  }

  py::dict reset(const py::object &seed) {
    uint64_t s = AACHER_SEED_NONE;
    if (!seed.is_none()) {
      s = seed_of(seed);
    } else if (!seeded_) {  // Gymnasium: the first reset without a seed draws one from entropy
      std::random_device rd;
      s = ((uint64_t(rd()) << 32) | rd()) % AACHER_SEED_NONE;
    }
    std::vector<py::array_t<float>> obs;
    std::vector<float *> ptrs;
    new_observation(obs, ptrs);
    std::string error;
    {
      py::gil_scoped_release nogil;
      std::lock_guard<std::mutex> lock(mutex_);
      if (!env_) error = "the env is closed";
      else if (env_->reset(env_, s, ptrs.data()) != AACHER_OK) error = message("reset");
    }
    if (!error.empty()) throw std::runtime_error("env '" + resolved_.id + "': " + error);
    seeded_ = started_ = true;
    return observation_dict(obs);
  }

  py::tuple step(const py::handle &action_in) {
    FloatArray action = FloatArray::ensure(action_in);
    if (!action) throw py::value_error("env '" + resolved_.id + "': step(): the action must be an array of numbers");
    if (action.ndim() != 1 || action.shape(0) != layout_.action_dim)
      throw py::value_error("env '" + resolved_.id + "': step(): the action must have shape (" +
                            std::to_string(layout_.action_dim) + ",), got " + shape_text(action));
    for (py::ssize_t k = 0; k < action.shape(0); ++k)
      if (!std::isfinite(action.data()[k]))
        throw py::value_error("env '" + resolved_.id + "': step(): action element " + std::to_string(k) +
                              " is not finite");
    if (!started_) throw std::runtime_error("env '" + resolved_.id + "': step() before reset(): call reset() first");
    std::vector<py::array_t<float>> obs;
    std::vector<float *> ptrs;
    new_observation(obs, ptrs);
    aacher_step_result r{};
    std::string error, info;
    {
      py::gil_scoped_release nogil;
      std::lock_guard<std::mutex> lock(mutex_);
      if (!env_) error = "the env is closed";
      else if (env_->step(env_, action.data(), ptrs.data(), &r) != AACHER_OK) error = message("step");
      else if (r.info) info = r.info;
    }
    if (!error.empty()) throw std::runtime_error("env '" + resolved_.id + "': " + error);
    return py::make_tuple(observation_dict(obs), r.reward, r.terminated != 0, r.truncated != 0, r.success != 0,
                          info.empty() ? py::object(py::none()) : py::object(py::str(info)));
  }

  // The reward function on n goal pairs; thread-safe by the ABI, so no instance lock.
  py::array_t<float> compute_reward(const py::handle &achieved_in, const py::handle &desired_in) const {
    const FloatArray achieved = matrix(achieved_in, layout_.goal_dim, "compute_reward(): achieved_goal");
    const FloatArray desired = matrix(desired_in, layout_.goal_dim, "compute_reward(): desired_goal");
    const uint32_t n = rows_of(achieved, "achieved goals", desired, "desired goals", "compute_reward()");
    py::array_t<float> reward(n);
    float *out = reward.mutable_data();
    aacher_status st = AACHER_OK;
    {
      py::gil_scoped_release nogil;
      if (n > 0) st = reward_->compute_reward(reward_.get(), n, achieved.data(), desired.data(), out);
    }
    if (st != AACHER_OK)
      throw std::runtime_error("env '" + resolved_.id + "': compute_reward() failed with status " + std::to_string(st));
    return reward;
  }

  const ResolvedPlugin &resolved() const { return resolved_; }
  const GoalLayout &layout() const { return layout_; }
  const SharedReward &reward() const { return reward_; }
  const std::shared_ptr<PluginHost> &host() const { return host_; }

  // {name: (shape, low, high)} of the observation tensors, in spec order; low/high None when unbounded.
  py::dict observation_spec() const {
    py::dict out;
    std::lock_guard<std::mutex> lock(mutex_);
    if (!env_) throw std::runtime_error("env '" + resolved_.id + "': the env is closed");
    const aacher_env_spec *spec = env_->spec(env_);
    for (uint32_t k = 0; k < spec->observation_count; ++k)
      out[py::str(names_[k])] = bounds(spec->observations[k], layout_.tensor_numel[k]);
    return out;
  }
  py::tuple action_spec() const {
    py::array_t<float> low(layout_.action_dim, layout_.action_low.data());
    py::array_t<float> high(layout_.action_dim, layout_.action_high.data());
    return py::make_tuple(py::make_tuple(layout_.action_dim), low, high);
  }
  py::tuple goal_keys() const {
    return py::make_tuple(names_[layout_.observation_index], names_[layout_.achieved_goal_index],
                          names_[layout_.desired_goal_index]);
  }

 private:
  uint64_t seed_of(const py::object &seed) const {
    if (!py::isinstance<py::int_>(seed) || py::isinstance<py::bool_>(seed))
      throw py::type_error("env '" + resolved_.id + "': reset(): seed must be an int or None, got " +
                           py::str(py::type::of(seed).attr("__name__")).cast<std::string>());
    const py::int_ max(AACHER_SEED_NONE - 1);
    if (seed < py::int_(0) || seed > max)
      throw py::value_error("env '" + resolved_.id + "': reset(): seed must be in [0, " +
                            std::to_string(AACHER_SEED_NONE - 1) + "], got " + py::str(seed).cast<std::string>());
    return seed.cast<uint64_t>();
  }

  std::string message(const char *call) const {
    const char *e = env_->last_error(env_);
    return std::string(call) + "() failed: " + (e && *e ? e : "(no message)");
  }

  void new_observation(std::vector<py::array_t<float>> &obs, std::vector<float *> &ptrs) const {
    for (const auto &shape : shapes_) {
      obs.emplace_back(shape);
      ptrs.push_back(obs.back().mutable_data());
    }
  }

  py::dict observation_dict(const std::vector<py::array_t<float>> &obs) const {
    py::dict out;
    for (size_t k = 0; k < obs.size(); ++k) out[py::str(names_[k])] = obs[k];
    return out;
  }

  py::tuple bounds(const aacher_tensor_spec &t, uint32_t numel) const {
    const std::vector<py::ssize_t> shape = shape_of(t);
    auto array = [&](const float *v) -> py::object {
      if (!v) return py::none();
      py::array_t<float> a(shape);
      std::copy(v, v + numel, a.mutable_data());
      return a;
    };
    return py::make_tuple(py::tuple(py::cast(shape)), array(t.low), array(t.high));
  }

  std::shared_ptr<PluginHost> host_;
  ResolvedPlugin resolved_;
  aacher_env *env_ = nullptr;
  GoalLayout layout_;
  SharedReward reward_;
  std::vector<std::string> names_;
  std::vector<std::vector<py::ssize_t>> shapes_;
  mutable std::mutex mutex_;
  bool seeded_ = false, started_ = false;
};

}  // namespace aacher::host::binding
