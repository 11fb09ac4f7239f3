// One update of the learner: the forward passes of every net, the losses, the backward passes of the critics
// and the actors on the thread pool, the Adam steps; and the probe the tests use.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

#include "aacher/learning/learner.hpp"
#include "learner_work.hpp"

namespace aacher::learning {

namespace {

// Forward passes are split into tasks of this many samples: a column's result does not depend on the split,
// and small ensembles then give both cores work.
constexpr uint32_t kChunk = 128;

void spin_until(const std::atomic<bool> &flag) {
  for (unsigned i = 0; !flag.load(std::memory_order_acquire); ++i) {
    if (i < 4096) {
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
    } else {
      std::this_thread::yield();
    }
  }
}

}  // namespace

void Learner::forward_all(uint32_t n) {
  Work &w = *w_;
  const uint32_t A = env_.action_dim, D = cfg_.actors, P = cfg_.critics;
  const size_t Ia = env_.obs_dim + env_.goal_dim, Ic = Ia + A;
  const float max_u = cfg_.max_u;
  const size_t stride = size_t(A) * w.B;
  const uint32_t chunks = (n + kChunk - 1) / kChunk;
  // First what needs no other net's output: actors, target actors, and the critics on (o, g, u).
  pool_.run(size_t(2 * D + P) * chunks, [&](size_t task) {
    const uint32_t net = uint32_t(task / chunks), col0 = uint32_t(task % chunks) * kChunk;
    const uint32_t cols = std::min(kChunk, n - col0);
    if (net >= 2 * D) {
      critic_.forward(net - 2 * D, critic_p_.data(), w.critic_in.data(), col0, cols, w.critic_tr);
      return;
    }
    const bool target = net >= D;
    const uint32_t i = target ? net - D : net;
    const float *out;
    if (target) {
      actor_.infer(i, actor_tp_.data(), w.actor_in2.data(), col0, cols, w.target_actor_out.data() + i * stride);
      out = w.target_actor_out.data() + i * stride;
    } else {
      actor_.forward(i, actor_p_.data(), w.actor_in.data(), col0, cols, w.actor_tr);
      out = actor_.output(i, w.actor_tr);
    }
    float *pi = (target ? w.target_pi : w.pi).data() + i * stride;
    for (size_t k = size_t(col0) * A; k < size_t(col0 + cols) * A; ++k) pi[k] = max_u * std::tanh(out[k]);
  });
  // Mean actions, summed in actor order.
  auto mean_of = [&](const AlignedFloats &pis, AlignedFloats &ubar) {
    std::copy_n(pis.data(), size_t(A) * n, ubar.data());
    for (uint32_t i = 1; i < D; ++i)
      for (size_t k = 0; k < size_t(A) * n; ++k) ubar[k] += pis[i * stride + k];
    for (size_t k = 0; k < size_t(A) * n; ++k) ubar[k] /= float(D);
  };
  mean_of(w.pi, w.ubar);
  mean_of(w.target_pi, w.target_ubar);
  for (uint32_t b = 0; b < n; ++b)
    for (uint32_t k = 0; k < A; ++k) {
      w.critic_in[(n + b) * Ic + Ia + k] = w.ubar[size_t(b) * A + k] / max_u;
      w.target_critic_in[b * Ic + Ia + k] = w.target_ubar[size_t(b) * A + k] / max_u;
    }
  // Then the critics on (o, g, mean mu) and the target critics on (o2, g, mean mu').
  pool_.run(size_t(2 * P) * chunks, [&](size_t task) {
    const uint32_t net = uint32_t(task / chunks), col0 = uint32_t(task % chunks) * kChunk;
    const uint32_t cols = std::min(kChunk, n - col0);
    if (net < P)
      critic_.forward(net, critic_p_.data(), w.critic_in.data(), n + col0, cols, w.critic_tr);
    else
      critic_.infer(net - P, critic_tp_.data(), w.target_critic_in.data(), col0, cols, w.target_critic_out.data() + (net - P) * w.B);
  });
}

Losses Learner::losses_from_forward(const Batch &batch) {
  Work &w = *w_;
  const uint32_t n = batch.n, A = env_.action_dim, P = cfg_.critics;
  const float clip_lo = cfg_.clip_return ? -1.0f / (1.0f - cfg_.gamma) : -std::numeric_limits<float>::infinity();
  const float clip_hi = cfg_.clip_return ? 0.0f : std::numeric_limits<float>::infinity();
  double critic_loss = 0.0, q_pi_sum = 0.0, l2 = 0.0;
  for (uint32_t b = 0; b < n; ++b) {
    float q = 0.0f, qpi = 0.0f, tq = 0.0f;
    for (uint32_t j = 0; j < P; ++j) {
      const float *out = critic_.output(j, w.critic_tr);
      q += out[b];
      qpi += out[n + b];
      tq += w.target_critic_out[j * w.B + b];
    }
    q /= float(P);
    qpi /= float(P);
    tq /= float(P);
    // No bootstrap past a terminal state; with done = 0 the factor is gamma exactly.
    const float y = std::clamp(batch.r[b] + cfg_.gamma * (1.0f - batch.done[b]) * tq, clip_lo, clip_hi);
    w.q[b] = q;
    w.y[b] = y;
    critic_loss += double(y - q) * double(y - q);
    q_pi_sum += qpi;
  }
  const float inv_max_u = 1.0f / cfg_.max_u;
  for (size_t k = 0; k < size_t(A) * n; ++k) l2 += double(w.ubar[k] * inv_max_u) * double(w.ubar[k] * inv_max_u);
  Losses losses;
  losses.critic = float(critic_loss / n);
  losses.actor = float(-q_pi_sum / n + cfg_.action_l2 * l2 / (double(n) * A));
  return losses;
}

// d critic_loss / d Q_j = -2 (y - Q) / (n P) for each critic; d actor_loss / d Qpi_j = -1 / (n P), from the y
// and Q of the last losses_from_forward().
void Learner::loss_output_gradients(uint32_t n) {
  Work &w = *w_;
  const uint32_t P = cfg_.critics;
  for (uint32_t b = 0; b < n; ++b) {
    w.critic_dout[b] = -2.0f * (w.y[b] - w.q[b]) / (float(n) * float(P));
    w.critic_dout[n + b] = -1.0f / (float(n) * float(P));
  }
}

Losses Learner::compute_gradients(const Batch &batch) { return gradients(batch, AdamStep::kLater); }

Losses Learner::gradients(const Batch &batch, AdamStep adam) {
  // kInEachTask: apply each member's Adam step in the task that finishes its gradient, while it is in cache.
  // Only without a collective (gradients must be all-reduced first); element-wise, so the bits are the same.
  const bool step = adam == AdamStep::kInEachTask;
  Work &w = *w_;
  const float a_critic = step ? critic_adam_.begin_step() : 0.0f;
  const float a_actor = step ? actor_adam_.begin_step() : 0.0f;
  prepare_inputs(batch);
  forward_all(batch.n);
  const Losses losses = losses_from_forward(batch);
  loss_output_gradients(batch.n);
  const uint32_t n = batch.n, A = env_.action_dim, D = cfg_.actors, P = cfg_.critics;
  const uint32_t Ia = env_.obs_dim + env_.goal_dim;
  const size_t stride = size_t(A) * w.B;
  const float max_u = cfg_.max_u, inv_max_u = 1.0f / max_u;
  const float l2_scale = 2.0f * cfg_.action_l2 / (max_u * max_u * float(n) * float(A));
  std::atomic<uint32_t> du_left{P};
  std::atomic<bool> du_ready{false};
  for (uint32_t j = 0; j < P; ++j) w.critic_passes[j].store(0, std::memory_order_relaxed);
  // Each critic's second finished pass steps it (its parameters are read by both).
  auto critic_pass_done = [&](uint32_t j) {
    if (w.critic_passes[j].fetch_add(1, std::memory_order_acq_rel) == 1 && step)
      critic_adam_.apply(critic_p_.data(), critic_g_.data(), j * critic_.member_size(), (j + 1) * critic_.member_size(),
                         a_critic);
  };
  // d actor_loss / d mean action: summed over critics in order, plus the L2 term; by the last critic to finish.
  auto mean_action_grad = [&] {
    for (uint32_t b = 0; b < n; ++b)
      for (uint32_t k = 0; k < A; ++k) {
        float s = 0.0f;
        for (uint32_t j = 0; j < P; ++j) s += w.critic_du[j * stride + size_t(b) * A + k];
        w.dubar[size_t(b) * A + k] = s * inv_max_u + l2_scale * w.ubar[size_t(b) * A + k];
      }
  };
  // Tasks in claim order: the actor-loss pass of every critic (input gradients wrt the action only), the
  // critic-loss pass of every critic (parameter gradients), then the actors, which wait for the mean action's
  // gradient. A thread reaches an actor only when every critic pass has been claimed, so nothing waits forever.
  pool_.run(size_t(2 * P + D), [&](size_t task) {
    if (task < 2 * P) {
      const uint32_t j = uint32_t(task % P);
      Backward bw;
      if (task < P) {
        bw.col0 = n;
        bw.ncols = n;
        bw.dout = w.critic_dout.data() + n;
        bw.dx = w.critic_du.data() + j * stride;
        bw.dx_row0 = Ia;
        bw.dx_rows = A;
      } else {
        bw.col0 = 0;
        bw.ncols = n;
        bw.dout = w.critic_dout.data();
        bw.grad = critic_g_.data() + j * critic_.member_size();
      }
      critic_.backward(j, critic_p_.data(), w.critic_in.data(), w.critic_tr, bw);
      if (task < P && du_left.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        mean_action_grad();
        du_ready.store(true, std::memory_order_release);
      }
      critic_pass_done(j);
      return;
    }
    // Actors: mean action = (1/D) sum_i max_u tanh(z_i), so dL/dz_i = dL/dubar / D * (max_u - pi_i^2 / max_u).
    const uint32_t i = uint32_t(task - 2 * P);
    spin_until(du_ready);
    const float *pi = w.pi.data() + i * stride;
    float *dz = w.actor_dout.data() + i * stride;
    for (size_t k = 0; k < size_t(A) * n; ++k) dz[k] = w.dubar[k] / float(D) * (max_u - pi[k] * pi[k] * inv_max_u);
    Backward bw;
    bw.ncols = n;
    bw.dout = dz;
    bw.grad = actor_g_.data() + i * actor_.member_size();
    actor_.backward(i, actor_p_.data(), w.actor_in.data(), w.actor_tr, bw);
    if (step)
      actor_adam_.apply(actor_p_.data(), actor_g_.data(), i * actor_.member_size(), (i + 1) * actor_.member_size(),
                        a_actor);
  });
  return losses;
}

Losses Learner::train_batch(const Batch &batch) {
  Losses losses;
  if (!collective_) {
    losses = gradients(batch, AdamStep::kInEachTask);
  } else {
    losses = gradients(batch, AdamStep::kLater);
    allreduce(critic_g_);
    allreduce(actor_g_);
    critic_adam_.update(critic_p_.data(), critic_g_.data(), &pool_);
    actor_adam_.update(actor_p_.data(), actor_g_.data(), &pool_);
  }
  ++updates_;
  critic_loss_sum_ += losses.critic;
  actor_loss_sum_ += losses.actor;
  ++loss_count_;
  return losses;
}

Losses Learner::take_mean_losses() {
  Losses losses;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  losses.critic = loss_count_ ? float(critic_loss_sum_ / double(loss_count_)) : nan;
  losses.actor = loss_count_ ? float(actor_loss_sum_ / double(loss_count_)) : nan;
  critic_loss_sum_ = actor_loss_sum_ = 0.0;
  loss_count_ = 0;
  return losses;
}

// ------------------------------------------------------------------------------------------------------
// The probe

Losses LearnerProbe::evaluate(const Batch &batch) {
  l_.prepare_inputs(batch);
  l_.forward_all(batch.n);
  return l_.losses_from_forward(batch);
}

float LearnerProbe::actor_loss_at(const Batch &batch, const float *u) {
  Learner::Work &w = *l_.w_;
  l_.prepare_inputs(batch);
  const uint32_t n = batch.n, A = l_.env_.action_dim, P = l_.cfg_.critics;
  const size_t Ia = l_.env_.obs_dim + l_.env_.goal_dim, Ic = Ia + A;
  const float inv_max_u = 1.0f / l_.cfg_.max_u;
  double l2 = 0.0, qsum = 0.0;
  for (uint32_t b = 0; b < n; ++b)
    for (uint32_t k = 0; k < A; ++k) {
      const float v = u[size_t(b) * A + k] * inv_max_u;
      w.critic_in[(n + b) * Ic + Ia + k] = v;
      l2 += double(v) * v;
    }
  for (uint32_t j = 0; j < P; ++j) l_.critic_.forward(j, l_.critic_p_.data(), w.critic_in.data(), n, n, w.critic_tr);
  for (uint32_t b = 0; b < n; ++b) {
    float qpi = 0.0f;
    for (uint32_t j = 0; j < P; ++j) qpi += l_.critic_.output(j, w.critic_tr)[n + b];
    qsum += qpi / float(P);
  }
  return float(-qsum / n + l_.cfg_.action_l2 * l2 / (double(n) * A));
}

const AlignedFloats &LearnerProbe::mean_action_grad() const { return l_.w_->dubar; }

}  // namespace aacher::learning
