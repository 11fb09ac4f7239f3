// bullet_fetch: shapes, sampling ranges, rewards, determinism, scripted policies that solve each task, and a
// random policy that rarely does. The plugin is loaded with dlopen + its entry symbol (tests/support).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <thread>
#include <utility>

#include "fetch_env.hpp"

using fetch_test::Env;
using fetch_test::towards;
using V3 = std::array<float, 3>;

namespace {

const char *const kTasks[] = {"FetchReach", "FetchPush", "FetchSlide", "FetchPickAndPlace"};
constexpr float kTable = 0.4f;  // table top height

float dist(const V3 &a, const V3 &b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}
float dist_xy(const V3 &a, const V3 &b) { return std::hypot(a[0] - b[0], a[1] - b[1]); }
V3 goal_of(const Env &e) { return {e.desired()[0], e.desired()[1], e.desired()[2]}; }

// Runs `policy(env, t)` for one episode from `seed`; returns whether the last step succeeded.
template <class Policy>
bool run_episode(Env &env, uint64_t seed, Policy &&policy) {
  env.reset(seed);
  aacher_step_result r{};
  const bool trace = std::getenv("FETCH_TRACE") != nullptr;  // prints the episode, for tuning policies
  for (int t = 0; t < 50; ++t) {
    const std::array<float, 4> a = policy(env, t);
    r = env.step(a);
    if (trace)
      std::printf(
          "seed %d t %2d a %5.2f %5.2f %5.2f %5.2f grip %.3f %.3f %.3f obj %.3f %.3f %.3f goal %.3f %.3f %.3f fingers "
          "%.3f %.3f\n",
          int(seed), t, a[0], a[1], a[2], a[3], env.grip()[0], env.grip()[1], env.grip()[2], env.achieved()[0],
          env.achieved()[1], env.achieved()[2], env.desired()[0], env.desired()[1], env.desired()[2],
          env.obs().size() > 10 ? env.obs()[9] : env.obs()[3], env.obs().size() > 10 ? env.obs()[10] : env.obs()[4]);
  }
  return r.success != 0;
}

// Push: go behind the box (seen from the goal) at a safe height, lower, then push it towards the goal slowly
// enough that it does not slide far past it.
std::array<float, 4> push_policy(const Env &env, int) {
  const V3 grip = env.grip(), box = env.object(), goal = goal_of(env);
  float dx = goal[0] - box[0], dy = goal[1] - box[1];
  const float d = std::hypot(dx, dy);
  dx /= std::max(d, 1e-6f);
  dy /= std::max(d, 1e-6f);
  const float back = 0.06f;  // clear of the box even along a diagonal (box half-diagonal + finger half-width)
  const V3 behind{box[0] - back * dx, box[1] - back * dy, box[2]};
  const float off = dist_xy(grip, behind);
  const bool low = grip[2] < box[2] + 0.01f;
  // Low and roughly behind (the box moves while pushed): push through the point just short of the box centre,
  // recomputed every step, which also steers the box back onto the line to the goal.
  if (low && off < 0.035f) {
    if (d < 0.01f) return {0, 0, 0, -1};
    const float reach = std::min(d, 0.05f);  // slow down near the goal: the box slides on after a push
    std::array<float, 4> a =
        towards(grip, {box[0] - (back - 0.02f - reach) * dx, box[1] - (back - 0.02f - reach) * dy, box[2]}, -1, 8.0f);
    const float n = std::hypot(a[0], a[1]);
    if (n > 0.5f) a[0] *= 0.5f / n, a[1] *= 0.5f / n;
    return a;
  }
  if (off > 0.01f) {
    // Not lined up: rise, travel above the box's height, then come down behind it.
    if (grip[2] < box[2] + 0.045f) return towards(grip, {grip[0], grip[1], box[2] + 0.07f}, -1);
    return towards(grip, {behind[0], behind[1], box[2] + 0.07f}, -1);
  }
  return towards(grip, behind, -1);
}

// PickAndPlace: open, go above the box, lower around it, close, then carry it to the goal.
struct PickPolicy {
  int closing = -1;  // step at which the fingers started closing, -1 before
  std::array<float, 4> operator()(const Env &env, int t) {
    const V3 grip = env.grip(), box = env.object(), goal = goal_of(env);
    const bool held = closing >= 0 && t - closing >= 4;
    if (closing < 0) {
      const V3 above{box[0], box[1], box[2] + 0.08f};
      if (dist_xy(grip, box) > 0.01f)
        return towards(grip, grip[2] < box[2] + 0.06f ? V3{grip[0], grip[1], above[2]} : above, 1);
      if (grip[2] - box[2] > 0.005f) return towards(grip, box, 1);
      closing = t;
    }
    if (!held) return towards(grip, box, -1);
    return towards(grip, goal, -1);
  }
};

// Slide: line up behind the puck on the far side from the goal, then strike it with the speed that makes it
// stop near the goal (friction 0.1: v = sqrt(2 mu g d)) and stop the gripper.
struct SlidePolicy {
  bool striking = false;
  float dir[2] = {0, 0}, speed = 0;
  V3 from{};
  std::array<float, 4> operator()(const Env &env, int) {
    const V3 grip = env.grip(), puck = env.object(), goal = goal_of(env);
    if (striking) {
      // Push the puck along for about 10 cm, then stop and let it slide.
      const float travelled = (grip[0] - from[0]) * dir[0] + (grip[1] - from[1]) * dir[1];
      if (travelled < 0.1f) {
        // Steer while pushing: keep the contact on the line from the puck through the goal.
        float ux = goal[0] - puck[0], uy = goal[1] - puck[1];
        const float n = std::max(std::hypot(ux, uy), 1e-6f);
        ux /= n;
        uy /= n;
        const float ex = puck[0] - 0.04f * ux - grip[0], ey = puck[1] - 0.04f * uy - grip[1];
        const float lateral = ex * -uy + ey * ux;
        return {speed * ux + 10.0f * lateral * -uy, speed * uy + 10.0f * lateral * ux, 0, -1};
      }
      return {0, 0, 0, -1};
    }
    float dx = goal[0] - puck[0], dy = goal[1] - puck[1];
    const float d = std::hypot(dx, dy);
    dx /= d;
    dy /= d;
    const float run = 0.045f;  // start just clear of the puck: push it rather than hit it
    const float low = puck[2] + 0.01f;
    const V3 start{puck[0] - run * dx, puck[1] - run * dy, low}, far{puck[0] - 0.09f * dx, puck[1] - 0.09f * dy, low};
    if (dist(grip, start) > 0.002f) {  // a round puck pushed off-centre goes astray: line up precisely
      // Come down well behind the puck (a finger landing on its rim tips it over), then close in level.
      const float to_line = std::fabs((grip[0] - puck[0]) * dy - (grip[1] - puck[1]) * dx);
      const float along = (puck[0] - grip[0]) * dx + (puck[1] - grip[1]) * dy;  // > 0: behind the puck
      if (grip[2] > low + 0.005f || to_line > 0.01f || along < run - 0.001f) {
        if (dist_xy(grip, far) > 0.01f) return towards(grip, {far[0], far[1], puck[2] + 0.06f}, -1);
        return towards(grip, far, -1);
      }
      return towards(grip, start, -1);
    }
    // Strike so the puck stops at the goal under friction 0.1: it must leave at v = sqrt(2 mu g d). The
    // gripper's speed is |a| * 0.0325 m / 0.04 s (0.65 of 0.05 a per step, as Gymnasium's), and the puck
    // leaves the push about 1.45 times faster than the gripper moved (measured with 0.05 a per step).
    const float v = std::sqrt(2.0f * 0.1f * 9.81f * d) / 1.45f;
    speed = std::min(1.0f, v * 0.04f / 0.0325f);
    dir[0] = dx;
    dir[1] = dy;
    from = grip;
    striking = true;
    return {speed * dx, speed * dy, 0, -1};
  }
};

}  // namespace

TEST(Plugin, ListsFourTasksWithSettings) {
  const test_support::Library &lib = test_support::library(BULLET_FETCH_PLUGIN);
  ASSERT_NE(lib.factory, nullptr);
  const aacher_factory &f = *lib.factory;
  ASSERT_EQ(f.count(&f), 4u);
  for (const char *id : kTasks) {
    const aacher_descriptor *d = lib.descriptor(id);
    ASSERT_NE(d, nullptr) << id;
    EXPECT_STREQ(d->kind, AACHER_KIND_ENV);
    EXPECT_STREQ(d->interface_id, AACHER_ENV_INTERFACE);
    const bool slide = std::string(id) == "FetchSlide", reach = std::string(id) == "FetchReach";
    ASSERT_EQ(d->param_count, reach ? 4u : 6u);
    EXPECT_STREQ(d->params[0].key, "reward_type");
    EXPECT_STREQ(d->params[0].default_value.s, "sparse");
    EXPECT_STREQ(d->params[1].key, "distance_threshold");
    EXPECT_DOUBLE_EQ(d->params[1].default_value.f, 0.05);
    EXPECT_STREQ(d->params[2].key, "urdf");
    EXPECT_STREQ(d->params[3].key, "grip_command");
    EXPECT_STREQ(d->params[3].default_value.s, "relative");
    if (!reach) {
      EXPECT_STREQ(d->params[4].key, slide ? "puck_friction" : "box_friction");
      EXPECT_DOUBLE_EQ(d->params[4].default_value.f, slide ? 1.0 : 0.5);
      EXPECT_STREQ(d->params[5].key, "floor");
      EXPECT_EQ(d->params[5].default_value.b, 1);
    }
    EXPECT_EQ(d->flags & AACHER_FLAG_NONDETERMINISTIC, 0u);
  }
}

TEST(Plugin, RefusesABadUrdf) {
  try {
    Env env("FetchPush", {{"urdf", "/nonexistent/fetch.urdf"}});
    FAIL() << "created with a missing URDF";
  } catch (const std::runtime_error &e) {
    EXPECT_NE(std::string(e.what()).find("urdf"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("/nonexistent/fetch.urdf"), std::string::npos) << e.what();
  }
}

TEST(Spec, ShapesPerTask) {
  for (const char *id : kTasks) {
    Env env(id);
    const aacher_env_spec &s = env.spec();
    ASSERT_EQ(s.observation_count, 3u) << id;
    EXPECT_STREQ(s.observations[0].name, "observation");
    EXPECT_STREQ(s.observations[1].name, "achieved_goal");
    EXPECT_STREQ(s.observations[2].name, "desired_goal");
    EXPECT_EQ(s.observations[0].shape[0], std::string(id) == "FetchReach" ? 10 : 25) << id;
    EXPECT_EQ(s.observations[1].shape[0], 3);
    EXPECT_EQ(s.observations[2].shape[0], 3);
    EXPECT_EQ(s.action.rank, 1u);
    EXPECT_EQ(s.action.shape[0], 4);
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(s.action.low[k], -1.0f);
      EXPECT_EQ(s.action.high[k], 1.0f);
    }
    EXPECT_EQ(s.max_episode_steps, 50u);
    const auto *g =
        static_cast<const aacher_goal_env *>(env.raw()->get_extension(env.raw(), AACHER_GOAL_ENV_EXTENSION));
    ASSERT_NE(g, nullptr);
    EXPECT_EQ(g->observation_index, 0u);
    EXPECT_EQ(g->achieved_goal_index, 1u);
    EXPECT_EQ(g->desired_goal_index, 2u);
    EXPECT_EQ(env.raw()->get_extension(env.raw(), "no.such/1"), nullptr);
    aacher_goal_reward *r = g->create_reward(env.raw());
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->goal_dim, 3u);
    r->destroy(r);
  }
}

TEST(Spec, ObservationLayout) {
  Env env("FetchPush");
  env.reset(3);
  const auto &o = env.obs();
  for (int k = 0; k < 3; ++k) {
    EXPECT_FLOAT_EQ(o[3 + k], env.achieved()[k]);  // object_pos is the achieved goal
    EXPECT_NEAR(o[6 + k], o[3 + k] - o[k], 1e-6);  // object_rel_pos
  }
  EXPECT_NEAR(o[9], 0.0f, 1e-4);  // fingers closed
  EXPECT_NEAR(o[10], 0.0f, 1e-4);
  for (int k = 11; k < 25; ++k) EXPECT_NEAR(o[k], 0.0f, 1e-3) << k;  // at rest, upright
  EXPECT_NEAR(o[5], kTable + 0.025f, 1e-5);
  Env reach("FetchReach");
  reach.reset(3);
  for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(reach.obs()[k], reach.achieved()[k]);  // grip_pos is the achieved goal
}

TEST(Sampling, RangesAndOffsets) {
  // Reach and PickAndPlace start where Gymnasium's do (gripper_extra_height 0.2: grip z about 0.535).
  const V3 init{1.34f, 0.75f, 0.535f};
  for (const char *id : kTasks) {
    Env env(id);
    const std::string task = id;
    const bool slide = task == "FetchSlide";
    const float obj_range = slide ? 0.1f : 0.15f, target_range = slide ? 0.3f : 0.15f;
    const float offset_x = slide ? 0.4f : 0.0f;
    const float height = slide ? kTable + 0.02f : kTable + 0.025f;
    int in_air = 0, n = 200;
    for (int s = 0; s < n; ++s) {
      env.reset(static_cast<uint64_t>(s));
      const V3 grip = env.grip(), goal = goal_of(env);
      // Push and Slide start down at the table (Gymnasium's gripper_extra_height 0 and -0.02, 0.2 below Reach's).
      const V3 start = slide ? V3{1.34f, 0.75f, 0.44f} : task == "FetchPush" ? V3{1.34f, 0.75f, 0.425f} : init;
      EXPECT_LT(dist(grip, start), 2e-3) << id;
      if (task == "FetchReach") {
        for (int k = 0; k < 3; ++k)
          EXPECT_LE(std::fabs(goal[k] - start[k]), target_range + 1e-3) << id << " seed " << s;
        continue;
      }
      const V3 obj = env.object();
      EXPECT_GE(dist_xy(obj, grip), 0.1f - 1e-3) << id << " seed " << s;
      EXPECT_LE(std::fabs(obj[0] - start[0]), obj_range + 1e-3);
      EXPECT_LE(std::fabs(obj[1] - start[1]), obj_range + 1e-3);
      EXPECT_NEAR(obj[2], height, 1e-4);
      EXPECT_LE(std::fabs(goal[0] - start[0] - offset_x), target_range + 1e-3) << id;
      EXPECT_LE(std::fabs(goal[1] - start[1]), target_range + 1e-3) << id;
      if (goal[2] > height + 1e-5) {
        ++in_air;
        EXPECT_LE(goal[2], height + 0.45f + 1e-5);
      } else {
        EXPECT_NEAR(goal[2], height, 1e-5);
      }
    }
    if (task == "FetchPickAndPlace") {
      EXPECT_GT(in_air, n / 2 - 30);
      EXPECT_LT(in_air, n / 2 + 30);
    } else if (task != "FetchReach") {
      EXPECT_EQ(in_air, 0) << id;
    }
  }
}

TEST(Episode, TruncatedAtFiftyNeverTerminated) {
  Env env("FetchPush");
  env.reset(1);
  for (int t = 0; t < 50; ++t) {
    const aacher_step_result r = env.step({0.3f, -0.2f, 0.1f, 0});
    EXPECT_EQ(r.terminated, 0);
    EXPECT_EQ(r.truncated, t == 49 ? 1 : 0) << t;
  }
  EXPECT_THROW(env.step({0, 0, 0, 0}), std::runtime_error);
  env.reset(AACHER_SEED_NONE);
  EXPECT_NO_THROW(env.step({0, 0, 0, 0}));
}

TEST(Reward, StepRewardEqualsComputeReward) {
  for (const char *type : {"sparse", "dense"}) {
    for (const char *id : kTasks) {
      Env env(id, {{"reward_type", type}});
      const auto *g =
          static_cast<const aacher_goal_env *>(env.raw()->get_extension(env.raw(), AACHER_GOAL_ENV_EXTENSION));
      aacher_goal_reward *rw = g->create_reward(env.raw());
      std::mt19937 rng(7);
      std::uniform_real_distribution<float> u(-1, 1);
      for (uint64_t ep = 0; ep < 2; ++ep) {
        env.reset(ep + 11);
        for (int t = 0; t < 50; ++t) {
          const aacher_step_result r = env.step({u(rng), u(rng), u(rng), u(rng)});
          float want = 0, succ = 0;
          ASSERT_EQ(rw->compute_reward(rw, 1, env.achieved().data(), env.desired().data(), &want), AACHER_OK);
          ASSERT_EQ(rw->is_success(rw, 1, env.achieved().data(), env.desired().data(), &succ), AACHER_OK);
          EXPECT_EQ(r.reward, double(want)) << id << " " << type << " t=" << t;
          EXPECT_EQ(r.success, succ == 1.0f ? 1 : 0);
          const float d = env.goal_distance();
          if (std::string(type) == "sparse")
            EXPECT_EQ(want, d > 0.05f ? -1.0f : 0.0f);
          else
            EXPECT_NEAR(want, -d, 1e-6);
        }
      }
      rw->destroy(rw);
    }
  }
}

TEST(Reward, DetachedRewardOutlivesInstanceAndIsVectorised) {
  aacher_goal_reward *rw = nullptr;
  {
    Env env("FetchPush", {{"distance_threshold", "0.1"}});
    const auto *g =
        static_cast<const aacher_goal_env *>(env.raw()->get_extension(env.raw(), AACHER_GOAL_ENV_EXTENSION));
    rw = g->create_reward(env.raw());
  }
  const float a[9] = {0, 0, 0, 1, 1, 1, 0, 0, 0};
  const float d[9] = {0.05f, 0, 0, 1, 1, 1.2f, 0, 0.099f, 0};
  float r[3], s[3];
  ASSERT_EQ(rw->compute_reward(rw, 3, a, d, r), AACHER_OK);
  ASSERT_EQ(rw->is_success(rw, 3, a, d, s), AACHER_OK);
  EXPECT_EQ(r[0], 0.0f);
  EXPECT_EQ(r[1], -1.0f);
  EXPECT_EQ(r[2], 0.0f);
  EXPECT_EQ(s[0], 1.0f);
  EXPECT_EQ(s[1], 0.0f);
  EXPECT_EQ(s[2], 1.0f);
  rw->destroy(rw);
}

// Same seed => the same episode bit for bit: after other episodes on the same instance, and on another instance.
TEST(Determinism, SeededEpisodesAreBitIdentical) {
  for (const char *id : kTasks) {
    auto record = [&](Env &env, uint64_t seed) {
      std::vector<float> trace;
      std::mt19937 rng(123);
      std::uniform_real_distribution<float> u(-1, 1);
      env.reset(seed);
      for (int t = 0; t <= 50; ++t) {
        trace.insert(trace.end(), env.obs().begin(), env.obs().end());
        trace.insert(trace.end(), env.achieved().begin(), env.achieved().end());
        trace.insert(trace.end(), env.desired().begin(), env.desired().end());
        if (t < 50) trace.push_back(static_cast<float>(env.step({u(rng), u(rng), u(rng), u(rng)}).reward));
      }
      return trace;
    };
    Env a(id), b(id);
    const std::vector<float> first = record(a, 42);
    const std::vector<float> other = record(a, 43);
    const std::vector<float> again = record(a, 42);
    ASSERT_EQ(first.size(), again.size());
    EXPECT_EQ(std::memcmp(first.data(), again.data(), first.size() * sizeof(float)), 0) << id << ": same instance";
    record(b, 7);
    const std::vector<float> twin = record(b, 42);
    EXPECT_EQ(std::memcmp(first.data(), twin.data(), first.size() * sizeof(float)), 0) << id << ": two instances";
    EXPECT_NE(std::memcmp(first.data(), other.data(), first.size() * sizeof(float)), 0) << id << ": seeds differ";
  }
}

// The host may step instances on a thread pool: concurrent instances must give the sequential results.
TEST(Determinism, ConcurrentInstancesMatchSequential) {
  auto trace = [](const char *id, uint64_t seed) {
    Env env(id);
    std::vector<float> out;
    std::mt19937 rng(static_cast<unsigned>(seed));
    std::uniform_real_distribution<float> u(-1, 1);
    for (int ep = 0; ep < 2; ++ep) {
      env.reset(seed + static_cast<uint64_t>(ep));
      for (int t = 0; t < 50; ++t) {
        env.step({u(rng), u(rng), u(rng), u(rng)});
        out.insert(out.end(), env.obs().begin(), env.obs().end());
      }
    }
    return out;
  };
  const std::vector<float> a = trace("FetchPickAndPlace", 1), b = trace("FetchPush", 2);
  std::vector<float> ca, cb;
  std::thread ta([&] { ca = trace("FetchPickAndPlace", 1); });
  std::thread tb([&] { cb = trace("FetchPush", 2); });
  ta.join();
  tb.join();
  ASSERT_EQ(a.size(), ca.size());
  ASSERT_EQ(b.size(), cb.size());
  EXPECT_EQ(std::memcmp(a.data(), ca.data(), a.size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(b.data(), cb.data(), b.size() * sizeof(float)), 0);
}

// The arm reaches the corners of the goal region, with the gripper pointing down.
TEST(Workspace, GripperReachesTheGoalRegion) {
  Env env("FetchReach");
  int worst_seed = -1;
  float worst = 0;
  for (float x : {1.19f, 1.49f})
    for (float y : {0.6f, 0.9f})
      for (float z : {0.425f, 0.875f}) {
        env.reset(1);
        for (int t = 0; t < 30; ++t) env.step(towards(env.grip(), {x, y, z}, -1));
        const float e = dist(env.grip(), {x, y, z});
        if (e > worst) worst = e, worst_seed = static_cast<int>(x * 100 + y * 10 + z);
      }
  EXPECT_LT(worst, 0.01f) << "corner " << worst_seed;
}

// Gymnasium's gripper follows a soft weld to its mocap; ours goes through the arm's joint limits. After three
// steps at full speed along an axis the gripper must stop where it is, not swing on: a sideways swing of 3 cm (it
// was, with the upper-arm roll at 100 N m) is more than the fingers' slack around the box.
TEST(Workspace, GripperStopsAfterAFullSpeedMove) {
  Env env("FetchPickAndPlace");
  for (int axis = 0; axis < 3; ++axis)
    for (float sign : {-1.f, 1.f}) {
      env.reset(3);
      std::array<float, 4> a{0, 0, 0, 0};
      a[static_cast<size_t>(axis)] = sign;
      for (int t = 0; t < 3; ++t) env.step(a);
      std::vector<V3> after{env.grip()};
      for (int t = 0; t < 3; ++t) {
        env.step({0, 0, 0, 0});
        after.push_back(env.grip());
      }
      float swing = 0;
      for (const V3 &p : after) swing = std::max(swing, dist(p, after.back()));
      EXPECT_LT(swing, 0.01f) << "axis " << axis << " sign " << sign;
    }
}

// A step moves the gripper what Gymnasium's moves: 0.63-0.66 of 0.05 a along each axis once under way
// (plugins/mujoco_fetch on its pick_and_place.xml); the earlier accumulated command moved it the whole 0.05 a.
TEST(Workspace, GripperMovesPerStepAsGymnasiums) {
  for (const char *command : {"relative", "accumulated"}) {
    Env env("FetchPickAndPlace", {{"grip_command", command}});
    const bool relative = std::string(command) == "relative";
    for (int axis = 0; axis < 3; ++axis)
      for (float a_axis : {1.0f, 0.2f, -0.2f}) {
        env.reset(0);
        std::array<float, 4> a{0, 0, 0, 0};
        a[static_cast<size_t>(axis)] = axis == 2 ? std::fabs(a_axis) : a_axis;  // up: clear of the table
        env.step(a);
        const float before = env.grip()[static_cast<size_t>(axis)];
        env.step(a);
        const float fraction = (env.grip()[static_cast<size_t>(axis)] - before) / (0.05f * a[static_cast<size_t>(axis)]);
        if (relative)
          EXPECT_NEAR(fraction, 0.65f, 0.03f) << "axis " << axis << " a " << a[static_cast<size_t>(axis)];
        else
          EXPECT_NEAR(fraction, 1.0f, 0.05f) << "axis " << axis << " a " << a[static_cast<size_t>(axis)];
      }
  }
}

TEST(Scripted, ReachSucceeds) {
  Env env("FetchReach");
  int ok = 0;
  for (uint64_t s = 0; s < 10; ++s)
    ok += run_episode(env, s, [](const Env &e, int) { return towards(e.grip(), goal_of(e), -1); });
  EXPECT_EQ(ok, 10);
}

// Also at Gymnasium's box-table friction 1.0, where a push at the box's mid-height is at the tipping limit
// (measured: 7/10 against 10/10 at 0.5; PickAndPlace 10/12 against 12/12).
TEST(Scripted, PushSucceeds) {
  for (const auto &[friction, least] : {std::pair{"0.5", 8}, std::pair{"1.0", 6}}) {
    Env env("FetchPush", {{"box_friction", friction}});
    int ok = 0;
    for (uint64_t s = 0; s < 10; ++s) ok += run_episode(env, s, push_policy);
    EXPECT_GE(ok, least) << ok << "/10 at box_friction " << friction;
    std::printf("scripted push success %d/10 at box_friction %s\n", ok, friction);
  }
}

TEST(Scripted, PickAndPlaceSucceedsInAir) {
  for (const auto &[friction, least] : {std::pair{"0.5", 10}, std::pair{"1.0", 9}}) {
    Env env("FetchPickAndPlace", {{"box_friction", friction}});
    int ok = 0, in_air = 0;
    for (uint64_t s = 0; s < 12; ++s) {
      PickPolicy p;
      const bool success = run_episode(env, s, std::ref(p));
      ok += success;
      if (env.desired()[2] > kTable + 0.06f) {
        ++in_air;
        EXPECT_GT(env.object()[2], kTable + 0.05f) << "seed " << s << ": box not lifted at box_friction " << friction;
      }
    }
    EXPECT_GE(in_air, 3);
    EXPECT_GE(ok, least) << ok << "/12 at box_friction " << friction;
    std::printf("scripted pick-and-place success %d/12 at box_friction %s, %d in-air goals\n", ok, friction, in_air);
  }
}

TEST(Scripted, SlideSucceedsOnAFractionOfSeeds) {
  Env env("FetchSlide");
  int ok = 0, moved = 0;
  const int n = 20;
  for (uint64_t s = 0; s < n; ++s) {
    env.reset(s);
    const V3 start = env.object();
    SlidePolicy p;
    ok += run_episode(env, s, std::ref(p));
    moved += dist_xy(env.object(), start) > 0.2f;
  }
  EXPECT_GE(moved, n * 3 / 4) << "the puck should really slide";
  // Measured 5/20 (3/20 with the earlier accumulated grip command, 4/20 at puck_friction 0.2): the gripper's flat,
  // fixed-yaw fingers push a round puck off the line for diagonal goals.
  EXPECT_GE(ok, 3) << ok << "/" << n;
  std::printf("scripted slide success %d/%d, puck slid > 0.2 m in %d\n", ok, n, moved);
}

// The fingers strike the puck along x while also moving sideways (45 degrees); their friction on it
// (`puck_friction`) drags it sideways during the strike. Returns the puck's path angle from x in degrees, per seed.
std::vector<double> slide_strike_angles(const char *puck_friction) {
  Env env("FetchSlide", {{"puck_friction", puck_friction}});
  std::vector<double> angles;
  for (uint64_t s = 0; s < 8; ++s) {
    env.reset(s);
    const V3 p0 = env.object();
    const V3 above{p0[0] - 0.09f, p0[1], p0[2] + 0.06f}, down{p0[0] - 0.09f, p0[1], p0[2] + 0.01f},
        behind{p0[0] - 0.045f, p0[1], p0[2] + 0.01f};
    for (const V3 &target : {above, down, behind})
      for (int k = 0; k < 12; ++k) env.step(towards(env.grip(), target, -1));
    EXPECT_LT(dist_xy(env.object(), p0), 0.005f) << "seed " << s << ": the puck moved while lining up";
    for (int k = 0; k < 6; ++k) env.step({0.4f, 0.4f, 0, -1});
    const V3 p1 = env.object();
    angles.push_back(std::atan2(p1[1] - p0[1], p1[0] - p0[0]) * 180.0 / M_PI);
  }
  return angles;
}

TEST(Contact, FingersDragThePuckByItsFriction) {
  const std::vector<double> low = slide_strike_angles("0.2"), high = slide_strike_angles("1.0");
  double mean = 0;
  int more = 0;
  for (size_t k = 0; k < low.size(); ++k) {
    mean += (high[k] - low[k]) / double(low.size());
    more += high[k] > low[k];
  }
  // Measured: 8 of 8 seeds, 4.2 degrees more on average (a small effect: a disc turns a third of a rim impulse
  // into spin).
  std::printf("puck path under a 45-degree strike: %d of %zu seeds go more sideways at puck_friction 1.0 than 0.2, "
              "by %.1f degrees on average\n", more, low.size(), mean);
  EXPECT_GE(more, 6);
  EXPECT_GT(mean, 1.0);
}

// Gymnasium's Fetch scenes have a floor at z = 0; without one a box pushed off the table falls on for metres, and
// its height and velocity blow up the observation normaliser's statistics.
TEST(Floor, ABoxPushedOffTheTableLandsOnIt) {
  for (const char *floor : {"true", "false"}) {
    Env env("FetchPush", {{"floor", floor}});
    env.reset(0);
    V3 start{};
    float lowest = 1.0f;
    for (int t = 0; t < 50; ++t) {
      const V3 grip = env.grip(), box = env.object();
      if (t == 0) start = {box[0] - 0.07f, box[1], box[2]};
      // Above the point behind the box, down to it, then on along +x through the table's far edge.
      std::array<float, 4> a = t < 12   ? towards(grip, {start[0], start[1], start[2] + 0.1f}, -1)
                               : t < 22 ? towards(grip, start, -1)
                                        : std::array<float, 4>{1, 0, 0, -1};
      env.step(a);
      lowest = std::min(lowest, env.object()[2]);
    }
    if (std::string(floor) == "true")
      EXPECT_NEAR(env.object()[2], 0.025f, 0.01f) << "the box should rest on the floor";
    else
      EXPECT_LT(lowest, -0.5f) << "without the floor the box falls on";
  }
}

// PickAndPlace's finger command is relative, as Gymnasium's finger position actuators are: each finger's target is its
// opening now plus a[3] metres, clipped to 0..0.05, so a[3] = 0 holds whatever opening the fingers have.
TEST(Fingers, ZeroActionHoldsTheOpening) {
  Env env("FetchPickAndPlace");
  env.reset(0);
  auto expect_opening = [&](float want, float tol, const char *when) {
    EXPECT_NEAR(env.obs()[9], want, tol) << when;
    EXPECT_NEAR(env.obs()[10], want, tol) << when;
  };
  auto steps = [&](float a3, int n) {
    for (int t = 0; t < n; ++t) env.step({0, 0, 0, a3});
  };
  steps(0, 5);
  expect_opening(0, 1e-3f, "closed at the start, a[3] = 0");
  steps(1, 4);
  expect_opening(0.05f, 1e-3f, "a[3] = 1: fully open");
  steps(0, 10);
  expect_opening(0.05f, 1e-3f, "open, a[3] = 0");
  steps(-0.02f, 1);
  expect_opening(0.03f, 2e-3f, "one step of a[3] = -0.02 from open");
  steps(0, 10);
  expect_opening(0.03f, 2e-3f, "part open, a[3] = 0");
  steps(-1, 4);
  expect_opening(0, 1e-3f, "a[3] = -1: shut");
}

// baselines' behaviour policy around an untrained actor (30 % uniform actions, else N(0, 0.2) clipped): how often
// it moves the PickAndPlace box, the first contacts HER learns from. FETCH_EXPLORE_EPISODES sets the episode count
// (default 400: at 200 the count of one compiler's rounding sat at the threshold; the README's numbers are from 800).
TEST(Explore, PickAndPlaceExplorationTouchesTheBox) {
  const char *env_n = std::getenv("FETCH_EXPLORE_EPISODES");
  const int n = env_n ? std::max(1, std::atoi(env_n)) : 400;
  Env env("FetchPickAndPlace");
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> u(-1, 1), p(0, 1);
  std::normal_distribution<float> g(0, 0.2f);
  int moved = 0, lifted = 0;
  long steps = 0, wide = 0;  // steps with a finger gap >= 6 cm (the box is 5 cm wide)
  for (int s = 0; s < n; ++s) {
    env.reset(1000 + static_cast<uint64_t>(s));
    const V3 start = env.object();
    float farthest = 0, highest = start[2];
    for (int t = 0; t < 50; ++t) {
      std::array<float, 4> a;
      if (p(rng) < 0.3f)
        for (float &x : a) x = u(rng);
      else
        for (float &x : a) x = std::clamp(g(rng), -1.0f, 1.0f);
      env.step(a);
      farthest = std::max(farthest, dist(env.object(), start));
      highest = std::max(highest, env.object()[2]);
      wide += env.obs()[9] + env.obs()[10] >= 0.06f;
      ++steps;
    }
    moved += farthest > 0.01f;
    lifted += highest > start[2] + 0.02f;
  }
  std::printf("PickAndPlace exploration, %d episodes: box moved > 1 cm in %d, lifted > 2 cm in %d; finger gap >= 6 cm "
              "in %.3f of steps\n",
              n, moved, lifted, double(wide) / double(steps));
  // Moved: measured 15/400 and 27/800 (GCC -O3); with `grip_command: accumulated` 31/400 and 67/800, with the
  // upper-arm roll at 100 N m (fetch_roll100.urdf) 77/800, from a start at z 0.58 38/800. Gymnasium's own model
  // (plugins/mujoco_fetch) under the same exploration: 44 of 800.
  EXPECT_GE(moved, n / 40) << moved << "/" << n;
  // Lifted: only a grasp lifts the box, and random finger commands rarely make one (0/400 measured; 1-6/800
  // with the accumulated command). A box that rises in more than 2 % of episodes is thrown up by contacts.
  EXPECT_LE(lifted, moved);
  EXPECT_LE(lifted, n / 50) << lifted << "/" << n;
  // The relative finger command opens the fingers under this noise: a gap of 6 cm or more in 0.347 of the steps
  // (an absolute command, opening 0.025 (a[3] + 1), gave 0.214).
  EXPECT_GE(double(wide) / double(steps), 0.3);
}

TEST(Random, RarelySucceeds) {
  for (const char *id : {"FetchPush", "FetchSlide", "FetchPickAndPlace"}) {
    Env env(id);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-1, 1);
    int ok = 0;
    for (uint64_t s = 0; s < 20; ++s)
      ok += run_episode(env, 100 + s, [&](const Env &, int) {
        return std::array<float, 4>{u(rng), u(rng), u(rng), u(rng)};
      });
    EXPECT_LE(ok, 4) << id << ": random success " << ok << "/20";
    std::printf("%s: random policy success %d/20\n", id, ok);
  }
}
