#include "aacher/learning/learner.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "bytes.hpp"

namespace aacher::learning {

namespace {

MlpShape actor_shape(const LearnerConfig &c, const EnvShape &e) {
  return MlpShape{e.obs_dim + e.goal_dim, e.action_dim, c.hidden, c.layernorm};
}
MlpShape critic_shape(const LearnerConfig &c, const EnvShape &e) {
  return MlpShape{e.obs_dim + e.goal_dim + e.action_dim, 1, c.hidden, c.layernorm};
}

// Distinct streams from one seed.
uint64_t stream_seed(uint64_t seed, uint64_t stream) { return seed * 0x9E3779B97F4A7C15ull + stream * 0xD1B54A32D192ED03ull; }

std::string ensemble_name(uint32_t a, uint32_t c) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "A%uC%u", a, c);
  return buf;
}

}  // namespace

Learner::Learner(std::string agent_id, const LearnerConfig &config, const EnvShape &env,
                 const aacher_goal_reward *reward, uint64_t seed, const aacher_collective *collective)
    : agent_id_(std::move(agent_id)),
      cfg_(config),
      env_(env),
      reward_(reward),
      collective_(collective),
      pool_(std::max(1u, config.threads)),
      actor_(std::max(1u, config.actors), actor_shape(config, env)),
      critic_(std::max(1u, config.critics), critic_shape(config, env)),
      init_rng_(stream_seed(seed, 1)),
      explore_rng_(stream_seed(seed, 2)),
      replay_rng_(stream_seed(seed, 3)) {
  if (cfg_.actors == 0 || cfg_.critics == 0) throw std::invalid_argument("actors and critics must be >= 1");
  if (env_.obs_dim == 0 || env_.goal_dim == 0 || env_.action_dim == 0)
    throw std::invalid_argument("obs_dim, goal_dim and action_dim must be positive");
  if (env_.max_episode_steps == 0) throw std::invalid_argument("max_episode_steps must be positive");
  if (env_.action_low.size() != env_.action_dim || env_.action_high.size() != env_.action_dim)
    throw std::invalid_argument("action bounds must have action_dim values");
  if (!reward_ || !reward_->compute_reward) throw std::invalid_argument("a goal reward function is required");
  if (reward_->goal_dim != env_.goal_dim)
    throw std::invalid_argument("the reward function's goal_dim (" + std::to_string(reward_->goal_dim) +
                                ") differs from the env's (" + std::to_string(env_.goal_dim) + ")");
  if (cfg_.batch_size == 0) throw std::invalid_argument("batch_size must be positive");
  if (!(cfg_.max_u > 0.0f)) throw std::invalid_argument("max_u must be positive");
  if (!(cfg_.gamma > 0.0f && cfg_.gamma < 1.0f)) throw std::invalid_argument("gamma must be in (0, 1)");

  actor_p_.resize(actor_.size());
  critic_p_.resize(critic_.size());
  actor_.init(actor_p_.data(), init_rng_);
  critic_.init(critic_p_.data(), init_rng_);
  if (collective_) {  // every worker starts from rank 0's networks
    if (collective_->broadcast(collective_, actor_p_.data(), actor_p_.size() * sizeof(float)) != AACHER_OK ||
        collective_->broadcast(collective_, critic_p_.data(), critic_p_.size() * sizeof(float)) != AACHER_OK)
      throw std::runtime_error("broadcast of the initial parameters failed");
  }
  actor_tp_ = actor_p_;
  critic_tp_ = critic_p_;
  actor_g_.assign(actor_p_.size(), 0.0f);
  critic_g_.assign(critic_p_.size(), 0.0f);
  actor_adam_.lr = cfg_.actor_lr;
  critic_adam_.lr = cfg_.critic_lr;
  actor_adam_.resize(actor_p_.size());
  critic_adam_.resize(critic_p_.size());
  o_stats_ = Normaliser(env_.obs_dim, cfg_.norm_eps, cfg_.norm_clip);
  g_stats_ = Normaliser(env_.goal_dim, cfg_.norm_eps, cfg_.norm_clip);
  replay_ = std::make_unique<Replay>(env_.obs_dim, env_.goal_dim, env_.action_dim, env_.max_episode_steps,
                                     cfg_.buffer_size);

  B_ = cfg_.batch_size;
  const uint32_t O = env_.obs_dim, G = env_.goal_dim, A = env_.action_dim;
  const size_t Ia = O + G, Ic = O + G + A;
  batch_.resize(B_, O, G, A);
  actor_in_.assign(Ia * B_, 0.0f);
  actor_in2_.assign(Ia * B_, 0.0f);
  critic_in_.assign(Ic * 2 * B_, 0.0f);
  target_critic_in_.assign(Ic * B_, 0.0f);
  actor_tr_ = actor_.make_trace(B_);
  target_actor_tr_ = actor_.make_trace(B_);
  critic_tr_ = critic_.make_trace(2 * B_);
  target_critic_tr_ = critic_.make_trace(B_);
  pi_.assign(size_t(cfg_.actors) * A * B_, 0.0f);
  target_pi_.assign(size_t(cfg_.actors) * A * B_, 0.0f);
  ubar_.assign(size_t(A) * B_, 0.0f);
  target_ubar_.assign(size_t(A) * B_, 0.0f);
  q_.assign(B_, 0.0f);
  y_.assign(B_, 0.0f);
  critic_dout_.assign(2 * size_t(B_), 0.0f);
  actor_dout_.assign(size_t(cfg_.actors) * A * B_, 0.0f);
  critic_dx_.assign(size_t(cfg_.critics) * Ic * B_, 0.0f);
  dubar_row_.assign(size_t(A) * B_, 0.0f);
  norm_batch_.resize(env_.max_episode_steps, O, G, A);
}

Learner::~Learner() = default;

void Learner::normalise_og(const float *o, const float *g, float *dst) const {
  // Raw clip first (baselines' _preprocess_og), then normalise in place (element-wise, so in place is safe).
  const uint32_t O = env_.obs_dim, G = env_.goal_dim;
  const float c = cfg_.clip_obs;
  for (uint32_t i = 0; i < O; ++i) dst[i] = std::clamp(o[i], -c, c);
  for (uint32_t i = 0; i < G; ++i) dst[O + i] = std::clamp(g[i], -c, c);
  o_stats_.normalise(dst, dst);
  g_stats_.normalise(dst + O, dst + O);
}

void Learner::allreduce(AlignedFloats &v) const {
  if (!collective_) return;
  if (collective_->allreduce_sum_f32(collective_, v.data(), v.size()) != AACHER_OK)
    throw std::runtime_error("gradient all-reduce failed");
  if (cfg_.grad_mean && collective_->size > 1) {
    const float s = 1.0f / float(collective_->size);
    for (float &x : v) x *= s;
  }
}

// ------------------------------------------------------------------------------------------------------
// Acting

void Learner::act(uint32_t n, const float *obs, const float *goal, bool explore, float *action, float *q) {
  if (n == 0) return;
  const uint32_t O = env_.obs_dim, G = env_.goal_dim, A = env_.action_dim;
  const size_t Ia = O + G, Ic = O + G + A;
  const uint32_t D = cfg_.actors, P = cfg_.critics;
  if (n > act_cap_) {  // grows to the largest n seen, then stays
    act_cap_ = n;
    act_in_.assign(Ia * n, 0.0f);
    act_cin_.assign(Ic * n, 0.0f);
    act_u_.assign(size_t(A) * n, 0.0f);
    act_actor_tr_ = actor_.make_trace(n);
    act_critic_tr_ = critic_.make_trace(n);
  }
  for (uint32_t b = 0; b < n; ++b) normalise_og(obs + size_t(b) * O, goal + size_t(b) * G, &act_in_[b * Ia]);
  pool_.run(D, [&](size_t i) { actor_.forward(uint32_t(i), actor_p_.data(), act_in_.data(), n, act_actor_tr_); });
  const float mu = cfg_.max_u;
  std::fill(act_u_.begin(), act_u_.begin() + size_t(A) * n, 0.0f);
  for (uint32_t i = 0; i < D; ++i) {
    const float *out = actor_.output(i, act_actor_tr_);
    for (size_t k = 0; k < size_t(A) * n; ++k) act_u_[k] += mu * std::tanh(out[k]);
  }
  for (size_t k = 0; k < size_t(A) * n; ++k) act_u_[k] /= float(D);
  for (uint32_t b = 0; b < n; ++b) {
    float *u = &act_u_[size_t(b) * A];
    if (explore) {
      for (uint32_t k = 0; k < A; ++k) u[k] = std::clamp(u[k] + cfg_.noise_eps * mu * explore_rng_.normal(), -mu, mu);
      if (explore_rng_.uniform() < cfg_.random_eps)
        for (uint32_t k = 0; k < A; ++k) u[k] = explore_rng_.uniform(-mu, mu);
    }
    for (uint32_t k = 0; k < A; ++k) {
      u[k] = std::clamp(u[k], env_.action_low[k], env_.action_high[k]);
      action[size_t(b) * A + k] = u[k];
    }
  }
  if (!q) return;
  for (uint32_t b = 0; b < n; ++b) {
    std::copy_n(&act_in_[b * Ia], Ia, &act_cin_[b * Ic]);
    for (uint32_t k = 0; k < A; ++k) act_cin_[b * Ic + Ia + k] = act_u_[size_t(b) * A + k] / mu;
  }
  pool_.run(P, [&](size_t j) { critic_.forward(uint32_t(j), critic_p_.data(), act_cin_.data(), n, act_critic_tr_); });
  for (uint32_t b = 0; b < n; ++b) {
    float s = 0.0f;
    for (uint32_t j = 0; j < P; ++j) s += critic_.output(j, act_critic_tr_)[b];
    q[b] = s / float(P);
  }
}

// ------------------------------------------------------------------------------------------------------
// Storing

void Learner::store_episodes(uint32_t n, const aacher_episode *episodes) {
  const uint32_t O = env_.obs_dim, G = env_.goal_dim;
  const float c = cfg_.clip_obs;
  for (uint32_t e = 0; e < n; ++e) {
    const uint32_t slot = replay_->store(episodes[e]);
    // The normaliser sees the same HER-relabelled distribution training does (baselines' _update_normalizer).
    const uint32_t T = episodes[e].steps;
    replay_->sample(replay_rng_, T, future_p(), reward_, norm_batch_, slot);
    for (size_t k = 0; k < size_t(T) * O; ++k) norm_batch_.o[k] = std::clamp(norm_batch_.o[k], -c, c);
    for (size_t k = 0; k < size_t(T) * G; ++k) norm_batch_.g[k] = std::clamp(norm_batch_.g[k], -c, c);
    o_stats_.add(norm_batch_.o.data(), T);
    g_stats_.add(norm_batch_.g.data(), T);
  }
  o_stats_.recompute(collective_);
  g_stats_.recompute(collective_);
}

// ------------------------------------------------------------------------------------------------------
// Training

void Learner::sample_batch(Batch &out) {
  if (out.n != B_) out.resize(B_, env_.obs_dim, env_.goal_dim, env_.action_dim);
  replay_->sample(replay_rng_, B_, future_p(), reward_, out);
}

void Learner::train(uint32_t batches) {
  for (uint32_t k = 0; k < batches; ++k) {
    sample_batch(batch_);
    train_batch(batch_);
  }
}

void Learner::update_targets() {
  polyak_update(actor_tp_.data(), actor_p_.data(), actor_p_.size(), cfg_.polyak, &pool_);
  polyak_update(critic_tp_.data(), critic_p_.data(), critic_p_.size(), cfg_.polyak, &pool_);
}

void Learner::prepare_inputs(const Batch &batch) {
  const uint32_t n = batch.n;
  if (n == 0 || n > B_) throw std::invalid_argument("batch rows must be in 1..batch_size");
  const uint32_t O = env_.obs_dim, G = env_.goal_dim, A = env_.action_dim;
  const size_t Ia = O + G, Ic = O + G + A;
  const float inv_mu = 1.0f / cfg_.max_u;
  for (uint32_t b = 0; b < n; ++b) {
    float *a1 = &actor_in_[b * Ia], *a2 = &actor_in2_[b * Ia];
    normalise_og(&batch.o[size_t(b) * O], &batch.g[size_t(b) * G], a1);
    normalise_og(&batch.o2[size_t(b) * O], &batch.g[size_t(b) * G], a2);
    float *c1 = &critic_in_[b * Ic], *c2 = &critic_in_[(n + b) * Ic], *t = &target_critic_in_[b * Ic];
    std::copy_n(a1, Ia, c1);
    std::copy_n(a1, Ia, c2);
    std::copy_n(a2, Ia, t);
    for (uint32_t k = 0; k < A; ++k) c1[Ia + k] = batch.u[size_t(b) * A + k] * inv_mu;
  }
}

void Learner::forward_all(const Batch &batch, bool need_targets) {
  const uint32_t n = batch.n, A = env_.action_dim, D = cfg_.actors, P = cfg_.critics;
  const size_t Ia = env_.obs_dim + env_.goal_dim, Ic = Ia + A;
  const float mu = cfg_.max_u;
  const size_t stride = size_t(A) * B_;
  // Actors and target actors.
  pool_.run(need_targets ? 2 * D : D, [&](size_t task) {
    const bool target = task >= D;
    const uint32_t i = uint32_t(target ? task - D : task);
    EnsembleMlp::Trace &tr = target ? target_actor_tr_ : actor_tr_;
    actor_.forward(i, (target ? actor_tp_ : actor_p_).data(), (target ? actor_in2_ : actor_in_).data(), n, tr);
    const float *out = actor_.output(i, tr);
    float *pi = (target ? target_pi_ : pi_).data() + i * stride;
    for (size_t k = 0; k < size_t(A) * n; ++k) pi[k] = mu * std::tanh(out[k]);
  });
  // Mean actions, summed in actor order.
  auto mean_of = [&](const AlignedFloats &pis, AlignedFloats &ubar) {
    std::copy_n(pis.data(), size_t(A) * n, ubar.data());
    for (uint32_t i = 1; i < D; ++i)
      for (size_t k = 0; k < size_t(A) * n; ++k) ubar[k] += pis[i * stride + k];
    for (size_t k = 0; k < size_t(A) * n; ++k) ubar[k] /= float(D);
  };
  mean_of(pi_, ubar_);
  if (need_targets) mean_of(target_pi_, target_ubar_);
  for (uint32_t b = 0; b < n; ++b)
    for (uint32_t k = 0; k < A; ++k) {
      critic_in_[(n + b) * Ic + Ia + k] = ubar_[size_t(b) * A + k] / mu;
      if (need_targets) target_critic_in_[b * Ic + Ia + k] = target_ubar_[size_t(b) * A + k] / mu;
    }
  // Critics on [(o, g, u) | (o, g, mean mu)] in one 2n-column pass, and the target critics.
  pool_.run(need_targets ? 2 * P : P, [&](size_t task) {
    if (task < P)
      critic_.forward(uint32_t(task), critic_p_.data(), critic_in_.data(), 2 * n, critic_tr_);
    else
      critic_.forward(uint32_t(task - P), critic_tp_.data(), target_critic_in_.data(), n, target_critic_tr_);
  });
}

Losses Learner::losses_from_forward(const Batch &batch, bool fill_douts) {
  const uint32_t n = batch.n, A = env_.action_dim, P = cfg_.critics;
  const float clip_lo = cfg_.clip_return ? -1.0f / (1.0f - cfg_.gamma) : -std::numeric_limits<float>::infinity();
  const float clip_hi = cfg_.clip_return ? 0.0f : std::numeric_limits<float>::infinity();
  double critic_loss = 0.0, q_pi_sum = 0.0, l2 = 0.0;
  for (uint32_t b = 0; b < n; ++b) {
    float q = 0.0f, qpi = 0.0f, tq = 0.0f;
    for (uint32_t j = 0; j < P; ++j) {
      const float *out = critic_.output(j, critic_tr_);
      q += out[b];
      qpi += out[n + b];
      tq += critic_.output(j, target_critic_tr_)[b];
    }
    q /= float(P);
    qpi /= float(P);
    tq /= float(P);
    const float y = std::clamp(batch.r[b] + cfg_.gamma * tq, clip_lo, clip_hi);
    q_[b] = q;
    y_[b] = y;
    critic_loss += double(y - q) * double(y - q);
    q_pi_sum += qpi;
  }
  const float inv_mu = 1.0f / cfg_.max_u;
  for (size_t k = 0; k < size_t(A) * n; ++k) l2 += double(ubar_[k] * inv_mu) * double(ubar_[k] * inv_mu);
  Losses L;
  L.critic = float(critic_loss / n);
  L.actor = float(-q_pi_sum / n + cfg_.action_l2 * l2 / (double(n) * A));
  if (fill_douts) {
    // d critic_loss / d Q_j = -2 (y - Q) / (n P) for each critic; d actor_loss / d Qpi_j = -1 / (n P).
    for (uint32_t b = 0; b < n; ++b) {
      critic_dout_[b] = -2.0f * (y_[b] - q_[b]) / (float(n) * float(P));
      critic_dout_[n + b] = -1.0f / (float(n) * float(P));
    }
  }
  return L;
}

Losses Learner::evaluate(const Batch &batch) {
  prepare_inputs(batch);
  forward_all(batch, true);
  return losses_from_forward(batch, false);
}

float Learner::actor_loss_at(const Batch &batch, const float *u) {
  prepare_inputs(batch);
  const uint32_t n = batch.n, A = env_.action_dim, P = cfg_.critics;
  const size_t Ia = env_.obs_dim + env_.goal_dim, Ic = Ia + A;
  const float inv_mu = 1.0f / cfg_.max_u;
  double l2 = 0.0, qsum = 0.0;
  for (uint32_t b = 0; b < n; ++b)
    for (uint32_t k = 0; k < A; ++k) {
      const float v = u[size_t(b) * A + k] * inv_mu;
      critic_in_[(n + b) * Ic + Ia + k] = v;
      l2 += double(v) * v;
    }
  pool_.run(P, [&](size_t j) { critic_.forward(uint32_t(j), critic_p_.data(), critic_in_.data(), 2 * n, critic_tr_); });
  for (uint32_t b = 0; b < n; ++b) {
    float qpi = 0.0f;
    for (uint32_t j = 0; j < P; ++j) qpi += critic_.output(j, critic_tr_)[n + b];
    qsum += qpi / float(P);
  }
  return float(-qsum / n + cfg_.action_l2 * l2 / (double(n) * A));
}

Losses Learner::compute_gradients(const Batch &batch) { return gradients(batch, false); }

Losses Learner::gradients(const Batch &batch, bool step) {
  // step: apply each member's Adam step in the task that computed its gradient, while it is in cache. Only
  // without a collective (gradients must be all-reduced first); elementwise, so the bits are the same.
  const float a_critic = step ? critic_adam_.begin_step() : 0.0f;
  const float a_actor = step ? actor_adam_.begin_step() : 0.0f;
  prepare_inputs(batch);
  forward_all(batch, true);
  const Losses L = losses_from_forward(batch, true);
  const uint32_t n = batch.n, A = env_.action_dim, D = cfg_.actors, P = cfg_.critics;
  const size_t Ia = env_.obs_dim + env_.goal_dim, Ic = Ia + A;
  const size_t stride = size_t(A) * B_;
  // Critics: weight gradients from the critic loss (first n columns), input gradients from the actor loss
  // (last n columns; no weight gradient, so the actor loss does not train the critics).
  pool_.run(P, [&](size_t j) {
    const uint32_t m = uint32_t(j);
    critic_.backward(m, critic_p_.data(), critic_in_.data(), critic_tr_, 0, n, critic_dout_.data(),
                     critic_g_.data() + m * critic_.member_size(), nullptr);
    critic_.backward(m, critic_p_.data(), critic_in_.data(), critic_tr_, n, n, critic_dout_.data() + n, nullptr,
                     critic_dx_.data() + m * Ic * B_);
    if (step)  // member m's parameters are not read again in this update
      critic_adam_.apply(critic_p_.data(), critic_g_.data(), m * critic_.member_size(),
                         (m + 1) * critic_.member_size(), a_critic);
  });
  // d actor_loss / d mean action, summed over critics in order, plus the L2 term.
  const float mu = cfg_.max_u, inv_mu = 1.0f / mu;
  const float l2_scale = 2.0f * cfg_.action_l2 / (mu * mu * float(n) * float(A));
  for (uint32_t b = 0; b < n; ++b)
    for (uint32_t k = 0; k < A; ++k) {
      float s = 0.0f;
      for (uint32_t j = 0; j < P; ++j) s += critic_dx_[j * Ic * B_ + b * Ic + Ia + k];
      dubar_row_[size_t(b) * A + k] = s * inv_mu + l2_scale * ubar_[size_t(b) * A + k];
    }
  // Actors: mean action = (1/D) sum_i max_u tanh(z_i), so dL/dz_i = dL/dubar / D * (max_u - pi_i^2 / max_u).
  pool_.run(D, [&](size_t task) {
    const uint32_t i = uint32_t(task);
    const float *pi = pi_.data() + i * stride;
    float *dz = actor_dout_.data() + i * stride;
    for (size_t k = 0; k < size_t(A) * n; ++k) dz[k] = dubar_row_[k] / float(D) * (mu - pi[k] * pi[k] * inv_mu);
    actor_.backward(i, actor_p_.data(), actor_in_.data(), actor_tr_, 0, n, dz,
                    actor_g_.data() + i * actor_.member_size(), nullptr);
    if (step)
      actor_adam_.apply(actor_p_.data(), actor_g_.data(), i * actor_.member_size(), (i + 1) * actor_.member_size(),
                        a_actor);
  });
  return L;
}

Losses Learner::train_batch(const Batch &batch) {
  Losses L;
  if (!collective_) {
    L = gradients(batch, true);
  } else {
    L = gradients(batch, false);
    allreduce(critic_g_);
    allreduce(actor_g_);
    critic_adam_.update(critic_p_.data(), critic_g_.data(), &pool_);
    actor_adam_.update(actor_p_.data(), actor_g_.data(), &pool_);
  }
  ++updates_;
  critic_loss_sum_ += L.critic;
  actor_loss_sum_ += L.actor;
  ++loss_count_;
  return L;
}

Losses Learner::take_mean_losses() {
  Losses L;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  L.critic = loss_count_ ? float(critic_loss_sum_ / double(loss_count_)) : nan;
  L.actor = loss_count_ ? float(actor_loss_sum_ / double(loss_count_)) : nan;
  critic_loss_sum_ = actor_loss_sum_ = 0.0;
  loss_count_ = 0;
  return L;
}

// ------------------------------------------------------------------------------------------------------
// Checkpoints. Format version 1, native little-endian:
//   "AACHERCK" (8 bytes) | u32 version | u64 file size
//   header: string agent_id | u32 actors | u32 critics | u32 layernorm | u32[] hidden | u32 obs_dim |
//           u32 goal_dim | u32 action_dim | u32 max_episode_steps | string env_id | u32 flags (1 = replay)
//   payload: f32[] actor, critic, target actor, target critic params | f32[] actor adam m, v | u64 step |
//            f32[] critic adam m, v | u64 step | obs normaliser f64[] sum, sumsq, f64 count | goal normaliser
//            likewise | u64[4] x 3 rng states (init, explore, replay) | u64 updates | [replay block]
//   u64 FNV-1a of every byte before it.
// Arrays are u64 count + values; strings are u64 length + bytes.

namespace {
constexpr char kMagic[8] = {'A', 'A', 'C', 'H', 'E', 'R', 'C', 'K'};
constexpr uint32_t kVersion = 1;

std::vector<uint8_t> read_file(const std::string &path) {
  FILE *f = std::fopen(path.c_str(), "rb");
  if (!f) throw std::runtime_error("cannot open checkpoint '" + path + "': " + std::strerror(errno));
  std::vector<uint8_t> data;
  uint8_t buf[1 << 16];
  size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) data.insert(data.end(), buf, buf + got);
  const bool err = std::ferror(f);
  std::fclose(f);
  if (err) throw std::runtime_error("cannot read checkpoint '" + path + "'");
  return data;
}

void write_atomically(const std::string &path, const std::vector<uint8_t> &data) {
  const std::string tmp = path + ".tmp";
  FILE *f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write checkpoint '" + tmp + "': " + std::strerror(errno));
  const bool ok = std::fwrite(data.data(), 1, data.size(), f) == data.size() && std::fflush(f) == 0 &&
                  ::fsync(fileno(f)) == 0;
  if (std::fclose(f) != 0 || !ok) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write checkpoint '" + tmp + "': " + std::strerror(errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot rename '" + tmp + "' to '" + path + "': " + std::strerror(errno));
  }
  // Make the rename itself durable.
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    (void)::fsync(fd);
    ::close(fd);
  }
}
}  // namespace

void Learner::save(const std::string &path, bool with_replay) const {
  std::vector<uint8_t> out;
  bytes::put_bytes(out, kMagic, 8);
  bytes::put<uint32_t>(out, kVersion);
  const size_t size_at = out.size();
  bytes::put<uint64_t>(out, 0);  // patched below
  bytes::put_string(out, agent_id_);
  bytes::put<uint32_t>(out, cfg_.actors);
  bytes::put<uint32_t>(out, cfg_.critics);
  bytes::put<uint32_t>(out, cfg_.layernorm ? 1u : 0u);
  bytes::put_array(out, cfg_.hidden.data(), cfg_.hidden.size());
  bytes::put<uint32_t>(out, env_.obs_dim);
  bytes::put<uint32_t>(out, env_.goal_dim);
  bytes::put<uint32_t>(out, env_.action_dim);
  bytes::put<uint32_t>(out, env_.max_episode_steps);
  bytes::put_string(out, env_.env_id);
  bytes::put<uint32_t>(out, with_replay ? 1u : 0u);
  for (const auto *v : {&actor_p_, &critic_p_, &actor_tp_, &critic_tp_}) bytes::put_array(out, v->data(), v->size());
  for (const Adam *a : {&actor_adam_, &critic_adam_}) {
    bytes::put_array(out, a->m.data(), a->m.size());
    bytes::put_array(out, a->v.data(), a->v.size());
    bytes::put<uint64_t>(out, a->step);
  }
  for (const Normaliser *s : {&o_stats_, &g_stats_}) {
    bytes::put_array(out, s->sum.data(), s->sum.size());
    bytes::put_array(out, s->sumsq.data(), s->sumsq.size());
    bytes::put<double>(out, s->count);
  }
  for (const Rng *r : {&init_rng_, &explore_rng_, &replay_rng_})
    for (uint64_t w : r->state) bytes::put<uint64_t>(out, w);
  bytes::put<uint64_t>(out, updates_);
  if (with_replay) replay_->serialise(out);
  const uint64_t total = out.size() + sizeof(uint64_t);
  std::memcpy(out.data() + size_at, &total, sizeof total);
  bytes::put<uint64_t>(out, bytes::fnv1a64(out.data(), out.size()));
  write_atomically(path, out);
}

void Learner::load(const std::string &path) {
  const std::vector<uint8_t> data = read_file(path);
  auto refuse = [&](const std::string &why) { throw std::runtime_error("checkpoint '" + path + "' refused: " + why); };
  if (data.size() < 8 || std::memcmp(data.data(), kMagic, 8) != 0)
    refuse(data.size() < 8 ? "file is truncated" : "not an AACHER agent checkpoint (bad magic)");
  try {
    bytes::Reader r{data.data(), data.size(), 8};
    const uint32_t version = r.get<uint32_t>();
    if (version != kVersion)
      refuse("format version " + std::to_string(version) + ", this agent reads " + std::to_string(kVersion));
    const uint64_t total = r.get<uint64_t>();
    if (data.size() < total)
      refuse("file is truncated (" + std::to_string(data.size()) + " of " + std::to_string(total) + " bytes)");
    if (data.size() != total || total < 8 + 4 + 8 + 8)
      refuse("file is corrupted (size " + std::to_string(data.size()) + ", header says " + std::to_string(total) + ")");
    uint64_t sum;
    std::memcpy(&sum, data.data() + total - 8, 8);
    if (sum != bytes::fnv1a64(data.data(), total - 8)) refuse("file is corrupted (checksum mismatch)");
    r.size = total - 8;

    const std::string id = r.get_string();
    if (id != agent_id_) refuse("it was written by agent '" + id + "', this agent is '" + agent_id_ + "'");
    const uint32_t actors = r.get<uint32_t>(), critics = r.get<uint32_t>();
    if (actors != cfg_.actors || critics != cfg_.critics)
      refuse("ensemble size " + ensemble_name(actors, critics) + ", this agent is " +
             ensemble_name(cfg_.actors, cfg_.critics));
    const bool ln = r.get<uint32_t>() != 0;
    const std::vector<uint32_t> hidden = r.get_array<uint32_t>();
    if (ln != cfg_.layernorm || hidden != cfg_.hidden) refuse("another network shape (hidden layers or layernorm)");
    const uint32_t O = r.get<uint32_t>(), G = r.get<uint32_t>(), A = r.get<uint32_t>(), T = r.get<uint32_t>();
    const std::string env_id = r.get_string();
    if (O != env_.obs_dim || G != env_.goal_dim || A != env_.action_dim)
      refuse("env shape obs " + std::to_string(O) + " goal " + std::to_string(G) + " action " + std::to_string(A) +
             ", this agent has obs " + std::to_string(env_.obs_dim) + " goal " + std::to_string(env_.goal_dim) +
             " action " + std::to_string(env_.action_dim));
    if (env_id != env_.env_id) refuse("it was trained on env '" + env_id + "', this agent is set up for '" + env_.env_id + "'");
    const bool with_replay = r.get<uint32_t>() & 1u;
    if (with_replay && T != env_.max_episode_steps)
      refuse("its replay buffer holds episodes of " + std::to_string(T) + " steps, this env has " +
             std::to_string(env_.max_episode_steps));

    // Parse everything into copies, then commit, so a refusal leaves the learner unchanged.
    const size_t na = actor_p_.size(), nc = critic_p_.size();
    auto ap = r.get_array<float, AlignedFloats>(na), cp = r.get_array<float, AlignedFloats>(nc),
         atp = r.get_array<float, AlignedFloats>(na), ctp = r.get_array<float, AlignedFloats>(nc);
    Adam aa = actor_adam_, ca = critic_adam_;
    for (auto [adam, n] : {std::pair<Adam *, size_t>{&aa, na}, {&ca, nc}}) {
      adam->m = r.get_array<float, AlignedFloats>(n);
      adam->v = r.get_array<float, AlignedFloats>(n);
      adam->step = r.get<uint64_t>();
    }
    Normaliser os = o_stats_, gs = g_stats_;
    for (Normaliser *s : {&os, &gs}) {
      s->sum = r.get_array<double>(s->dim());
      s->sumsq = r.get_array<double>(s->dim());
      s->count = r.get<double>();
      s->refresh();
    }
    Rng rngs[3];
    for (Rng &g : rngs)
      for (uint64_t &w : g.state) w = r.get<uint64_t>();
    const uint64_t updates = r.get<uint64_t>();
    std::unique_ptr<Replay> replay;
    if (with_replay) {
      replay = std::make_unique<Replay>(O, G, A, env_.max_episode_steps, cfg_.buffer_size);
      size_t pos = r.pos;
      replay->deserialise(data.data(), r.size, pos);
      r.pos = pos;
    }
    if (r.pos != r.size) refuse("file is corrupted (" + std::to_string(r.size - r.pos) + " unread bytes)");

    actor_p_ = std::move(ap);
    critic_p_ = std::move(cp);
    actor_tp_ = std::move(atp);
    critic_tp_ = std::move(ctp);
    actor_adam_ = std::move(aa);
    critic_adam_ = std::move(ca);
    o_stats_ = std::move(os);
    g_stats_ = std::move(gs);
    init_rng_ = rngs[0];
    explore_rng_ = rngs[1];
    replay_rng_ = rngs[2];
    updates_ = updates;
    if (replay) replay_ = std::move(replay);
  } catch (const std::runtime_error &e) {
    const std::string msg = e.what();
    if (msg.rfind("checkpoint '", 0) == 0) throw;
    refuse(msg);
  }
}

}  // namespace aacher::learning
