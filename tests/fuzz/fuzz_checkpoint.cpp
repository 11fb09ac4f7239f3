// libFuzzer target: the agent checkpoint loader (agents/core/src/learner_checkpoint.cpp) through Learner::load,
// on a small AACHER learner (A2C2, one hidden layer of 8, a replay of 4 episodes of 5 steps).
//
// The input is one mode byte and a checkpoint file. Mode bit 0 clear: the harness writes the file's size into its
// header and appends the checksum, so mutations reach the fields behind the integrity checks; set: the bytes are
// loaded as they are (the checks themselves). A refusal must be a std::runtime_error and leave the learner as it
// was; a file that is accepted must leave a learner that acts, stores an episode and trains without fault.
//
// AACHER_FUZZ_WRITE_SEEDS=DIR: write the seed corpus (checkpoints of this learner, with and without its replay,
// fresh and after some training) into DIR and exit.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "aacher/file_io.hpp"
#include "aacher/learning/learner.hpp"

namespace {

using aacher::learning::Learner;

constexpr uint32_t kObs = 3, kGoal = 2, kAction = 2, kSteps = 5;

aacher_goal_reward &reward() {
  static aacher_goal_reward r = [] {
    aacher_goal_reward t{};
    t.goal_dim = kGoal;
    t.compute_reward = [](const aacher_goal_reward *, uint32_t n, const float *a, const float *d, float *out) {
      for (uint32_t k = 0; k < n; ++k) out[k] = std::fabs(a[2 * k] - d[2 * k]) + std::fabs(a[2 * k + 1] - d[2 * k + 1]) > 0.1f ? -1.0f : 0.0f;
      return AACHER_OK;
    };
    t.is_success = [](const aacher_goal_reward *, uint32_t n, const float *, const float *, float *out) {
      for (uint32_t k = 0; k < n; ++k) out[k] = 0.0f;
      return AACHER_OK;
    };
    return t;
  }();
  return r;
}

std::unique_ptr<Learner> make_learner() {
  aacher::learning::LearnerConfig c;
  c.actors = 2;
  c.critics = 2;
  c.hidden = {8};
  c.batch_size = 4;
  c.buffer_size = 4 * kSteps;
  aacher::learning::EnvShape env;
  env.obs_dim = kObs;
  env.goal_dim = kGoal;
  env.action_dim = kAction;
  env.max_episode_steps = kSteps;
  env.action_low = {-1, -1};
  env.action_high = {1, 1};
  env.env_id = "FuzzPoint";
  return std::make_unique<Learner>("aacher", c, env, &reward(), 1);
}

// One episode of `steps` steps with values from `v` on.
struct Episode {
  std::vector<float> obs, ag, g, u;
  aacher_episode view(uint32_t steps) const { return {steps, obs.data(), ag.data(), g.data(), u.data()}; }
  explicit Episode(float v) {
    for (uint32_t k = 0; k < (kSteps + 1) * kObs; ++k) obs.push_back(v + 0.01f * float(k));
    for (uint32_t k = 0; k < (kSteps + 1) * kGoal; ++k) ag.push_back(v - 0.02f * float(k));
    for (uint32_t k = 0; k < kSteps * kGoal; ++k) g.push_back(0.5f);
    for (uint32_t k = 0; k < kSteps * kAction; ++k) u.push_back(0.1f * float(k % 3) - 0.1f);
  }
};

// What an accepted checkpoint must allow: acting, storing an episode and training on the buffer.
void exercise(Learner &l) {
  const float obs[kObs] = {0.1f, -0.2f, 0.3f}, goal[kGoal] = {0.5f, 0.5f};
  float action[kAction], q = 0;
  l.act(1, obs, goal, true, action, &q);
  const Episode e(0.25f);
  const aacher_episode view = e.view(3);
  l.store_episodes(1, &view);
  l.train(1);
}

// A digest of the state a load replaces: parameters, normaliser totals, updates, replay contents' size.
uint64_t digest(Learner &l) {
  uint64_t h = aacher::kFnv1a64Offset;
  auto add = [&](const void *p, size_t n) { h = aacher::fnv1a64(p, n, h); };
  for (auto *v : {&l.actor_params(), &l.critic_params(), &l.target_actor_params(), &l.target_critic_params()})
    add(v->data(), v->size() * sizeof(float));
  for (auto *s : {&l.obs_stats(), &l.goal_stats()}) {
    add(s->sum.data(), s->sum.size() * sizeof(double));
    add(&s->count, sizeof s->count);
  }
  const uint64_t more[] = {l.updates(), l.replay().episodes(), l.replay().transitions()};
  add(more, sizeof more);
  return h;
}

std::string path_for_input() {
  static const std::string path = [] {
    char dir[] = "/tmp/aacher_fuzz_checkpoint_XXXXXX";
    if (!::mkdtemp(dir)) std::abort();
    return std::string(dir) + "/input.agent";
  }();
  return path;
}

void write_bytes(const std::string &path, const uint8_t *data, size_t size) {
  std::FILE *f = std::fopen(path.c_str(), "wb");
  if (!f || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) std::abort();
}

// The seed corpus: mode byte 0 and the file without its checksum (the harness adds it back), and one raw file.
void write_seeds(const std::string &dir) {
  auto seed = [&](const std::string &name, Learner &l, bool with_replay) {
    const std::string file = dir + "/" + name + ".agent";
    l.save(file, with_replay);
    const std::string text = aacher::read_file(file);
    std::vector<uint8_t> bytes(text.begin(), text.end());
    std::remove(file.c_str());
    const bool raw = name == "raw";
    bytes.insert(bytes.begin(), raw ? 1 : 0);
    if (!raw) bytes.resize(bytes.size() - 8);
    write_bytes(dir + "/" + name, bytes.data(), bytes.size());
  };
  std::unique_ptr<Learner> l = make_learner();
  seed("fresh", *l, false);
  seed("fresh_replay", *l, true);
  for (int k = 0; k < 6; ++k) {  // more episodes than the buffer holds: it wraps
    const Episode e(0.1f * float(k));
    const aacher_episode view = e.view(k % 2 ? kSteps : 2);
    l->store_episodes(1, &view);
  }
  l->train(2);
  l->update_targets();
  seed("trained", *l, false);
  seed("trained_replay", *l, true);
  seed("raw", *l, true);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int *, char ***) {
  if (const char *dir = std::getenv("AACHER_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size < 1 || size > (1u << 20)) return -1;
  static std::unique_ptr<Learner> learner = make_learner();
  std::vector<uint8_t> file(data + 1, data + size);
  if ((data[0] & 1) == 0 && file.size() >= 20) {  // the header's size field, then the checksum
    const uint64_t total = file.size() + 8;
    std::memcpy(file.data() + 12, &total, 8);
    const uint64_t sum = aacher::fnv1a64(file.data(), file.size());  // the checkpoint's own checksum
    file.insert(file.end(), reinterpret_cast<const uint8_t *>(&sum), reinterpret_cast<const uint8_t *>(&sum) + 8);
  }
  write_bytes(path_for_input(), file.data(), file.size());
  const uint64_t before = digest(*learner);
  try {
    learner->load(path_for_input());
  } catch (const std::runtime_error &) {
    if (digest(*learner) != before) std::abort();  // a refusal changed the learner
    return 0;
  }
  exercise(*learner);
  learner = make_learner();  // the next input meets a fresh learner again
  return 0;
}
