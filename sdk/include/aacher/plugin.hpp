// Header-only C++17 helper for writing AACHER plugins as classes.
//
// Derive from aacher::sdk::Env (or GoalEnv) / Agent, list your descriptors in a Registry, and put
// AACHER_DEFINE_PLUGIN(your_registry_function) in one source file. Every exception thrown by your code is
// caught at the C boundary and becomes a status code plus last_error(): throw aacher::sdk::Error for a
// chosen status, std::invalid_argument for AACHER_INVALID_ARGUMENT; anything else gives AACHER_ERROR.
#ifndef AACHER_PLUGIN_HPP
#define AACHER_PLUGIN_HPP

#include <dlfcn.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "aacher/aacher.h"

namespace aacher::sdk {

// An exception carrying the status it should become at the boundary.
class Error : public std::runtime_error {
 public:
  Error(aacher_status status, const std::string &message) : std::runtime_error(message), status_(status) {}
  aacher_status status() const { return status_; }

 private:
  aacher_status status_;
};

// The host table given to init(); logging goes through it. Null before init.
inline const aacher_host *&host() {
  static const aacher_host *h = nullptr;
  return h;
}

inline void log(aacher_log_level level, const std::string &source, const std::string &message) {
  const aacher_host *h = host();
  if (h && h->log) h->log(h, level, source.c_str(), message.c_str());
}

// The file of the loaded library (or program) whose code or data holds `address`, symlinks resolved; "" when
// there is none. A plugin finds the data installed with it relative to this_library_file() below.
inline std::string library_file(const void *address) {
  Dl_info info{};
  if (!address || dladdr(address, &info) == 0 || !info.dli_fname) return "";
  std::string file = info.dli_fname;
  // dladdr gives the name the library was opened by, and argv[0] for the program: a relative one (or a bare name
  // found on PATH) no longer says where it is, so take the kernel's name of the mapping that holds the address.
  if (file.empty() || file[0] != '/') {
    file.clear();
    std::ifstream maps("/proc/self/maps");
    const auto a = reinterpret_cast<uintptr_t>(address);
    for (std::string line; file.empty() && std::getline(maps, line);) {
      unsigned long long lo = 0, hi = 0;
      const size_t slash = line.find('/');
      if (std::sscanf(line.c_str(), "%llx-%llx", &lo, &hi) == 2 && lo <= a && a < hi && slash != std::string::npos)
        file = line.substr(slash);
    }
  }
  std::error_code ec;
  const std::filesystem::path real = std::filesystem::canonical(file, ec);
  return ec ? std::string() : real.string();
}

namespace {
// The file of the library that calls it (a plugin's own .so): this function has internal linkage, so every
// library that includes this header holds its own copy and dladdr finds that library.
inline std::string this_library_file() { return library_file(reinterpret_cast<const void *>(&this_library_file)); }
}  // namespace

// Read-only view of the resolved settings passed to create().
class Settings {
 public:
  explicit Settings(const aacher_settings *s) : s_(s) {}
  bool has(const char *key) const { return find(key) != nullptr; }
  bool get_bool(const char *key) const { return need(key, AACHER_PARAM_BOOL).b != 0; }
  int64_t get_int(const char *key) const { return need(key, AACHER_PARAM_INT).i; }
  double get_float(const char *key) const { return need(key, AACHER_PARAM_FLOAT).f; }
  std::string get_string(const char *key) const { return need(key, AACHER_PARAM_STRING).s; }
  std::vector<double> get_list(const char *key) const {
    const aacher_value &v = need(key, AACHER_PARAM_FLOAT_LIST);
    return std::vector<double>(v.list, v.list + v.list_len);
  }

 private:
  const aacher_value *find(const char *key) const {
    if (!s_) return nullptr;
    for (uint32_t k = 0; k < s_->count; ++k)
      if (std::strcmp(s_->items[k].key, key) == 0) return &s_->items[k].value;
    return nullptr;
  }
  const aacher_value &need(const char *key, aacher_param_type type) const {
    const aacher_value *v = find(key);
    if (!v) throw Error(AACHER_INVALID_ARGUMENT, std::string("setting '") + key + "' was not given");
    if (v->type != type) throw Error(AACHER_INVALID_ARGUMENT, std::string("setting '") + key + "' has the wrong type");
    return *v;
  }
  const aacher_settings *s_;
};

// A goal env's detached reward function (see aacher_goal_reward). Must be thread-safe: const and stateless.
class GoalReward {
 public:
  virtual ~GoalReward() = default;
  virtual uint32_t goal_dim() const = 0;
  virtual void compute_reward(uint32_t n, const float *achieved, const float *desired, float *reward) const = 0;
  virtual void is_success(uint32_t n, const float *achieved, const float *desired, float *success) const = 0;
};

// The spec of a goal env with flat float32 tensors: "observation" (obs_dim), "achieved_goal" and "desired_goal"
// (goal_dim each), and an "action" of action_dim in [-bound, bound]. Not copyable: the spec points into it.
class GoalSpaces {
 public:
  GoalSpaces(int64_t obs_dim, int64_t goal_dim, int64_t action_dim, float bound, uint32_t max_episode_steps)
      : low_(static_cast<size_t>(action_dim), -bound), high_(static_cast<size_t>(action_dim), bound) {
    const char *names[3] = {"observation", "achieved_goal", "desired_goal"};
    const int64_t dims[3] = {obs_dim, goal_dim, goal_dim};
    for (int k = 0; k < 3; ++k) tensors_[k] = {names[k], AACHER_DTYPE_F32, 1, {dims[k], 0, 0, 0}, nullptr, nullptr};
    spec_.observation_count = 3;
    spec_.observations = tensors_;
    spec_.action = {"action", AACHER_DTYPE_F32, 1, {action_dim, 0, 0, 0}, low_.data(), high_.data()};
    spec_.max_episode_steps = max_episode_steps;
  }
  GoalSpaces(const GoalSpaces &) = delete;
  GoalSpaces &operator=(const GoalSpaces &) = delete;
  const aacher_env_spec &spec() const { return spec_; }

 private:
  aacher_tensor_spec tensors_[3];
  std::vector<float> low_, high_;
  aacher_env_spec spec_{};
};

// The goal-distance reward most goal tasks use: d = ||achieved - desired|| (Euclidean, summed in double); reward
// -d when dense, else -(d > threshold); success when d < threshold. Let step() score with the same object that
// make_reward() copies, and the two agree bit for bit.
class DistanceReward : public GoalReward {
 public:
  DistanceReward(uint32_t goal_dim, bool dense, double threshold)
      : goal_dim_(goal_dim), dense_(dense), threshold_(threshold) {}
  double distance(const float *a, const float *d) const {
    double s = 0;
    for (uint32_t k = 0; k < goal_dim_; ++k) s += (double(a[k]) - double(d[k])) * (double(a[k]) - double(d[k]));
    return std::sqrt(s);
  }
  float reward(const float *a, const float *d) const {
    const double dist = distance(a, d);
    return dense_ ? static_cast<float>(-dist) : (dist > threshold_ ? -1.0f : 0.0f);
  }
  bool success(const float *a, const float *d) const { return distance(a, d) < threshold_; }

  uint32_t goal_dim() const override { return goal_dim_; }
  void compute_reward(uint32_t n, const float *a, const float *d, float *out) const override {
    for (uint32_t k = 0; k < n; ++k) out[k] = reward(a + goal_dim_ * k, d + goal_dim_ * k);
  }
  void is_success(uint32_t n, const float *a, const float *d, float *out) const override {
    for (uint32_t k = 0; k < n; ++k) out[k] = success(a + goal_dim_ * k, d + goal_dim_ * k) ? 1.0f : 0.0f;
  }

 private:
  uint32_t goal_dim_;
  bool dense_;
  double threshold_;
};

class Env {
 public:
  virtual ~Env() = default;
  virtual const aacher_env_spec &spec() const = 0;
  virtual void reset(uint64_t seed, float *const *observations) = 0;
  virtual void step(const float *action, float *const *observations, aacher_step_result &result) = 0;
  // An env whose reset or step can block returns true here; the helper then offers AACHER_INTERRUPT_EXTENSION
  // and calls interrupt() from the host's thread while reset or step may run on another: make them return (throw)
  // soon, now and from then on. It must not block, and what it throws is dropped.
  virtual bool interruptible() const { return false; }
  virtual void interrupt() {}
  // Extensions other than the goal-env and interrupt ones.
  virtual const void *extension(const char * /*id*/) { return nullptr; }
};

// An env with the three HER keys. goal_indices() gives {observation, achieved_goal, desired_goal}.
class GoalEnv : public Env {
 public:
  struct Indices {
    uint32_t observation, achieved_goal, desired_goal;
  };
  virtual Indices goal_indices() const = 0;
  virtual std::unique_ptr<GoalReward> make_reward() const = 0;
};

class Agent {
 public:
  virtual ~Agent() = default;
  virtual void setup(const aacher_agent_setup &setup) = 0;
  virtual void act(uint32_t n, const float *obs, const float *goal, bool explore, float *action, float *q) = 0;
  virtual void store_episodes(uint32_t n, const aacher_episode *episodes) = 0;
  // An agent that masks the critic's bootstrap at terminal states returns true here and takes each episode's
  // terminal flag in store_terminal_episodes(); the helper then offers AACHER_TERMINAL_EPISODES_EXTENSION.
  virtual bool takes_terminal() const { return false; }
  virtual void store_terminal_episodes(uint32_t n, const aacher_episode *episodes, const int32_t *terminated) {
    (void)terminated;
    store_episodes(n, episodes);
  }
  // An agent that can act with a frozen copy of its exploring policy while it trains returns true here; the
  // helper then offers AACHER_POLICY_SNAPSHOT_EXTENSION: take_policy_snapshot() freezes the policy,
  // act_with_snapshot() acts with it (on another thread, while train() or update_targets() run).
  virtual bool has_policy_snapshot() const { return false; }
  virtual void take_policy_snapshot() {}
  virtual void act_with_snapshot(uint32_t, const float *, const float *, bool, float *) {}
  virtual void train(uint32_t batches) = 0;
  virtual void update_targets() = 0;
  virtual std::vector<std::pair<std::string, double>> metrics() = 0;
  virtual void save(const std::string &path, uint32_t flags) = 0;
  virtual void load(const std::string &path) = 0;
  virtual const void *extension(const char * /*id*/) { return nullptr; }
};

namespace detail {

inline void copy_error(char *buf, size_t len, const char *msg) {
  if (buf && len > 0) std::snprintf(buf, len, "%s", msg);
}

// Runs f, turning any exception into a status and a message.
template <class F>
aacher_status guard(std::string &error, F &&f) {
  try {
    f();
    error.clear();
    return AACHER_OK;
  } catch (const Error &e) {
    error = e.what();
    return e.status();
  } catch (const std::invalid_argument &e) {
    error = e.what();
    return AACHER_INVALID_ARGUMENT;
  } catch (const std::bad_alloc &) {
    error = "out of memory";
    return AACHER_OUT_OF_MEMORY;
  } catch (const std::exception &e) {
    error = e.what();
    return AACHER_ERROR;
  } catch (...) {
    error = "unknown exception";
    return AACHER_INTERNAL;
  }
}

// For calls whose result is not a status (spec, destroy, create_reward): a failure sets `error`, a success
// leaves it as it was, so a later last_error() still tells what the last failed call said.
template <class F>
bool guard_keep(std::string &error, F &&f) noexcept {
  try {
    std::string e;
    if (guard(e, std::forward<F>(f)) == AACHER_OK) return true;
    error = std::move(e);
  } catch (...) {  // assigning the message ran out of memory: the status still says it failed
  }
  return false;
}

struct RewardBox {
  aacher_goal_reward table{};
  std::unique_ptr<GoalReward> impl;
};

inline aacher_status reward_call(const aacher_goal_reward *self, bool success, uint32_t n, const float *a,
                                 const float *d, float *out) {
  if (!self || (n > 0 && (!a || !d || !out))) return AACHER_INVALID_ARGUMENT;
  const auto *box = static_cast<const RewardBox *>(self->reward_data);
  std::string ignored;  // the reward object has no last_error: a failure is a bug, reported by status
  return guard(ignored, [&] {
    if (success)
      box->impl->is_success(n, a, d, out);
    else
      box->impl->compute_reward(n, a, d, out);
  });
}

struct EnvBox {
  aacher_env table{};
  aacher_goal_env goal{};
  aacher_interrupt interrupt{};
  std::unique_ptr<Env> impl;
  std::string error;
};

inline EnvBox *env_box(const aacher_env *self) { return static_cast<EnvBox *>(self->env_data); }

inline aacher_goal_reward *env_create_reward(const aacher_env *self) {
  EnvBox *box = env_box(self);
  RewardBox *rb = nullptr;
  guard_keep(box->error, [&] {
    auto *ge = dynamic_cast<GoalEnv *>(box->impl.get());
    auto impl = ge->make_reward();
    auto r = std::make_unique<RewardBox>();
    r->table.reward_data = r.get();
    r->table.goal_dim = impl->goal_dim();
    r->table.compute_reward = [](const aacher_goal_reward *s, uint32_t n, const float *a, const float *d,
                                 float *o) { return reward_call(s, false, n, a, d, o); };
    r->table.is_success = [](const aacher_goal_reward *s, uint32_t n, const float *a, const float *d,
                             float *o) { return reward_call(s, true, n, a, d, o); };
    r->table.destroy = [](aacher_goal_reward *s) noexcept {
      std::string ignored;
      if (s) guard_keep(ignored, [&] { delete static_cast<RewardBox *>(s->reward_data); });
    };
    r->impl = std::move(impl);
    rb = r.release();
  });
  return rb ? &rb->table : nullptr;
}

// Every thunk below catches what the plugin's code throws: nothing but a status crosses the boundary.
inline aacher_env *wrap_env(std::unique_ptr<Env> impl, const aacher_descriptor *desc) {
  if (!impl) throw Error(AACHER_INTERNAL, "the env maker returned no instance (a null pointer)");
  auto box = std::make_unique<EnvBox>();
  aacher_env &t = box->table;
  t.descriptor = desc;
  t.env_data = box.get();
  t.destroy = [](aacher_env *self) noexcept {
    std::string ignored;  // the instance is gone: nobody is left to ask last_error()
    if (self) guard_keep(ignored, [&] { delete env_box(self); });
  };
  t.last_error = [](const aacher_env *self) noexcept { return self ? env_box(self)->error.c_str() : ""; };
  t.spec = [](const aacher_env *self) noexcept -> const aacher_env_spec * {
    EnvBox *b = env_box(self);
    const aacher_env_spec *s = nullptr;
    guard_keep(b->error, [&] { s = &b->impl->spec(); });
    return s;  // NULL after a throw: the host reports last_error()
  };
  t.reset = [](aacher_env *self, uint64_t seed, float *const *obs) {
    EnvBox *b = env_box(self);
    return guard(b->error, [&] { b->impl->reset(seed, obs); });
  };
  t.step = [](aacher_env *self, const float *action, float *const *obs, aacher_step_result *r) {
    EnvBox *b = env_box(self);
    return guard(b->error, [&] {
      if (!action || !obs || !r) throw Error(AACHER_INVALID_ARGUMENT, "step: NULL argument");
      *r = aacher_step_result{};
      b->impl->step(action, obs, *r);
    });
  };
  t.get_extension = [](const aacher_env *self, const char *id) -> const void * {
    EnvBox *b = env_box(self);
    if (!id) return nullptr;
    if (std::strcmp(id, AACHER_GOAL_ENV_EXTENSION) == 0)
      return dynamic_cast<GoalEnv *>(b->impl.get()) ? &b->goal : nullptr;
    if (std::strcmp(id, AACHER_INTERRUPT_EXTENSION) == 0) return b->impl->interruptible() ? &b->interrupt : nullptr;
    const void *ext = nullptr;
    guard_keep(b->error, [&] { ext = b->impl->extension(id); });
    return ext;
  };
  if (auto *ge = dynamic_cast<GoalEnv *>(impl.get())) {
    const GoalEnv::Indices ix = ge->goal_indices();
    box->goal.observation_index = ix.observation;
    box->goal.achieved_goal_index = ix.achieved_goal;
    box->goal.desired_goal_index = ix.desired_goal;
    box->goal.create_reward = env_create_reward;
  }
  // Runs beside another call of the instance: it leaves `error` to that call.
  box->interrupt.interrupt = [](aacher_env *self) noexcept {
    try {
      if (self) env_box(self)->impl->interrupt();
    } catch (...) {
    }
  };
  box->impl = std::move(impl);
  return &box.release()->table;
}

struct AgentBox {
  aacher_agent table{};
  aacher_terminal_episodes terminal{};
  aacher_policy_snapshot snapshot{};
  std::unique_ptr<Agent> impl;
  std::string error;
  std::string snapshot_error;  // the snapshot table's own message: its act() runs beside another call
  std::vector<std::pair<std::string, double>> metric_values;
  std::vector<aacher_metric> metric_view;
};

inline AgentBox *agent_box(const aacher_agent *self) { return static_cast<AgentBox *>(self->agent_data); }

template <class F>
aacher_status agent_call(aacher_agent *self, F &&f) {
  AgentBox *b = agent_box(self);
  return guard(b->error, [&] { f(*b->impl); });
}

inline aacher_agent *wrap_agent(std::unique_ptr<Agent> impl, const aacher_descriptor *desc) {
  if (!impl) throw Error(AACHER_INTERNAL, "the agent maker returned no instance (a null pointer)");
  auto box = std::make_unique<AgentBox>();
  aacher_agent &t = box->table;
  t.descriptor = desc;
  t.agent_data = box.get();
  t.destroy = [](aacher_agent *self) noexcept {
    std::string ignored;
    if (self) guard_keep(ignored, [&] { delete agent_box(self); });
  };
  t.last_error = [](const aacher_agent *self) noexcept { return self ? agent_box(self)->error.c_str() : ""; };
  t.setup = [](aacher_agent *self, const aacher_agent_setup *s) {
    return agent_call(self, [&](Agent &a) {
      if (!s) throw Error(AACHER_INVALID_ARGUMENT, "setup: NULL argument");
      a.setup(*s);
    });
  };
  t.act = [](aacher_agent *self, uint32_t n, const float *obs, const float *goal, int32_t explore, float *action,
             float *q) {
    return agent_call(self, [&](Agent &a) {
      if (n > 0 && (!obs || !goal || !action)) throw Error(AACHER_INVALID_ARGUMENT, "act: NULL argument");
      a.act(n, obs, goal, explore != 0, action, q);
    });
  };
  t.store_episodes = [](aacher_agent *self, uint32_t n, const aacher_episode *eps) {
    return agent_call(self, [&](Agent &a) {
      if (n > 0 && !eps) throw Error(AACHER_INVALID_ARGUMENT, "store_episodes: NULL argument");
      a.store_episodes(n, eps);
    });
  };
  t.train = [](aacher_agent *self, uint32_t batches) { return agent_call(self, [&](Agent &a) { a.train(batches); }); };
  t.update_targets = [](aacher_agent *self) { return agent_call(self, [&](Agent &a) { a.update_targets(); }); };
  t.metrics = [](aacher_agent *self, const aacher_metric **out, uint32_t *count) {
    AgentBox *b = agent_box(self);
    return guard(b->error, [&] {
      if (!out || !count) throw Error(AACHER_INVALID_ARGUMENT, "metrics: NULL argument");
      b->metric_values = b->impl->metrics();
      b->metric_view.clear();
      for (const auto &m : b->metric_values) b->metric_view.push_back({m.first.c_str(), m.second});
      *out = b->metric_view.data();
      *count = static_cast<uint32_t>(b->metric_view.size());
    });
  };
  t.save = [](aacher_agent *self, const char *path, uint32_t flags) {
    return agent_call(self, [&](Agent &a) {
      if (!path) throw Error(AACHER_INVALID_ARGUMENT, "save: NULL path");
      a.save(path, flags);
    });
  };
  t.load = [](aacher_agent *self, const char *path) {
    return agent_call(self, [&](Agent &a) {
      if (!path) throw Error(AACHER_INVALID_ARGUMENT, "load: NULL path");
      a.load(path);
    });
  };
  box->terminal.store_episodes = [](aacher_agent *self, uint32_t n, const aacher_episode *eps,
                                    const int32_t *terminated) {
    return agent_call(self, [&](Agent &a) {
      if (n > 0 && (!eps || !terminated)) throw Error(AACHER_INVALID_ARGUMENT, "store_episodes: NULL argument");
      a.store_terminal_episodes(n, eps, terminated);
    });
  };
  box->snapshot.take = [](aacher_agent *self) {
    AgentBox *b = agent_box(self);
    return guard(b->snapshot_error, [&] { b->impl->take_policy_snapshot(); });
  };
  box->snapshot.act = [](aacher_agent *self, uint32_t n, const float *obs, const float *goal, int32_t explore,
                         float *action) {
    AgentBox *b = agent_box(self);
    return guard(b->snapshot_error, [&] {
      if (n > 0 && (!obs || !goal || !action)) throw Error(AACHER_INVALID_ARGUMENT, "act: NULL argument");
      b->impl->act_with_snapshot(n, obs, goal, explore != 0, action);
    });
  };
  box->snapshot.last_error = [](const aacher_agent *self) noexcept {
    return self ? agent_box(self)->snapshot_error.c_str() : "";
  };
  t.get_extension = [](const aacher_agent *self, const char *id) -> const void * {
    AgentBox *b = agent_box(self);
    const void *ext = nullptr;
    if (id) guard_keep(b->error, [&] {
      if (std::strcmp(id, AACHER_TERMINAL_EPISODES_EXTENSION) == 0 && b->impl->takes_terminal())
        ext = &b->terminal;
      else if (std::strcmp(id, AACHER_POLICY_SNAPSHOT_EXTENSION) == 0 && b->impl->has_policy_snapshot())
        ext = &b->snapshot;
      else
        ext = b->impl->extension(id);
    });
    return ext;
  };
  box->impl = std::move(impl);
  return &box.release()->table;
}

}  // namespace detail

// The descriptors of one plugin library and how to make each. Build it once (a function-local static).
class Registry {
 public:
  using EnvMaker = std::function<std::unique_ptr<Env>(const aacher_host *, const Settings &)>;
  using AgentMaker = std::function<std::unique_ptr<Agent>(const aacher_host *, const Settings &)>;

  // desc.kind and desc.interface_id are filled in; desc's strings and params must outlive the library
  // (string literals and static arrays).
  void add_env(aacher_descriptor desc, EnvMaker make) {
    desc.kind = AACHER_KIND_ENV;
    desc.interface_id = AACHER_ENV_INTERFACE;
    entries_.push_back({desc, std::move(make), nullptr});
  }
  void add_agent(aacher_descriptor desc, AgentMaker make) {
    desc.kind = AACHER_KIND_AGENT;
    desc.interface_id = AACHER_AGENT_INTERFACE;
    entries_.push_back({desc, nullptr, std::move(make)});
  }

  uint32_t count() const { return static_cast<uint32_t>(entries_.size()); }
  const aacher_descriptor *descriptor(uint32_t i) const { return i < entries_.size() ? &entries_[i].desc : nullptr; }

  void *create(const aacher_host *host, const char *id, const aacher_settings *settings, char *err,
               size_t err_len) const {
    if (!id) {
      detail::copy_error(err, err_len, "create: NULL id");
      return nullptr;
    }
    for (const auto &e : entries_) {
      if (std::strcmp(e.desc.id, id) != 0) continue;
      void *made = nullptr;
      std::string error;
      detail::guard(error, [&] {
        Settings s(settings);
        if (e.make_env)
          made = detail::wrap_env(e.make_env(host, s), &e.desc);
        else
          made = detail::wrap_agent(e.make_agent(host, s), &e.desc);
      });
      if (!made) detail::copy_error(err, err_len, error.c_str());
      return made;
    }
    detail::copy_error(err, err_len, (std::string("no descriptor with id '") + id + "' in this library").c_str());
    return nullptr;
  }

 private:
  struct Entry {
    aacher_descriptor desc;
    EnvMaker make_env;
    AgentMaker make_agent;
  };
  std::vector<Entry> entries_;
};

// Schema helpers for descriptor tables.
inline aacher_param param_bool(const char *key, bool def, const char *doc) {
  aacher_param p{};
  p.key = key;
  p.type = AACHER_PARAM_BOOL;
  p.default_value.type = AACHER_PARAM_BOOL;
  p.default_value.b = def ? 1 : 0;
  p.doc = doc;
  return p;
}
inline aacher_param param_int(const char *key, int64_t def, int64_t lo, int64_t hi, const char *doc) {
  aacher_param p{};
  p.key = key;
  p.type = AACHER_PARAM_INT;
  p.default_value.type = AACHER_PARAM_INT;
  p.default_value.i = def;
  p.has_min = p.has_max = 1;
  p.min = static_cast<double>(lo);
  p.max = static_cast<double>(hi);
  p.doc = doc;
  return p;
}
inline aacher_param param_float(const char *key, double def, double lo, double hi, const char *doc) {
  aacher_param p{};
  p.key = key;
  p.type = AACHER_PARAM_FLOAT;
  p.default_value.type = AACHER_PARAM_FLOAT;
  p.default_value.f = def;
  p.has_min = p.has_max = 1;
  p.min = lo;
  p.max = hi;
  p.doc = doc;
  return p;
}
// `choices` must outlive the library (a static array); pass count 0 for free text.
inline aacher_param param_string(const char *key, const char *def, const char *const *choices, uint32_t count,
                                 const char *doc) {
  aacher_param p{};
  p.key = key;
  p.type = AACHER_PARAM_STRING;
  p.default_value.type = AACHER_PARAM_STRING;
  p.default_value.s = def;
  p.choices = choices;
  p.choice_count = count;
  p.doc = doc;
  return p;
}
// `def` must outlive the library (a static array).
inline aacher_param param_list(const char *key, const double *def, uint32_t len, double lo, double hi,
                               const char *doc) {
  aacher_param p{};
  p.key = key;
  p.type = AACHER_PARAM_FLOAT_LIST;
  p.default_value.type = AACHER_PARAM_FLOAT_LIST;
  p.default_value.list = def;
  p.default_value.list_len = len;
  p.has_min = p.has_max = 1;
  p.min = lo;
  p.max = hi;
  p.doc = doc;
  return p;
}

}  // namespace aacher::sdk

// Defines the exported entry of a plugin library from `registry_fn`, a function returning a
// `const aacher::sdk::Registry &` (build it in a function-local static).
#define AACHER_DEFINE_PLUGIN(registry_fn)                                                                     \
  namespace {                                                                                                 \
  const aacher_factory aacher_sdk_factory_ = {                                                                \
      [](const aacher_factory *) noexcept -> uint32_t {                                                       \
        try {                                                                                                 \
          return registry_fn().count();                                                                       \
        } catch (...) {                                                                                       \
          return 0;                                                                                           \
        }                                                                                                     \
      },                                                                                                      \
      [](const aacher_factory *, uint32_t i) noexcept -> const aacher_descriptor * {                          \
        try {                                                                                                 \
          return registry_fn().descriptor(i);                                                                 \
        } catch (...) {                                                                                       \
          return nullptr;                                                                                     \
        }                                                                                                     \
      },                                                                                                      \
      [](const aacher_factory *, const aacher_host *h, const char *id, const aacher_settings *s, char *err,    \
         size_t len) noexcept -> void * {                                                                     \
        try {                                                                                                 \
          return registry_fn().create(h, id, s, err, len);                                                    \
        } catch (...) {                                                                                       \
          aacher::sdk::detail::copy_error(err, len, "create: an exception escaped the registry");              \
          return nullptr;                                                                                     \
        }                                                                                                     \
      }};                                                                                                     \
  }                                                                                                           \
  extern "C" AACHER_EXPORT const aacher_entry aacher_plugin_entry = {                                         \
      {AACHER_ABI_MAJOR, AACHER_ABI_MINOR, AACHER_ABI_PATCH},                                                 \
      [](const aacher_host *h) -> int32_t {                                                                   \
        aacher::sdk::host() = h;                                                                              \
        try {                                                                                                 \
          (void)registry_fn();                                                                                \
          return 1;                                                                                           \
        } catch (...) {                                                                                       \
          return 0;                                                                                           \
        }                                                                                                     \
      },                                                                                                      \
      []() { aacher::sdk::host() = nullptr; },                                                                \
      [](const char *fid) -> const aacher_factory * {                                                         \
        return (fid && std::strcmp(fid, AACHER_FACTORY_ID) == 0) ? &aacher_sdk_factory_ : nullptr;           \
      }};

#endif  // AACHER_PLUGIN_HPP
