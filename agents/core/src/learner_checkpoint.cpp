// Learner checkpoints: the whole training state (networks, targets, Adam moments, normalisers, random
// streams, and optionally the replay buffer) in one checksummed file, written atomically.

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <tuple>

#include "aacher/file_io.hpp"
#include "aacher/learning/learner.hpp"
#include "bytes.hpp"

namespace aacher::learning {

namespace {

std::string ensemble_name(uint32_t a, uint32_t c) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "A%uC%u", a, c);
  return buf;
}

}  // namespace

// Format version 3, native little-endian:
//   "AACHERCK" (8 bytes) | u32 version | u64 file size
//   header: string agent_id | u32 actors | u32 critics | u32 layernorm | u32[] hidden | u32 obs_dim |
//           u32 goal_dim | u32 action_dim | u32 max_episode_steps | string env_id | u32 flags (1 = replay)
//   scales: f32 max_u | f32 clip_obs | f32 norm_eps | f32 norm_clip | f32[] action_low | f32[] action_high
//   payload: f32[] actor, critic, target actor, target critic params | f32[] actor adam m, v | u64 step |
//            f32[] critic adam m, v | u64 step | obs normaliser f64[] sum, sumsq, f64 count | goal normaliser
//            likewise | u64[4] x 3 rng states (init, explore, replay) | u64 updates | [replay block]
//   replay block: u32 capacity | u32 stored | u32 next | u64 transitions | u32[] steps | u8[] terminal |
//                 per stored episode f32[] obs, achieved goal, desired goal, actions
//   u64 FNV-1a of every byte before it.
// Version 2 added the replay's terminal flags, version 3 the scales: every setting that scales what the networks
// see or output, so a policy never plays with other scales than it learned with. A version 2 file (no scales) is
// read, its scales unchecked; a file of any other version is refused.
// Arrays are u64 count + values; strings are u64 length + bytes.

namespace {
constexpr char kMagic[8] = {'A', 'A', 'C', 'H', 'E', 'R', 'C', 'K'};
constexpr uint32_t kVersion = 3;
constexpr uint32_t kOldestVersion = 2;  // read without the scales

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
  for (float v : {cfg_.max_u, cfg_.clip_obs, cfg_.norm_eps, cfg_.norm_clip}) bytes::put<float>(out, v);
  bytes::put_array(out, env_.action_low.data(), env_.action_low.size());
  bytes::put_array(out, env_.action_high.data(), env_.action_high.size());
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
  bytes::put<uint64_t>(out, aacher::fnv1a64(out.data(), out.size()));
  aacher::write_file_atomic(path, out.data(), out.size());
}

namespace {

// What the header says: the agent, network, env shape and (from version 3 on) the scales the file was written for.
struct Header {
  uint32_t version = 0;
  std::string agent_id, env_id;
  uint32_t actors = 0, critics = 0, obs = 0, goal = 0, action = 0, steps = 0;
  bool layernorm = false, with_replay = false;
  std::vector<uint32_t> hidden;
  float max_u = 0, clip_obs = 0, norm_eps = 0, norm_clip = 0;
  std::vector<float> action_low, action_high;
};

// Checks magic, version, size and checksum; returns a reader over the fields (the checksum excluded), `version`
// set.
bytes::Reader open_checked(const std::vector<uint8_t> &data, const std::function<void(const std::string &)> &refuse,
                           uint32_t &version) {
  if (data.size() < 8 || std::memcmp(data.data(), kMagic, 8) != 0)
    refuse(data.size() < 8 ? "file is truncated" : "not an AACHER agent checkpoint (bad magic)");
  bytes::Reader r{data.data(), data.size(), 8};
  version = r.get<uint32_t>();
  if (version < kOldestVersion || version > kVersion)
    refuse("format version " + std::to_string(version) + ", this agent reads versions " +
           std::to_string(kOldestVersion) + " to " + std::to_string(kVersion) +
           " only (the file comes from another build of the agent: load it with that build, or train again)");
  const uint64_t total = r.get<uint64_t>();
  if (data.size() < total)
    refuse("file is truncated (" + std::to_string(data.size()) + " of " + std::to_string(total) + " bytes)");
  if (data.size() != total || total < 8 + 4 + 8 + 8)
    refuse("file is corrupted (size " + std::to_string(data.size()) + ", header says " + std::to_string(total) + ")");
  uint64_t sum;
  std::memcpy(&sum, data.data() + total - 8, 8);
  if (sum != aacher::fnv1a64(data.data(), total - 8)) refuse("file is corrupted (checksum mismatch)");
  r.size = total - 8;
  return r;
}

Header read_header(bytes::Reader &r, uint32_t version) {
  Header h;
  h.version = version;
  h.agent_id = r.get_string();
  h.actors = r.get<uint32_t>();
  h.critics = r.get<uint32_t>();
  h.layernorm = r.get<uint32_t>() != 0;
  h.hidden = r.get_array<uint32_t>();
  h.obs = r.get<uint32_t>();
  h.goal = r.get<uint32_t>();
  h.action = r.get<uint32_t>();
  h.steps = r.get<uint32_t>();
  h.env_id = r.get_string();
  h.with_replay = r.get<uint32_t>() & 1u;
  if (version >= 3) {
    for (float *v : {&h.max_u, &h.clip_obs, &h.norm_eps, &h.norm_clip}) *v = r.get<float>();
    h.action_low = r.get_array<float>(h.action);
    h.action_high = r.get_array<float>(h.action);
  }
  return h;
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string box(const std::vector<float> &low, const std::vector<float> &high) {
  std::string out;
  for (size_t k = 0; k < low.size(); ++k) out += (k ? ", " : "") + number(low[k]) + ".." + number(high[k]);
  return "[" + out + "]";
}

// The scales the networks were trained with must be this learner's: the same observations, normalised and
// clipped alike, and actions of the same size. Each difference is named with both values.
void check_scales(const Header &h, const LearnerConfig &cfg, const EnvShape &env,
                  const std::function<void(const std::string &)> &refuse) {
  if (h.version < 3) return;  // written before the scales were recorded
  for (auto [name, there, here] : {std::tuple{"max_u", h.max_u, cfg.max_u}, {"clip_obs", h.clip_obs, cfg.clip_obs},
                                   {"norm_eps", h.norm_eps, cfg.norm_eps}, {"norm_clip", h.norm_clip, cfg.norm_clip}})
    if (there != here)
      refuse(std::string("it was trained with ") + name + " " + number(there) + ", this agent has " + name + " " +
             number(here) + " (a setting that scales what the networks see or output must be the one they learned "
             "with)");
  if (h.action_low != env.action_low || h.action_high != env.action_high)
    refuse("it was trained on actions in " + box(h.action_low, h.action_high) + ", this env's are in " +
           box(env.action_low, env.action_high) + " (the env's action bounds clip the policy's output)");
}

}  // namespace

void Learner::load(const std::string &path) {
  const std::string file = aacher::read_file(path);
  const std::vector<uint8_t> data(file.begin(), file.end());
  auto refuse = [&](const std::string &why) { throw std::runtime_error("checkpoint '" + path + "' refused: " + why); };
  try {
    uint32_t version = 0;
    bytes::Reader r = open_checked(data, refuse, version);
    const Header h = read_header(r, version);
    if (h.agent_id != agent_id_) refuse("it was written by agent '" + h.agent_id + "', this agent is '" + agent_id_ + "'");
    if (h.actors != cfg_.actors || h.critics != cfg_.critics)
      refuse("ensemble size " + ensemble_name(h.actors, h.critics) + ", this agent is " +
             ensemble_name(cfg_.actors, cfg_.critics));
    if (h.layernorm != cfg_.layernorm || h.hidden != cfg_.hidden) refuse("another network shape (hidden layers or layernorm)");
    if (h.obs != env_.obs_dim || h.goal != env_.goal_dim || h.action != env_.action_dim)
      refuse("env shape obs " + std::to_string(h.obs) + " goal " + std::to_string(h.goal) + " action " +
             std::to_string(h.action) + ", this agent has obs " + std::to_string(env_.obs_dim) + " goal " +
             std::to_string(env_.goal_dim) + " action " + std::to_string(env_.action_dim));
    if (h.env_id != env_.env_id)
      refuse("it was trained on env '" + h.env_id + "', this agent is set up for '" + env_.env_id + "'");
    check_scales(h, cfg_, env_, refuse);
    if (h.with_replay && h.steps != env_.max_episode_steps)
      refuse("its replay buffer holds episodes of " + std::to_string(h.steps) + " steps, this env has " +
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
    if (h.with_replay) {
      replay = std::make_unique<Replay>(h.obs, h.goal, h.action, env_.max_episode_steps, cfg_.buffer_size);
      size_t pos = r.pos;
      replay->deserialise(data.data(), r.size, pos);
      r.pos = pos;
    }
    if (r.pos != r.size) refuse("file is corrupted (" + std::to_string(r.size - r.pos) + " unread bytes)");

    actor_p_ = std::move(ap), critic_p_ = std::move(cp), actor_tp_ = std::move(atp), critic_tp_ = std::move(ctp);
    actor_adam_ = std::move(aa), critic_adam_ = std::move(ca);
    o_stats_ = std::move(os), g_stats_ = std::move(gs);
    init_rng_ = rngs[0], explore_rng_ = rngs[1], replay_rng_ = rngs[2];
    updates_ = updates;
    if (replay) replay_ = std::move(replay);
  } catch (const std::runtime_error &e) {
    const std::string msg = e.what();
    if (msg.rfind("checkpoint '", 0) == 0) throw;
    refuse(msg);
  }
}

}  // namespace aacher::learning
