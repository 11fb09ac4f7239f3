#include "agent_plugin.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

namespace aacher::agents {

namespace {

const char *const kReduceChoices[] = {"sum", "mean"};
const char *const kMatmulChoices[] = {"fp32", "bf16"};

std::vector<aacher_param> make_params(bool ensemble) {
  using namespace aacher::sdk;
  std::vector<aacher_param> p;
  if (ensemble) {
    p.push_back(param_int("actors", 10, 1, 64, "number of actors D (their outputs are averaged)"));
    p.push_back(param_int("critics", 10, 1, 64, "number of critics P (their Q values are averaged)"));
    p.push_back(param_string("ensemble", "", nullptr, 0,
                             "ADCP shorthand, e.g. A10C10; overrides actors and critics when not empty"));
  }
  p.push_back(param_int("hidden", 256, 1, 4096, "units per hidden layer"));
  p.push_back(param_int("layers", 3, 1, 16, "hidden layers per network"));
  p.push_back(param_bool("layernorm", true, "LayerNorm after each hidden Linear (before ReLU)"));
  p.push_back(param_float("actor_lr", 1e-3, 0.0, 1.0, "Adam learning rate of the actors"));
  p.push_back(param_float("critic_lr", 1e-3, 0.0, 1.0, "Adam learning rate of the critics"));
  p.push_back(param_float("polyak", 0.99, 0.0, 1.0,
                          "target = polyak*target + (1-polyak)*main per update_targets; 0.99 = paper's rate 0.01, "
                          "authors' code 0.95"));
  p.push_back(param_float("gamma", 0.98, 0.0, 0.9999, "discount factor"));
  p.push_back(param_float("action_l2", 1.0, 0.0, 1e6, "weight of the L2 penalty on the mean action / max_u"));
  p.push_back(param_float("noise_eps", 0.2, 0.0, 10.0, "Gaussian exploration noise std, times max_u"));
  p.push_back(param_float("random_eps", 0.3, 0.0, 1.0, "probability of a uniform random exploration action"));
  p.push_back(param_int("batch_size", 256, 1, 65536, "transitions per training batch"));
  p.push_back(param_int("buffer_size", 1000000, 1, 1000000000, "replay capacity in transitions"));
  p.push_back(param_int("replay_k", 4, 0, 64, "HER future goals per real goal: relabel probability 1 - 1/(1+k)"));
  p.push_back(param_bool("clip_return", true, "clip the critic target to [-1/(1-gamma), 0]"));
  p.push_back(param_float("clip_obs", 200.0, 1e-6, 1e9, "raw observations and goals are clipped to +-clip_obs"));
  p.push_back(param_float("norm_eps", 0.01, 1e-9, 1e3, "smallest std of the normaliser"));
  p.push_back(param_float("norm_clip", 5.0, 1e-6, 1e6, "normalised inputs are clipped to +-norm_clip"));
  p.push_back(param_float("max_u", 1.0, 1e-6, 1e6,
                          "actor output scale (max_u*tanh); actions are then clipped to the env's action bounds"));
  p.push_back(param_int("threads", 0, 0, 256, "worker threads for the ensemble; 0 = the host's setup threads"));
  p.push_back(param_string("matmul", "fp32", kMatmulChoices, 2,
                           "matrix products: fp32, or bf16 operands with fp32 accumulation (needs avx512_bf16)"));
  p.push_back(param_string("grad_reduce", "sum", kReduceChoices, 2,
                           "with several MPI workers: sum (as baselines) or mean of the gradients"));
  return p;
}

const std::vector<aacher_param> &params(bool ensemble) {
  static const std::vector<aacher_param> with = make_params(true), without = make_params(false);
  return ensemble ? with : without;
}

class LearnerAgent final : public sdk::Agent {
 public:
  LearnerAgent(std::string id, const aacher_host *host, learning::LearnerConfig cfg)
      : id_(std::move(id)), host_(host), cfg_(std::move(cfg)) {}

  void setup(const aacher_agent_setup &s) override {
    if (learner_) throw sdk::Error(AACHER_ERROR, "setup: already called");
    if (!s.action_low || !s.action_high) throw std::invalid_argument("setup: action_low/action_high is NULL");
    if (!s.reward) throw std::invalid_argument("setup: reward is NULL (the agent needs the env's compute_reward)");
    learning::EnvShape env;
    env.obs_dim = s.obs_dim;
    env.goal_dim = s.goal_dim;
    env.action_dim = s.action_dim;
    env.max_episode_steps = s.max_episode_steps;
    env.action_low.assign(s.action_low, s.action_low + s.action_dim);
    env.action_high.assign(s.action_high, s.action_high + s.action_dim);
    for (uint32_t k = 0; k < s.action_dim; ++k)
      if (!(env.action_low[k] <= env.action_high[k]))
        throw std::invalid_argument("setup: action bound " + std::to_string(k) + " has low > high");
    env.env_id = s.env_id ? s.env_id : "";
    learning::LearnerConfig cfg = cfg_;
    if (cfg.threads == 0) cfg.threads = std::max(1u, s.threads);
    const aacher_collective *coll = nullptr;
    if (host_ && host_->get_extension)
      coll = static_cast<const aacher_collective *>(host_->get_extension(host_, AACHER_COLLECTIVE_EXTENSION));
    try {
      learner_ = std::make_unique<learning::Learner>(id_, cfg, env, s.reward, s.seed, coll);
    } catch (const std::runtime_error &e) {
      if (cfg.matmul != learning::Matmul::bf16) throw;
      throw std::invalid_argument(std::string("setting 'matmul' = 'bf16': ") + e.what());
    }
  }

  void act(uint32_t n, const float *obs, const float *goal, bool explore, float *action, float *q) override {
    need().act(n, obs, goal, explore, action, q);
  }
  void store_episodes(uint32_t n, const aacher_episode *episodes) override { need().store_episodes(n, episodes); }
  // Terminal flags mask the critic's bootstrap (AACHER_TERMINAL_EPISODES_EXTENSION).
  bool takes_terminal() const override { return true; }
  void store_terminal_episodes(uint32_t n, const aacher_episode *episodes, const int32_t *terminated) override {
    need().store_episodes(n, episodes, terminated);
  }
  // The policy snapshot (AACHER_POLICY_SNAPSHOT_EXTENSION): rollouts with a frozen policy beside train().
  bool has_policy_snapshot() const override { return true; }
  void take_policy_snapshot() override { need().take_snapshot(); }
  void act_with_snapshot(uint32_t n, const float *obs, const float *goal, bool explore, float *action) override {
    need().act_snapshot(n, obs, goal, explore, action);
  }
  void train(uint32_t batches) override { need().train(batches); }
  void update_targets() override { need().update_targets(); }

  std::vector<std::pair<std::string, double>> metrics() override {
    learning::Learner &L = need();
    const learning::Losses losses = L.take_mean_losses();
    const learning::Times times = L.take_times();
    auto mean_of = [](const learning::AlignedFloats &v) {
      double s = 0.0;
      for (float x : v) s += x;
      return v.empty() ? 0.0 : s / double(v.size());
    };
    return {{"train/critic_loss", losses.critic},
            {"train/actor_loss", losses.actor},
            {"stats_o/mean", mean_of(L.obs_stats().mean())},
            {"stats_o/std", mean_of(L.obs_stats().std())},
            {"stats_g/mean", mean_of(L.goal_stats().mean())},
            {"stats_g/std", mean_of(L.goal_stats().std())},
            {"buffer/transitions", double(L.replay().transitions())},
            {"train/updates", double(L.updates())},
            {"time/agent_act_s", times.act + times.snapshot_act},
            {"time/agent_store_s", times.store},
            {"time/agent_normaliser_s", times.normaliser},
            {"time/agent_her_sample_s", times.sample},
            {"time/agent_update_s", times.update}};
  }

  void save(const std::string &path, uint32_t flags) override {
    try {
      need().save(path, (flags & AACHER_SAVE_REPLAY) != 0);
    } catch (const std::runtime_error &e) {
      throw sdk::Error(AACHER_IO_ERROR, e.what());
    }
  }
  void load(const std::string &path) override {
    try {
      need().load(path);
    } catch (const std::runtime_error &e) {
      const std::string msg = e.what();
      throw sdk::Error(msg.rfind("cannot", 0) == 0 ? AACHER_IO_ERROR : AACHER_INVALID_ARGUMENT, msg);
    }
  }

 private:
  learning::Learner &need() {
    if (!learner_) throw sdk::Error(AACHER_ERROR, "setup() has not been called");
    return *learner_;
  }
  std::string id_;
  const aacher_host *host_;
  learning::LearnerConfig cfg_;
  std::unique_ptr<learning::Learner> learner_;
};

}  // namespace

aacher_descriptor descriptor(bool ensemble) {
  aacher_descriptor d{};
  d.id = ensemble ? "aacher" : "ddpg_her";
  d.version = "0.1.0";
  d.description = ensemble ? "AACHER: DDPG+HER with D averaged actors and P averaged critics (ADCP, e.g. A10C10)"
                           : "DDPG with hindsight experience replay (one actor, one critic)";
  d.params = params(ensemble).data();
  d.param_count = uint32_t(params(ensemble).size());
  return d;
}

void parse_ensemble(const std::string &text, uint32_t &actors, uint32_t &critics) {
  auto bad = [&](const std::string &why) {
    throw std::invalid_argument("setting 'ensemble' = '" + text + "': " + why +
                                " (expected A<actors>C<critics>, e.g. A10C10, each 1..64)");
  };
  if (text.size() < 4 || text[0] != 'A') bad("does not start with 'A'");
  const size_t c = text.find('C', 1);
  if (c == std::string::npos) bad("has no 'C'");
  auto number = [&](const std::string &digits) -> uint32_t {
    if (digits.empty() || digits.size() > 2 || digits[0] == '0') bad("'" + digits + "' is not a count 1..64");
    for (char ch : digits)
      if (ch < '0' || ch > '9') bad("'" + digits + "' is not a number");
    const uint32_t v = uint32_t(std::stoul(digits));
    if (v < 1 || v > 64) bad(digits + " is outside 1..64");
    return v;
  };
  actors = number(text.substr(1, c - 1));
  critics = number(text.substr(c + 1));
}

learning::LearnerConfig config_from(const sdk::Settings &s, bool ensemble) {
  learning::LearnerConfig c;
  if (ensemble) {
    c.actors = uint32_t(s.get_int("actors"));
    c.critics = uint32_t(s.get_int("critics"));
    const std::string e = s.get_string("ensemble");
    if (!e.empty()) parse_ensemble(e, c.actors, c.critics);
  }
  c.hidden.assign(size_t(s.get_int("layers")), uint32_t(s.get_int("hidden")));
  c.layernorm = s.get_bool("layernorm");
  c.actor_lr = float(s.get_float("actor_lr"));
  c.critic_lr = float(s.get_float("critic_lr"));
  c.polyak = float(s.get_float("polyak"));
  c.gamma = float(s.get_float("gamma"));
  if (!(c.gamma > 0.0f && c.gamma < 1.0f))
    throw std::invalid_argument("setting 'gamma' = " + std::to_string(c.gamma) + " must be in (0, 1)");
  c.action_l2 = float(s.get_float("action_l2"));
  c.noise_eps = float(s.get_float("noise_eps"));
  c.random_eps = float(s.get_float("random_eps"));
  c.batch_size = uint32_t(s.get_int("batch_size"));
  c.buffer_size = uint64_t(s.get_int("buffer_size"));
  c.replay_k = uint32_t(s.get_int("replay_k"));
  c.clip_return = s.get_bool("clip_return");
  c.clip_obs = float(s.get_float("clip_obs"));
  c.norm_eps = float(s.get_float("norm_eps"));
  c.norm_clip = float(s.get_float("norm_clip"));
  c.max_u = float(s.get_float("max_u"));
  c.threads = uint32_t(s.get_int("threads"));
  c.matmul = s.get_string("matmul") == "bf16" ? learning::Matmul::bf16 : learning::Matmul::fp32;
  c.grad_mean = s.get_string("grad_reduce") == "mean";
  return c;
}

std::unique_ptr<sdk::Agent> make_agent(const char *id, const aacher_host *host, const sdk::Settings &s, bool ensemble) {
  return std::make_unique<LearnerAgent>(id, host, config_from(s, ensemble));
}

}  // namespace aacher::agents
