#include "aacher/learning/learner.hpp"

#include "learner_work.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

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

// Adds the seconds of its life to *to.
class Timer {
 public:
  explicit Timer(double *to) : to_(to), start_(std::chrono::steady_clock::now()) {}
  ~Timer() { *to_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }

 private:
  double *to_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace

Learner::Learner(std::string agent_id, const LearnerConfig &config, const EnvShape &env,
                 const aacher_goal_reward *reward, uint64_t seed, const aacher_collective *collective)
    : agent_id_(std::move(agent_id)),
      cfg_(config),
      env_(env),
      reward_(reward),
      collective_(collective),
      pool_(std::max(1u, config.threads)),
      actor_(std::max(1u, config.actors), actor_shape(config, env), nullptr, config.matmul),
      critic_(std::max(1u, config.critics), critic_shape(config, env), nullptr, config.matmul),
      init_rng_(stream_seed(seed, 1)),
      explore_rng_(stream_seed(seed, 2)),
      replay_rng_(stream_seed(seed, 3)),
      w_(std::make_unique<Work>()) {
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

  Work &w = *w_;
  const uint32_t B = w.B = cfg_.batch_size;
  const uint32_t O = env_.obs_dim, G = env_.goal_dim, A = env_.action_dim;
  const size_t Ia = O + G, Ic = O + G + A;
  w.batch.resize(B, O, G, A);
  w.actor_in.assign(Ia * B, 0.0f);
  w.actor_in2.assign(Ia * B, 0.0f);
  w.critic_in.assign(Ic * 2 * B, 0.0f);
  w.target_critic_in.assign(Ic * B, 0.0f);
  w.actor_tr = actor_.make_trace(B);
  w.critic_tr = critic_.make_trace(2 * B);
  w.target_actor_out.assign(size_t(cfg_.actors) * A * B, 0.0f);
  w.target_critic_out.assign(size_t(cfg_.critics) * B, 0.0f);
  w.pi.assign(size_t(cfg_.actors) * A * B, 0.0f);
  w.target_pi.assign(size_t(cfg_.actors) * A * B, 0.0f);
  w.ubar.assign(size_t(A) * B, 0.0f);
  w.target_ubar.assign(size_t(A) * B, 0.0f);
  w.q.assign(B, 0.0f);
  w.y.assign(B, 0.0f);
  w.critic_dout.assign(2 * size_t(B), 0.0f);
  w.actor_dout.assign(size_t(cfg_.actors) * A * B, 0.0f);
  w.critic_du.assign(size_t(cfg_.critics) * A * B, 0.0f);
  w.dubar.assign(size_t(A) * B, 0.0f);
  w.critic_passes = std::make_unique<std::atomic<uint32_t>[]>(cfg_.critics);
  w.norm_batch.resize(env_.max_episode_steps, O, G, A);
}

Learner::~Learner() = default;

void Learner::normalise_og(const Normaliser &os, const Normaliser &gs, const float *o, const float *g,
                           float *dst) const {
  // Raw clip first (baselines' _preprocess_og), then normalise in place (element-wise, so in place is safe).
  const uint32_t O = env_.obs_dim, G = env_.goal_dim;
  const float c = cfg_.clip_obs;
  for (uint32_t i = 0; i < O; ++i) dst[i] = std::clamp(o[i], -c, c);
  for (uint32_t i = 0; i < G; ++i) dst[O + i] = std::clamp(g[i], -c, c);
  os.normalise(dst, dst);
  gs.normalise(dst + O, dst + O);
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

void Learner::grow(ActBuffers &b, uint32_t n) const {
  if (n <= b.cap) return;
  const size_t Ia = env_.obs_dim + env_.goal_dim, Ic = Ia + env_.action_dim;
  b.cap = n;
  b.in.assign(Ia * n, 0.0f);
  b.cin.assign(Ic * n, 0.0f);
  b.u.assign(size_t(env_.action_dim) * n, 0.0f);
  b.actor_out.assign(size_t(cfg_.actors) * env_.action_dim * n, 0.0f);
  b.critic_out.assign(size_t(cfg_.critics) * n, 0.0f);
}

void Learner::act_actors(const float *actors, const Normaliser &os, const Normaliser &gs, ActBuffers &b,
                         ThreadPool *pool, uint32_t n, const float *obs, const float *goal, bool explore,
                         float *action) {
  const uint32_t O = env_.obs_dim, G = env_.goal_dim, A = env_.action_dim;
  const size_t Ia = O + G;
  const uint32_t D = cfg_.actors;
  grow(b, n);
  for (uint32_t k = 0; k < n; ++k) normalise_og(os, gs, obs + size_t(k) * O, goal + size_t(k) * G, &b.in[k * Ia]);
  const size_t astride = size_t(A) * b.cap;
  auto infer = [&](size_t i) { actor_.infer(uint32_t(i), actors, b.in.data(), 0, n, &b.actor_out[i * astride]); };
  if (pool)
    pool->run(D, infer);
  else
    for (uint32_t i = 0; i < D; ++i) infer(i);
  const float max_u = cfg_.max_u;
  std::fill(b.u.begin(), b.u.begin() + size_t(A) * n, 0.0f);
  for (uint32_t i = 0; i < D; ++i) {
    const float *out = &b.actor_out[i * astride];
    for (size_t k = 0; k < size_t(A) * n; ++k) b.u[k] += max_u * std::tanh(out[k]);
  }
  for (size_t k = 0; k < size_t(A) * n; ++k) b.u[k] /= float(D);
  for (uint32_t s = 0; s < n; ++s) {
    float *u = &b.u[size_t(s) * A];
    if (explore) {
      for (uint32_t k = 0; k < A; ++k)
        u[k] = std::clamp(u[k] + cfg_.noise_eps * max_u * explore_rng_.normal(), -max_u, max_u);
      if (explore_rng_.uniform() < cfg_.random_eps)
        for (uint32_t k = 0; k < A; ++k) u[k] = explore_rng_.uniform(-max_u, max_u);
    }
    for (uint32_t k = 0; k < A; ++k) {
      u[k] = std::clamp(u[k], env_.action_low[k], env_.action_high[k]);
      action[size_t(s) * A + k] = u[k];
    }
  }
}

void Learner::act(uint32_t n, const float *obs, const float *goal, bool explore, float *action, float *q) {
  if (n == 0) return;
  Timer timer(&times_.act);
  ActBuffers &b = w_->act;
  act_actors(actor_p_.data(), o_stats_, g_stats_, b, &pool_, n, obs, goal, explore, action);
  if (!q) return;
  const uint32_t A = env_.action_dim, P = cfg_.critics;
  const size_t Ia = env_.obs_dim + env_.goal_dim, Ic = Ia + A;
  const float max_u = cfg_.max_u;
  for (uint32_t s = 0; s < n; ++s) {
    std::copy_n(&b.in[s * Ia], Ia, &b.cin[s * Ic]);
    for (uint32_t k = 0; k < A; ++k) b.cin[s * Ic + Ia + k] = b.u[size_t(s) * A + k] / max_u;
  }
  pool_.run(P, [&](size_t j) { critic_.infer(uint32_t(j), critic_p_.data(), b.cin.data(), 0, n, &b.critic_out[j * b.cap]); });
  for (uint32_t s = 0; s < n; ++s) {
    float sum = 0.0f;
    for (uint32_t j = 0; j < P; ++j) sum += b.critic_out[j * b.cap + s];
    q[s] = sum / float(P);
  }
}

void Learner::take_snapshot() {
  Work &w = *w_;
  w.snap_actors = actor_p_;
  w.snap_o = o_stats_;
  w.snap_g = g_stats_;
  w.snap_taken = true;
}

void Learner::act_snapshot(uint32_t n, const float *obs, const float *goal, bool explore, float *action) {
  Work &w = *w_;
  if (!w.snap_taken) throw std::logic_error("act with the policy snapshot: no snapshot taken yet");
  if (n == 0) return;
  // On the calling thread: the pool belongs to train(), which may be running beside it.
  Timer timer(&times_.snapshot_act);
  act_actors(w.snap_actors.data(), w.snap_o, w.snap_g, w.snap_act, nullptr, n, obs, goal, explore, action);
}

// ------------------------------------------------------------------------------------------------------
// Storing

void Learner::store_episodes(uint32_t n, const aacher_episode *episodes, const int32_t *terminated) {
  Batch &nb = w_->norm_batch;
  const uint32_t O = env_.obs_dim, G = env_.goal_dim;
  const float c = cfg_.clip_obs;
  std::vector<uint32_t> slots(n);
  {
    Timer timer(&times_.store);
    for (uint32_t e = 0; e < n; ++e) {  // none is stored if one is refused
      replay_->validate(episodes[e]);
      if (terminated && terminated[e] != 0 && terminated[e] != 1)
        throw std::invalid_argument("store_episodes: terminated[" + std::to_string(e) + "] = " +
                                    std::to_string(terminated[e]) + ": expected 0 or 1");
    }
    for (uint32_t e = 0; e < n; ++e) slots[e] = replay_->store(episodes[e], terminated && terminated[e] == 1);
  }
  Timer timer(&times_.normaliser);
  for (uint32_t e = 0; e < n; ++e) {
    // The normaliser sees the same HER-relabelled distribution training does (baselines' _update_normalizer).
    const uint32_t T = episodes[e].steps;
    replay_->sample(replay_rng_, T, future_p(), reward_, nb, slots[e]);
    for (size_t k = 0; k < size_t(T) * O; ++k) nb.o[k] = std::clamp(nb.o[k], -c, c);
    for (size_t k = 0; k < size_t(T) * G; ++k) nb.g[k] = std::clamp(nb.g[k], -c, c);
    o_stats_.add(nb.o.data(), T);
    g_stats_.add(nb.g.data(), T);
  }
  o_stats_.recompute(collective_);
  g_stats_.recompute(collective_);
}

void Learner::sample_batch(Batch &out) {
  if (out.n != w_->B) out.resize(w_->B, env_.obs_dim, env_.goal_dim, env_.action_dim);
  replay_->sample(replay_rng_, w_->B, future_p(), reward_, out);
}

void Learner::train(uint32_t batches) {
  for (uint32_t k = 0; k < batches; ++k) {
    {
      Timer timer(&times_.sample);
      sample_batch(w_->batch);
    }
    Timer timer(&times_.update);
    train_batch(w_->batch);
  }
}

Times Learner::take_times() {
  const Times t = times_;
  times_ = Times{};
  return t;
}

void Learner::update_targets() {
  polyak_update(actor_tp_.data(), actor_p_.data(), actor_p_.size(), cfg_.polyak, &pool_);
  polyak_update(critic_tp_.data(), critic_p_.data(), critic_p_.size(), cfg_.polyak, &pool_);
}

void Learner::prepare_inputs(const Batch &batch) {
  Work &w = *w_;
  const uint32_t n = batch.n;
  if (n == 0 || n > w.B) throw std::invalid_argument("batch rows must be in 1..batch_size");
  const uint32_t O = env_.obs_dim, G = env_.goal_dim, A = env_.action_dim;
  const size_t Ia = O + G, Ic = O + G + A;
  const float inv_max_u = 1.0f / cfg_.max_u;
  for (uint32_t b = 0; b < n; ++b) {
    float *a1 = &w.actor_in[b * Ia], *a2 = &w.actor_in2[b * Ia];
    normalise_og(o_stats_, g_stats_, &batch.o[size_t(b) * O], &batch.g[size_t(b) * G], a1);
    normalise_og(o_stats_, g_stats_, &batch.o2[size_t(b) * O], &batch.g[size_t(b) * G], a2);
    float *c1 = &w.critic_in[b * Ic], *c2 = &w.critic_in[(n + b) * Ic], *t = &w.target_critic_in[b * Ic];
    std::copy_n(a1, Ia, c1);
    std::copy_n(a1, Ia, c2);
    std::copy_n(a2, Ia, t);
    for (uint32_t k = 0; k < A; ++k) c1[Ia + k] = batch.u[size_t(b) * A + k] * inv_max_u;
  }
}

}  // namespace aacher::learning
