#include "run/rollout.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "aacher/rng.hpp"
#include "common/clock.hpp"
#include "common/log.hpp"
#include "run/interrupt.hpp"

namespace aacher::host {

namespace {

std::string tensor_name(const aacher_tensor_spec &s, uint32_t index) {
  // Appended piece by piece: GCC 12 takes "'" + std::string(...) for an overlapping copy (-Wrestrict).
  std::string out = s.name ? "'" : "#";
  out += s.name ? s.name : std::to_string(index).c_str();
  if (s.name) out += "'";
  return out;
}

// The element count of a spec tensor, checked before any buffer is sized from it: rank and dimensions valid,
// at most AACHER_MAX_TENSOR_NUMEL elements (so a hostile spec cannot make the host allocate terabytes).
uint32_t checked_numel(const aacher_tensor_spec &t, const std::string &what) {
  if (t.rank > AACHER_MAX_RANK)
    throw std::runtime_error(what + " has rank " + std::to_string(t.rank) + ", more than AACHER_MAX_RANK (" +
                             std::to_string(AACHER_MAX_RANK) + ")");
  uint64_t n = 1;
  std::string shape;
  for (uint32_t k = 0; k < t.rank; ++k) shape += (k ? ", " : "") + std::to_string(t.shape[k]);
  for (uint32_t k = 0; k < t.rank; ++k) {
    if (t.shape[k] < 1)
      throw std::runtime_error(what + " has shape [" + shape + "]: every dimension must be >= 1");
    if (uint64_t(t.shape[k]) > AACHER_MAX_TENSOR_NUMEL / n)
      throw std::runtime_error(what + " has shape [" + shape + "]: more than " +
                               std::to_string(AACHER_MAX_TENSOR_NUMEL) +
                               " elements, the host's limit (AACHER_MAX_TENSOR_NUMEL)");
    n *= uint64_t(t.shape[k]);
  }
  return static_cast<uint32_t>(n);
}

const char *message_or_none(const char *m) { return m && *m ? m : "(no message)"; }

}  // namespace

std::string agent_error(const aacher_agent &a, const char *call) {
  return std::string("agent ") + call + "() failed: " + message_or_none(a.last_error ? a.last_error(&a) : nullptr);
}

std::string env_error(const aacher_env &e) { return message_or_none(e.last_error ? e.last_error(&e) : nullptr); }

uint64_t derive_seed(uint64_t base, uint32_t rank, SeedUse use, uint64_t epoch, uint64_t cycle, uint64_t instance) {
  uint64_t h = aacher::splitmix64(base);
  for (uint64_t part : {uint64_t(rank), uint64_t(use), epoch, cycle, instance}) h = aacher::splitmix64(h ^ part);
  return h == AACHER_SEED_NONE ? h - 1 : h;
}

// ---------------------------------------------------------------------------------------------------------

// ---------------------------------------------------------------------------------------------------------

GoalLayout goal_layout(const aacher_env &env, const std::string &env_id) {
  const std::string who = "env '" + env_id + "'";
  const auto *goal = static_cast<const aacher_goal_env *>(
      env.get_extension ? env.get_extension(&env, AACHER_GOAL_ENV_EXTENSION) : nullptr);
  if (!goal)
    throw std::runtime_error(who + " is not a goal env: it has no '" AACHER_GOAL_ENV_EXTENSION
                             "' extension, which HER needs (observation, achieved_goal, desired_goal)");
  const aacher_env_spec *spec = env.spec(&env);
  if (!spec) throw std::runtime_error(who + ": spec() returned NULL: " + env_error(env));
  GoalLayout L;
  L.observation_index = goal->observation_index;
  L.achieved_goal_index = goal->achieved_goal_index;
  L.desired_goal_index = goal->desired_goal_index;
  for (uint32_t k = 0; k < spec->observation_count; ++k) {
    const aacher_tensor_spec &t = spec->observations[k];
    if (t.dtype != AACHER_DTYPE_F32)
      throw std::runtime_error(who + ": observation tensor " + tensor_name(t, k) + " is not float32");
    L.tensor_numel.push_back(checked_numel(t, who + ": observation tensor " + tensor_name(t, k)));
  }
  for (auto [what, index] : {std::pair{"observation", L.observation_index},
                             std::pair{"achieved_goal", L.achieved_goal_index},
                             std::pair{"desired_goal", L.desired_goal_index}})
    if (index >= spec->observation_count)
      throw std::runtime_error(who + ": goal extension gives " + what + " index " + std::to_string(index) +
                               " but the spec has " + std::to_string(spec->observation_count) + " tensors");
  L.obs_dim = L.tensor_numel[L.observation_index];
  L.goal_dim = L.tensor_numel[L.achieved_goal_index];
  if (L.tensor_numel[L.desired_goal_index] != L.goal_dim)
    throw std::runtime_error(who + ": achieved_goal has " + std::to_string(L.goal_dim) +
                             " elements but desired_goal has " +
                             std::to_string(L.tensor_numel[L.desired_goal_index]));
  if (L.obs_dim == 0 || L.goal_dim == 0) throw std::runtime_error(who + ": observation or goal has no elements");
  const aacher_tensor_spec &a = spec->action;
  if (a.dtype != AACHER_DTYPE_F32) throw std::runtime_error(who + ": the action is not float32");
  L.action_dim = checked_numel(a, who + ": the action");
  if (L.action_dim == 0) throw std::runtime_error(who + ": the action has no elements");
  if (!a.low || !a.high) throw std::runtime_error(who + ": the action box has no bounds (low/high are NULL)");
  L.action_low.assign(a.low, a.low + L.action_dim);
  L.action_high.assign(a.high, a.high + L.action_dim);
  L.max_episode_steps = spec->max_episode_steps;
  if (L.max_episode_steps == 0) throw std::runtime_error(who + ": max_episode_steps is 0");
  if (L.max_episode_steps > AACHER_MAX_EPISODE_STEPS)
    throw std::runtime_error(who + ": max_episode_steps is " + std::to_string(L.max_episode_steps) +
                             ", more than the host's limit " + std::to_string(AACHER_MAX_EPISODE_STEPS) +
                             " (AACHER_MAX_EPISODE_STEPS)");
  const uint64_t T = L.max_episode_steps;
  const uint64_t floats = (T + 1) * (L.obs_dim + L.goal_dim) + T * (L.goal_dim + L.action_dim);
  if (floats > AACHER_MAX_EPISODE_FLOATS)
    throw std::runtime_error(who + ": one episode of " + std::to_string(T) + " steps holds " + std::to_string(floats) +
                             " floats ((T+1) x (obs + goal) + T x (goal + action)), more than the host's limit " +
                             std::to_string(AACHER_MAX_EPISODE_FLOATS) + " (AACHER_MAX_EPISODE_FLOATS)");
  return L;
}

// ---------------------------------------------------------------------------------------------------------

std::string fault_reason(const Episode &episode) {
  if (!episode.truncated || episode.terminated || episode.info.empty()) return "";
  const nlohmann::json info = nlohmann::json::parse(episode.info, nullptr, false);
  if (!info.is_object() || !info.contains("reason")) return "";
  const nlohmann::json &reason = info["reason"];
  const std::string text = reason.is_string() ? reason.get<std::string>() : reason.dump();
  return text.empty() ? "(no reason given)" : text;
}

// ---------------------------------------------------------------------------------------------------------

void store_episodes(aacher_agent &agent, const std::vector<Episode> &episodes, bool &warned) {
  std::vector<aacher_episode> views;
  std::vector<int32_t> terminated;
  for (const Episode &e : episodes) {
    views.push_back(e.view());
    terminated.push_back(e.terminated ? 1 : 0);
  }
  store_episode_views(agent, views, terminated, warned);
}

void store_episode_views(aacher_agent &agent, const std::vector<aacher_episode> &views,
                         const std::vector<int32_t> &terminated, bool &warned) {
  const uint32_t n = static_cast<uint32_t>(views.size());
  const auto *ext = static_cast<const aacher_terminal_episodes *>(
      agent.get_extension ? agent.get_extension(&agent, AACHER_TERMINAL_EPISODES_EXTENSION) : nullptr);
  if (ext && ext->store_episodes) {
    if (ext->store_episodes(&agent, n, views.data(), terminated.data()) != AACHER_OK)
      throw std::runtime_error(agent_error(agent, "store_episodes"));
    return;
  }
  if (!warned && std::find(terminated.begin(), terminated.end(), 1) != terminated.end()) {
    const char *id = agent.descriptor && agent.descriptor->id ? agent.descriptor->id : "?";
    log_warn(std::string("agent '") + id + "' has no '" AACHER_TERMINAL_EPISODES_EXTENSION
             "' extension: episodes that reached a terminal state are stored like episodes cut off by the time "
             "limit, so its critic bootstraps past their end");
    warned = true;
  }
  if (agent.store_episodes(&agent, n, views.data()) != AACHER_OK)
    throw std::runtime_error(agent_error(agent, "store_episodes"));
}

// ---------------------------------------------------------------------------------------------------------

EnvBatch::EnvBatch(std::vector<aacher_env *> envs, const std::string &env_id, unsigned threads)
    : env_id_(env_id), pool_(std::min<unsigned>(std::max(1u, threads), std::max<size_t>(1, envs.size()))) {
  // The destructor does not run when the constructor throws: free the instances here then.
  try {
    init(envs);
  } catch (...) {
    for (aacher_env *e : envs) {
      unregister_interruptible(e);
      if (e && e->destroy) e->destroy(e);
    }
    slots_.clear();
    throw;
  }
}

void EnvBatch::init(const std::vector<aacher_env *> &envs) {
  const std::string &env_id = env_id_;
  slots_.resize(envs.size());
  for (size_t i = 0; i < envs.size(); ++i) slots_[i].env = envs[i];
  if (envs.empty()) throw std::runtime_error("env '" + env_id + "': no instances");
  layout_ = goal_layout(*envs[0], env_id);
  for (size_t i = 0; i < envs.size(); ++i) {
    GoalLayout other = goal_layout(*envs[i], env_id);
    if (other.tensor_numel != layout_.tensor_numel || other.action_dim != layout_.action_dim ||
        other.max_episode_steps != layout_.max_episode_steps || other.observation_index != layout_.observation_index ||
        other.achieved_goal_index != layout_.achieved_goal_index ||
        other.desired_goal_index != layout_.desired_goal_index)
      throw std::runtime_error("env '" + env_id + "': instance " + std::to_string(i) +
                               " has other shapes than instance 0");
    Slot &s = slots_[i];
    const auto *stop = static_cast<const aacher_interrupt *>(
        envs[i]->get_extension ? envs[i]->get_extension(envs[i], AACHER_INTERRUPT_EXTENSION) : nullptr);
    if (stop && stop->interrupt) register_interruptible(envs[i], stop);
    for (uint32_t n : layout_.tensor_numel) s.tensors.emplace_back(std::max<uint32_t>(n, 1), 0.0f);
    for (auto &t : s.tensors) s.pointers.push_back(t.data());
  }
  const size_t n = envs.size();
  batch_obs_.resize(n * layout_.obs_dim);
  batch_goal_.resize(n * layout_.goal_dim);
  batch_action_.resize(n * layout_.action_dim);
  batch_q_.resize(n);
}

EnvBatch::~EnvBatch() {
  for (auto &s : slots_) {
    unregister_interruptible(s.env);
    if (s.env && s.env->destroy) s.env->destroy(s.env);
  }
}

void EnvBatch::record_obs(Slot &slot, Episode &ep, uint32_t t) const {
  const GoalLayout &L = layout_;
  std::memcpy(&ep.obs[size_t(t) * L.obs_dim], slot.tensors[L.observation_index].data(), L.obs_dim * sizeof(float));
  std::memcpy(&ep.ag[size_t(t) * L.goal_dim], slot.tensors[L.achieved_goal_index].data(),
              L.goal_dim * sizeof(float));
}

void EnvBatch::start(const std::vector<uint64_t> &seeds, std::vector<Episode> &out) {
  const GoalLayout &L = layout_;
  const uint32_t n = static_cast<uint32_t>(seeds.size());
  const uint32_t T = L.max_episode_steps;
  out.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    Episode &ep = out[i];
    ep = Episode{};
    ep.obs.resize(size_t(T + 1) * L.obs_dim);
    ep.ag.resize(size_t(T + 1) * L.goal_dim);
    ep.g.resize(size_t(T) * L.goal_dim);
    ep.u.resize(size_t(T) * L.action_dim);
    slots_[i].error.clear();
  }
  pool_.run(n, [&](size_t i) {
    Slot &s = slots_[i];
    if (s.env->reset(s.env, seeds[i], s.pointers.data()) != AACHER_OK) {
      s.error = env_error(*s.env);
      return;
    }
    record_obs(s, out[i], 0);
  });
  throw_first_error(n, "reset");
}

void EnvBatch::throw_first_error(uint32_t n, const char *what) const {
  bool failed = false;
  for (uint32_t i = 0; i < n; ++i) failed = failed || !slots_[i].error.empty();
  if (failed) check_interrupted();  // an interrupted env fails its call: that is the stop, not an env failure
  for (uint32_t i = 0; i < n; ++i)  // in instance order, so the message does not depend on thread timing
    if (!slots_[i].error.empty())
      throw EnvFailure("env '" + env_id_ + "' instance " + std::to_string(i) + ": " + what + " failed: " +
                       slots_[i].error);
}

void EnvBatch::act(aacher_agent &agent, const aacher_policy_snapshot *snapshot, const std::vector<uint32_t> &live,
                   bool explore, bool want_q, uint32_t t) {
  const GoalLayout &L = layout_;
  const uint32_t m = static_cast<uint32_t>(live.size());
  for (uint32_t k = 0; k < m; ++k) {
    const Slot &s = slots_[live[k]];
    std::memcpy(&batch_obs_[size_t(k) * L.obs_dim], s.tensors[L.observation_index].data(), L.obs_dim * sizeof(float));
    std::memcpy(&batch_goal_[size_t(k) * L.goal_dim], s.tensors[L.desired_goal_index].data(),
                L.goal_dim * sizeof(float));
  }
  if (snapshot) {
    if (snapshot->act(&agent, m, batch_obs_.data(), batch_goal_.data(), explore ? 1 : 0, batch_action_.data()) !=
        AACHER_OK) {
      const char *msg = snapshot->last_error ? snapshot->last_error(&agent) : nullptr;
      throw std::runtime_error(std::string("agent snapshot act() failed: ") + message_or_none(msg));
    }
  } else if (agent.act(&agent, m, batch_obs_.data(), batch_goal_.data(), explore ? 1 : 0, batch_action_.data(),
                       want_q ? batch_q_.data() : nullptr) != AACHER_OK) {
    throw std::runtime_error(agent_error(agent, "act"));
  }
  for (size_t k = 0; k < size_t(m) * L.action_dim; ++k)
    if (!std::isfinite(batch_action_[k]))
      throw std::runtime_error("agent act() returned a non-finite action at step " + std::to_string(t));
}

void EnvBatch::step(const std::vector<uint32_t> &live, uint32_t t, std::vector<Episode> &out) {
  const GoalLayout &L = layout_;
  pool_.run(live.size(), [&](size_t k) {
    Slot &s = slots_[live[k]];
    Episode &ep = out[live[k]];
    const float *action = &batch_action_[size_t(k) * L.action_dim];
    std::memcpy(&ep.u[size_t(t) * L.action_dim], action, L.action_dim * sizeof(float));
    std::memcpy(&ep.g[size_t(t) * L.goal_dim], s.tensors[L.desired_goal_index].data(), L.goal_dim * sizeof(float));
    aacher_step_result r{};
    if (s.env->step(s.env, action, s.pointers.data(), &r) != AACHER_OK) {
      s.error = env_error(*s.env);
      return;
    }
    record_obs(s, ep, t + 1);
    ep.steps = t + 1;
    ep.reward_sum += r.reward;
    ep.success = r.success != 0;
    ep.terminated = r.terminated != 0;
    ep.truncated = r.truncated != 0;
    if (ep.terminated || ep.truncated) ep.info = r.info ? r.info : "";  // valid only until the next call
  });
  throw_first_error(static_cast<uint32_t>(out.size()), "step");
}

void EnvBatch::run(aacher_agent &agent, const std::vector<uint64_t> &seeds, bool explore, bool want_q,
                   std::vector<Episode> &out, const std::function<void(uint32_t steps)> &on_state,
                   const aacher_policy_snapshot *snapshot) {
  const uint32_t n = static_cast<uint32_t>(seeds.size());
  if (snapshot && want_q) throw std::logic_error("EnvBatch::run: the policy snapshot gives no q");
  if (n > slots_.size())
    throw std::runtime_error("rollout of " + std::to_string(n) + " episodes on " + std::to_string(slots_.size()) +
                             " env instances");
  check_interrupted();
  auto t0 = Clock::now();
  start(seeds, out);
  env_s += seconds_since(t0);
  if (on_state) on_state(0);
  std::vector<uint32_t> live(n), still;
  for (uint32_t i = 0; i < n; ++i) live[i] = i;
  for (uint32_t t = 0; t < layout_.max_episode_steps && !live.empty(); ++t) {
    check_interrupted();  // SIGINT/SIGTERM: between two steps
    t0 = Clock::now();
    act(agent, snapshot, live, explore, want_q, t);
    const auto t1 = Clock::now();
    act_s += std::chrono::duration<double>(t1 - t0).count();
    step(live, t, out);
    env_s += seconds_since(t1);
    if (on_state) on_state(t + 1);
    still.clear();
    for (uint32_t k = 0; k < live.size(); ++k) {
      Episode &ep = out[live[k]];
      if (want_q) ep.q_sum += batch_q_[k];
      if (!ep.terminated && !ep.truncated) still.push_back(live[k]);
      if (ep.truncated && !ep.terminated && ep.steps < layout_.max_episode_steps)
        log_info("env '" + env_id_ + "' instance " + std::to_string(live[k]) + ": episode cut short at step " +
                 std::to_string(ep.steps) + " of " + std::to_string(layout_.max_episode_steps) + ": " +
                 (ep.info.empty() ? "(no info)" : ep.info));
    }
    live.swap(still);
  }
  const GoalLayout &L = layout_;
  for (Episode &ep : out) {  // drop the unused tail of episodes that ended early
    ep.obs.resize(size_t(ep.steps + 1) * L.obs_dim);
    ep.ag.resize(size_t(ep.steps + 1) * L.goal_dim);
    ep.g.resize(size_t(ep.steps) * L.goal_dim);
    ep.u.resize(size_t(ep.steps) * L.action_dim);
  }
}

std::optional<EnvFailure> fault_of(const EnvBatch &envs, const std::vector<Episode> &episodes, size_t k) {
  const std::string why = fault_reason(episodes[k]);
  if (why.empty()) return std::nullopt;
  return EnvFailure("env '" + envs.env_id() + "' instance " + std::to_string(k) + ": episode ended by a fault at step " +
                    std::to_string(episodes[k].steps) + " of " + std::to_string(envs.layout().max_episode_steps) +
                    ": " + why);
}

}  // namespace aacher::host
