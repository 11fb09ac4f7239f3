// Rollouts: N env instances of one env run one episode each in lock step, one batched act() per step, the
// instances stepped on a small pool; plus the seeds of every episode, derived from (seed, rank, use, ...).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "aacher/aacher.h"
#include "aacher/thread_pool.hpp"

namespace aacher::host {

// "agent CALL() failed: <its last_error(), or (no message)>".
std::string agent_error(const aacher_agent &a, const char *call);
// The env's last_error(), or "(no message)" when it is NULL or empty.
std::string env_error(const aacher_env &e);

// What a seed is for; part of every derived seed so the streams never overlap.
enum class SeedUse : uint64_t { train_episode = 1, test_episode = 2, eval_episode = 3, agent = 4 };

// A seed derived from the base seed and a coordinate (worker rank, use, epoch, cycle, instance) by splitmix64
// mixing: the same coordinate always gives the same seed, neighbours give unrelated ones. Never returns
// AACHER_SEED_NONE.
uint64_t derive_seed(uint64_t base, uint32_t rank, SeedUse use, uint64_t epoch, uint64_t cycle, uint64_t instance);

// Where the HER keys are in an env's observations, and the shapes the agent is set up with.
struct GoalLayout {
  uint32_t observation_index = 0, achieved_goal_index = 0, desired_goal_index = 0;
  uint32_t obs_dim = 0, goal_dim = 0, action_dim = 0;
  uint32_t max_episode_steps = 0;
  std::vector<float> action_low, action_high;
  std::vector<uint32_t> tensor_numel;  // numel of every observation tensor, in spec order
};

// Reads the layout from the env's spec and goal extension. Throws std::runtime_error naming the env and what
// is wrong: no goal extension, indices out of range, mismatched goal sizes, a non-float32 tensor, an unbounded
// action, a zero time limit, or shapes beyond the limits of env.h (AACHER_MAX_TENSOR_NUMEL, ...).
GoalLayout goal_layout(const aacher_env &env, const std::string &env_id);

// One finished episode with owned arrays (see aacher_episode), plus what the metrics need.
struct Episode {
  uint32_t steps = 0;           // T
  std::vector<float> obs;       // (T+1) x obs_dim
  std::vector<float> ag;        // (T+1) x goal_dim
  std::vector<float> g;         // T x goal_dim
  std::vector<float> u;         // T x action_dim
  double reward_sum = 0.0;      // sum of the step rewards
  bool success = false;         // success reported by the last step
  bool terminated = false;      // the last step reported terminated
  bool truncated = false;       // the last step reported truncated
  std::string info;             // the last step's info (a JSON object), "" when it gave none
  double q_sum = 0.0;           // sum over steps of act()'s q (only when asked for)

  aacher_episode view() const { return {steps, obs.data(), ag.data(), g.data(), u.data()}; }
};

// The reason of an episode that a fault ended (sdk/ABI.md, "Faults"): its last step reported truncated with an
// info object that has a "reason" (a protective stop, a lost link, a collision). "" for any other episode.
std::string fault_reason(const Episode &episode);

// An env instance's reset() or step() failed (as opposed to the agent's act()): the episode is lost, the env may
// recover at its next reset (a hardware env after a protective stop is cleared, say).
class EnvFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Stores finished episodes in the agent's replay, with each one's terminal flag through the agent's
// AACHER_TERMINAL_EPISODES_EXTENSION when it offers one. An agent without it gets store_episodes(): the flags
// are lost, which `warned` (set then) reports once. Throws std::runtime_error with the agent's message.
void store_episodes(aacher_agent &agent, const std::vector<Episode> &episodes, bool &warned);
// The same for episodes as views, with terminated[k] (0 or 1) the flag of episodes[k].
void store_episode_views(aacher_agent &agent, const std::vector<aacher_episode> &episodes,
                         const std::vector<int32_t> &terminated, bool &warned);

// N env instances of one env id with their observation buffers.
class EnvBatch {
 public:
  // Takes ownership of `envs` (all of the same env, non-empty). Throws like goal_layout() and when the
  // instances disagree on their shapes.
  EnvBatch(std::vector<aacher_env *> envs, const std::string &env_id, unsigned threads);
  ~EnvBatch();
  EnvBatch(const EnvBatch &) = delete;
  EnvBatch &operator=(const EnvBatch &) = delete;

  uint32_t size() const { return static_cast<uint32_t>(slots_.size()); }
  const std::string &env_id() const { return env_id_; }
  const GoalLayout &layout() const { return layout_; }
  aacher_env &env(uint32_t i) { return *slots_[i].env; }

  // Runs one episode on each of the first seeds.size() instances (reset with seeds[i]), acting through
  // `agent` with `explore`; with want_q the act() q values are summed into Episode::q_sum. out is resized to
  // seeds.size(). `on_state`, when given, is called on this thread after the resets (with 0) and after each
  // step of the live instances (with the steps done), e.g. to draw them. With `snapshot` (not with want_q) the
  // actions come from the agent's policy snapshot instead of act(). Throws EnvFailure with the env's message
  // when a reset or step fails, std::runtime_error with the agent's when act() does.
  void run(aacher_agent &agent, const std::vector<uint64_t> &seeds, bool explore, bool want_q,
           std::vector<Episode> &out, const std::function<void(uint32_t steps)> &on_state = nullptr,
           const aacher_policy_snapshot *snapshot = nullptr);

  // Seconds run() spent in the agent's act() and in the envs' reset and step (wall clock, summed over calls).
  double act_s = 0, env_s = 0;

 private:
  struct Slot {
    aacher_env *env = nullptr;
    std::vector<std::vector<float>> tensors;  // current observation tensors
    std::vector<float *> pointers;            // tensors[k].data(), as reset/step want them
    std::string error;                        // set by a failed reset/step on a worker thread
  };

  void init(const std::vector<aacher_env *> &envs);  // the constructor's work
  void record_obs(Slot &slot, Episode &ep, uint32_t t) const;  // obs[t] and ag[t] from the tensors
  // The steps of run(): reset the first seeds.size() instances; one batched act() for the live ones; one step
  // of each live instance on the pool; the first instance's error as an exception.
  void start(const std::vector<uint64_t> &seeds, std::vector<Episode> &out);
  void act(aacher_agent &agent, const aacher_policy_snapshot *snapshot, const std::vector<uint32_t> &live,
           bool explore, bool want_q, uint32_t t);
  void step(const std::vector<uint32_t> &live, uint32_t t, std::vector<Episode> &out);
  void throw_first_error(uint32_t n, const char *what) const;

  std::string env_id_;
  GoalLayout layout_;
  std::vector<Slot> slots_;
  aacher::ThreadPool pool_;
  std::vector<float> batch_obs_, batch_goal_, batch_action_, batch_q_;  // act() buffers, sized once
};

// Episode k of `episodes` (just run on `envs`) as an EnvFailure when a fault ended it, else nothing: a hardware
// env's episode ended by a fault counts as a failed one.
std::optional<EnvFailure> fault_of(const EnvBatch &envs, const std::vector<Episode> &episodes, size_t k);

}  // namespace aacher::host
