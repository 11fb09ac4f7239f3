// Test helper: loads bullet_fetch.so (or another env plugin, e.g. mujoco_fetch.so) with dlopen + its entry symbol
// (no host involved) and drives one env.
#pragma once

#include <dlfcn.h>

#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "aacher/aacher.h"

#ifndef BULLET_FETCH_PLUGIN
#error "BULLET_FETCH_PLUGIN must name the plugin file"
#endif

namespace fetch_test {

inline void host_log(const aacher_host *, aacher_log_level, const char *, const char *) {}
inline const void *host_ext(const aacher_host *, const char *) { return nullptr; }
inline const aacher_host &host() {
  static const aacher_host h{
      {AACHER_ABI_MAJOR, AACHER_ABI_MINOR, AACHER_ABI_PATCH}, "fetch-tests", nullptr, host_log, host_ext};
  return h;
}

// A plugin library's factory, each library loaded once per test program.
inline const aacher_factory &factory(const std::string &plugin = BULLET_FETCH_PLUGIN) {
  static std::mutex lock;
  static std::map<std::string, const aacher_factory *> loaded;
  const std::lock_guard<std::mutex> guard(lock);
  const aacher_factory *&fac = loaded[plugin];
  if (!fac) {
    void *lib = dlopen(plugin.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!lib) throw std::runtime_error(std::string("dlopen: ") + dlerror());
    auto *entry = static_cast<const aacher_entry *>(dlsym(lib, AACHER_ENTRY_SYMBOL));
    if (!entry || entry->abi.major != AACHER_ABI_MAJOR) throw std::runtime_error("bad entry symbol");
    if (!entry->init(&host())) throw std::runtime_error("init failed");
    fac = entry->get_factory(AACHER_FACTORY_ID);
    if (!fac) throw std::runtime_error("no factory");
  }
  return *fac;
}

inline const aacher_descriptor *descriptor(const std::string &id, const std::string &plugin = BULLET_FETCH_PLUGIN) {
  const aacher_factory &f = factory(plugin);
  for (uint32_t i = 0; i < f.count(&f); ++i)
    if (id == f.get_descriptor(&f, i)->id) return f.get_descriptor(&f, i);
  return nullptr;
}

// One env instance with its observation buffers. `overrides` maps string/float/bool setting keys to values.
class Env {
 public:
  explicit Env(const std::string &id, const std::map<std::string, std::string> &overrides = {},
               const std::string &plugin = BULLET_FETCH_PLUGIN) {
    const aacher_descriptor *d = descriptor(id, plugin);
    if (!d) throw std::runtime_error("no descriptor " + id);
    std::vector<aacher_setting> items;
    for (uint32_t k = 0; k < d->param_count; ++k) {
      aacher_setting s{d->params[k].key, d->params[k].default_value};
      auto it = overrides.find(s.key);
      if (it != overrides.end()) {
        if (s.value.type == AACHER_PARAM_STRING)
          s.value.s = it->second.c_str();
        else if (s.value.type == AACHER_PARAM_FLOAT)
          s.value.f = std::stod(it->second);
        else if (s.value.type == AACHER_PARAM_BOOL)
          s.value.b = it->second == "true";
        else
          throw std::runtime_error("Env: setting '" + it->first + "' has a type this helper does not set");
      }
      items.push_back(s);
    }
    const aacher_settings settings{static_cast<uint32_t>(items.size()), items.data()};
    char err[512] = "";
    const aacher_factory &f = factory(plugin);
    env_ = static_cast<aacher_env *>(f.create(&f, &host(), id.c_str(), &settings, err, sizeof err));
    if (!env_) throw std::runtime_error(std::string("create ") + id + ": " + err);
    const aacher_env_spec *sp = env_->spec(env_);
    for (uint32_t k = 0; k < sp->observation_count; ++k) {
      int64_t n = 1;
      for (uint32_t r = 0; r < sp->observations[k].rank; ++r) n *= sp->observations[k].shape[r];
      bufs_.emplace_back(static_cast<size_t>(n));
    }
    for (auto &b : bufs_) ptrs_.push_back(b.data());
  }
  ~Env() {
    if (env_) env_->destroy(env_);
  }
  Env(const Env &) = delete;
  Env &operator=(const Env &) = delete;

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
  aacher_env *env_ = nullptr;
  std::vector<std::vector<float>> bufs_;
  std::vector<float *> ptrs_;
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
