// The DDPG+HER / AACHER learner (docs/design.md, "Algorithm"): D actors and P critics with their target copies,
// one Adam over all actors, one over all critics, the observation/goal normalisers and the HER replay buffer.
// With actors = critics = 1 it is plain DDPG+HER.
//
//   actor i:  max_u * tanh(mlp_i([norm(o), norm(g)]));      action = mean over the D actors
//   critic j: mlp_j([norm(o), norm(g), u / max_u]);          Q = mean over the P critics
//   target:   y = clip(r + gamma * (1 - done) * Q'(o2, g, mu'(o2, g)), -1/(1-gamma), 0)   (clip only with
//             clip_return; done = 1 only where o2 is the terminal state of an episode that terminated)
//   critic loss = mean_b (y - Q(o, g, u))^2, one loss for all critics
//   actor loss  = -mean_b Q(o, g, mu(o, g)) + action_l2 * mean_{b,k} (mu_k / max_u)^2, critics held fixed
//
// Both losses are differentiated at the same parameters, then both Adam steps are applied. Members run on
// `threads` threads; every reduction over members is done in member order and no result depends on which
// thread ran what, so a seed gives bit-identical parameters for any thread count on a given CPU.
//
// Actions: act() scales by max_u (tanh output), adds exploration, clips to +-max_u, then clips to the env's
// action bounds. The critic sees u / max_u.
#ifndef AACHER_LEARNING_LEARNER_HPP
#define AACHER_LEARNING_LEARNER_HPP

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "aacher/agent.h"
#include "aacher/learning/adam.hpp"
#include "aacher/learning/mlp.hpp"
#include "aacher/learning/normaliser.hpp"
#include "aacher/learning/replay.hpp"
#include "aacher/rng.hpp"
#include "aacher/thread_pool.hpp"

namespace aacher::learning {

struct LearnerConfig {
  uint32_t actors = 1;
  uint32_t critics = 1;
  std::vector<uint32_t> hidden = {256, 256, 256};
  bool layernorm = true;
  float actor_lr = 1e-3f;
  float critic_lr = 1e-3f;
  float polyak = 0.99f;  // target = polyak * target + (1 - polyak) * main; the paper's update rate 0.01
  float gamma = 0.98f;
  float action_l2 = 1.0f;
  float noise_eps = 0.2f;   // Gaussian exploration std, times max_u
  float random_eps = 0.3f;  // probability of a uniform random action
  uint32_t batch_size = 256;
  uint64_t buffer_size = 1000000;  // transitions
  uint32_t replay_k = 4;           // HER future_p = 1 - 1/(1+k)
  bool clip_return = true;
  float clip_obs = 200.0f;  // raw observations and goals clipped to +-clip_obs
  float norm_eps = 0.01f;
  float norm_clip = 5.0f;
  float max_u = 1.0f;
  uint32_t threads = 1;
  Matmul matmul = Matmul::fp32;
  bool grad_mean = false;  // with a collective: divide summed gradients by the worker count
};

// The env side, from aacher_agent_setup.
struct EnvShape {
  uint32_t obs_dim = 0, goal_dim = 0, action_dim = 0, max_episode_steps = 0;
  std::vector<float> action_low, action_high;
  std::string env_id;
};

struct Losses {
  float critic = 0.0f;
  float actor = 0.0f;
};

// Seconds spent, since the last take_times(): in act(), storing episodes (copies and checks), updating the
// normalisers (their HER samples included), sampling training batches, the updates themselves, and in
// act_snapshot().
struct Times {
  double act = 0, store = 0, normaliser = 0, sample = 0, update = 0;
  double snapshot_act = 0;  // in act_snapshot()
};

class Learner {
 public:
  // reward must outlive the learner; collective may be null (single process). agent_id is written in
  // checkpoints and checked on load.
  Learner(std::string agent_id, const LearnerConfig &config, const EnvShape &env, const aacher_goal_reward *reward,
          uint64_t seed, const aacher_collective *collective = nullptr);
  ~Learner();

  // n states (row-major) -> n actions; q (n values, may be null) gets Q at the returned action.
  void act(uint32_t n, const float *obs, const float *goal, bool explore, float *action, float *q);
  // Freezes the actors and normalisers act() uses now; act_snapshot() then acts with that copy (and the
  // exploration stream), on the calling thread, and may run while another thread runs train() or
  // update_targets(). Throws std::logic_error before the first take_snapshot().
  void take_snapshot();
  void act_snapshot(uint32_t n, const float *obs, const float *goal, bool explore, float *action);
  // Stores the episodes and updates the normalisers from HER samples of each (steps transitions each).
  // terminated (n values, 0 or 1, or null for all 0): episode k's last step reached a terminal state.
  void store_episodes(uint32_t n, const aacher_episode *episodes, const int32_t *terminated = nullptr);
  // `batches` updates, each on a fresh HER batch of batch_size from the whole buffer.
  void train(uint32_t batches);
  void update_targets();
  // Samples a training batch with HER (what train() uses).
  void sample_batch(Batch &out);

  // One update on a given batch (n = batch_size rows); returns the losses before the step.
  Losses train_batch(const Batch &batch);
  // The losses and their gradients at the current parameters (into actor_grad()/critic_grad()), no step.
  Losses compute_gradients(const Batch &batch);
  // Mean losses since the last call (NaN when no update ran), then reset.
  Losses take_mean_losses();
  Times take_times();

  // Checkpoints (format in learner_checkpoint.cpp). save() replaces the file atomically (aacher/file_io.hpp).
  void save(const std::string &path, bool with_replay) const;
  // Refuses (std::runtime_error saying which) a file of another agent id, ensemble, network or env shape, of other
  // scales (max_u, clip_obs, norm_eps, norm_clip, action bounds), or a truncated/corrupted one; the learner is
  // unchanged then.
  void load(const std::string &path);

  // Parameters and gradients as flat arrays: actors member after member, critics likewise.
  AlignedFloats &actor_params() { return actor_p_; }
  AlignedFloats &critic_params() { return critic_p_; }
  AlignedFloats &target_actor_params() { return actor_tp_; }
  AlignedFloats &target_critic_params() { return critic_tp_; }
  const AlignedFloats &actor_grad() const { return actor_g_; }
  const AlignedFloats &critic_grad() const { return critic_g_; }
  const Adam &actor_adam() const { return actor_adam_; }
  const Adam &critic_adam() const { return critic_adam_; }

  Normaliser &obs_stats() { return o_stats_; }
  Normaliser &goal_stats() { return g_stats_; }
  Replay &replay() { return *replay_; }
  const LearnerConfig &config() const { return cfg_; }
  const EnvShape &env() const { return env_; }
  uint64_t updates() const { return updates_; }
  float future_p() const { return 1.0f - 1.0f / (1.0f + float(cfg_.replay_k)); }

 private:
  friend class LearnerProbe;
  struct Work;        // the buffers of acting and training, sized once (learner.cpp)
  struct ActBuffers;  // one acting path's buffers

  void normalise_og(const Normaliser &os, const Normaliser &gs, const float *o, const float *g, float *dst) const;
  void grow(ActBuffers &b, uint32_t n) const;
  // The mean action of n states from `actors` (flat parameters) and the normalisers given, with exploration
  // and the env's bounds, into `action`; b.in keeps the normalised inputs, b.u the actions. pool null: on this
  // thread.
  void act_actors(const float *actors, const Normaliser &os, const Normaliser &gs, ActBuffers &b, ThreadPool *pool,
                  uint32_t n, const float *obs, const float *goal, bool explore, float *action);
  void prepare_inputs(const Batch &batch);
  void forward_all(uint32_t n);
  // The losses of the last forward_all() (keeps each sample's y and Q).
  Losses losses_from_forward(const Batch &batch);
  void loss_output_gradients(uint32_t n);
  // Whether each member's Adam step runs in the task that finishes its gradient, or later (after an all-reduce).
  enum class AdamStep { kInEachTask, kLater };
  Losses gradients(const Batch &batch, AdamStep adam);
  void allreduce(AlignedFloats &v) const;

  std::string agent_id_;
  LearnerConfig cfg_;
  EnvShape env_;
  const aacher_goal_reward *reward_;
  const aacher_collective *collective_;
  ThreadPool pool_;

  EnsembleMlp actor_, critic_;
  AlignedFloats actor_p_, critic_p_, actor_tp_, critic_tp_, actor_g_, critic_g_;
  Adam actor_adam_, critic_adam_;
  Normaliser o_stats_, g_stats_;
  std::unique_ptr<Replay> replay_;
  Rng init_rng_, explore_rng_, replay_rng_;
  uint64_t updates_ = 0;
  double critic_loss_sum_ = 0.0, actor_loss_sum_ = 0.0;
  uint64_t loss_count_ = 0;
  Times times_;
  std::unique_ptr<Work> w_;
};

// What the tests look at beyond the public interface.
class LearnerProbe {
 public:
  explicit LearnerProbe(Learner &learner) : l_(learner) {}
  // The losses alone (forward only), for finite-difference checks.
  Losses evaluate(const Batch &batch);
  // The critic part of the actor loss, -mean Q(o, g, u), plus the L2 term, at an explicit mean action u
  // (batch.n x action_dim, row-major); for checking mean_action_grad().
  float actor_loss_at(const Batch &batch, const float *u);
  // dActorLoss/d(mean action) of the last compute_gradients, batch.n x action_dim row-major.
  const AlignedFloats &mean_action_grad() const;
  const EnsembleMlp &actor_net() const { return l_.actor_; }
  const EnsembleMlp &critic_net() const { return l_.critic_; }

 private:
  Learner &l_;
};

}  // namespace aacher::learning

#endif
