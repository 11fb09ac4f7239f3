// The learner's buffers for acting and training, sized once from the configuration (shared by learner.cpp and
// learner_update.cpp).
#ifndef AACHER_LEARNING_LEARNER_WORK_HPP
#define AACHER_LEARNING_LEARNER_WORK_HPP

#include <atomic>
#include <memory>

#include "aacher/learning/learner.hpp"

namespace aacher::learning {

struct Learner::ActBuffers {
  uint32_t cap = 0;
  AlignedFloats in, cin, u;  // normalised (o, g); the same with the action / max_u (for q); the actions
  AlignedFloats actor_out, critic_out;  // per member action_dim x cap, and cap
};

struct Learner::Work {
  uint32_t B;  // batch_size
  Batch batch;
  AlignedFloats actor_in, actor_in2, critic_in, target_critic_in;  // one column per sample
  EnsembleMlp::Trace actor_tr, critic_tr;  // the nets that get a backward pass
  AlignedFloats target_actor_out, target_critic_out;  // per member action_dim x B, and B
  AlignedFloats pi, target_pi;          // per actor: action_dim x B (max_u * tanh)
  AlignedFloats ubar, target_ubar;      // action_dim x B
  AlignedFloats q, y;                   // B
  AlignedFloats critic_dout;            // 2B: dLoss/dQ_j on (o, g, u), then dActorLoss/dQ_j on (o, g, mean mu)
  AlignedFloats actor_dout;             // per actor action_dim x B
  AlignedFloats critic_du;              // per critic action_dim x B: dActorLoss / d(u / max_u)
  AlignedFloats dubar;                  // B x action_dim
  std::unique_ptr<std::atomic<uint32_t>[]> critic_passes;  // backward passes finished per critic
  // act() and the snapshot's act(), each grown to the largest n seen.
  ActBuffers act, snap_act;
  // The policy snapshot: actors and normalisers as take_snapshot() found them.
  AlignedFloats snap_actors;
  Normaliser snap_o, snap_g;
  bool snap_taken = false;
  // store_episodes(): the normaliser's HER samples.
  Batch norm_batch;
};

}  // namespace aacher::learning

#endif
