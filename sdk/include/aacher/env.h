/* AACHER environment interface "aacher.env/1" and the goal-env extension "aacher.goal_env/1".
 *
 * Step semantics follow Gymnasium: reset(seed) starts an episode; step(action) advances it and reports
 * `terminated` (the task itself ended) and `truncated` (a time limit, a safety stop...). Observations are a
 * fixed list of named float32 tensors; a goal env names them "observation", "achieved_goal", "desired_goal".
 */
#ifndef AACHER_ENV_H
#define AACHER_ENV_H

#include "aacher/plugin.h"

#ifdef __cplusplus
extern "C" {
#endif

/* AACHER_ENV_INTERFACE, "aacher.env/1", is defined in plugin.h. */
#define AACHER_GOAL_ENV_EXTENSION "aacher.goal_env/1"

#define AACHER_MAX_RANK 4

/* The largest shapes a host sizes buffers for. It refuses an env whose spec() goes beyond them, naming the
 * tensor, before allocating anything: every dimension >= 1, at most AACHER_MAX_TENSOR_NUMEL elements per
 * observation tensor and action, max_episode_steps at most AACHER_MAX_EPISODE_STEPS, and one episode's arrays
 * (see aacher_episode: (T+1) x (obs + goal) + T x (goal + action) floats) at most AACHER_MAX_EPISODE_FLOATS. */
#define AACHER_MAX_TENSOR_NUMEL (UINT64_C(1) << 24)
#define AACHER_MAX_EPISODE_STEPS (UINT64_C(1) << 20)
#define AACHER_MAX_EPISODE_FLOATS (UINT64_C(1) << 28)

/* Element types. v1 hosts exchange observations and actions as float32 only. */
typedef int32_t aacher_dtype;
#define AACHER_DTYPE_F32 0

/* A tensor description, as Gymnasium's Box. */
typedef struct aacher_tensor_spec {
  const char *name;               /* [thread-safe] e.g. "observation", "achieved_goal", "desired_goal", "action" */
  aacher_dtype dtype;             /* [thread-safe] the element type: AACHER_DTYPE_F32, the only one in v1 */
  uint32_t rank;                  /* [thread-safe] 0..AACHER_MAX_RANK; numel = product of shape[0..rank), 1 for 0 */
  int64_t shape[AACHER_MAX_RANK]; /* [thread-safe] the first `rank` sizes, each >= 1; the rest unused */
  const float *low;               /* [thread-safe] numel lower bounds, in the tensor's units, or NULL when unbounded */
  const float *high;              /* [thread-safe] numel upper bounds, in the tensor's units, or NULL when unbounded */
} aacher_tensor_spec;

/* The shapes of an env instance. Valid for the instance's lifetime. */
typedef struct aacher_env_spec {
  uint32_t observation_count;             /* [thread-safe] number of observation tensors */
  const aacher_tensor_spec *observations; /* [thread-safe] in the order of the buffers passed to reset/step */
  aacher_tensor_spec action;              /* [thread-safe] a rank-1 bounded box */
  uint32_t max_episode_steps;             /* [thread-safe] the time limit: step number at which truncated is set */
} aacher_env_spec;

/* What one step returned: the caller's struct, filled by step(). */
typedef struct aacher_step_result {
  /* [instance] The step's reward, in the task's own units (the Fetch and AUBO tasks: -1 or 0 sparse, minus the
   * goal distance in metres or radians dense). Rounded to float it equals compute_reward on the goals the step
   * wrote. */
  double reward;
  int32_t terminated; /* [instance] 1 if the task reached a terminal state, else 0 */
  int32_t truncated;  /* [instance] 1 if the episode was cut short: time limit, safety stop, collision..., else 0 */
  int32_t success;    /* [instance] 1 if the task counts as solved at this step, 0 if not */
  /* [instance] NULL, or a JSON object with extra facts, e.g. {"reason":"protective stop"}. Valid until the next
   * call on this instance. */
  const char *info;
} aacher_step_result;

#define AACHER_SEED_NONE UINT64_MAX /* reset without reseeding: continue the instance's random stream */

typedef struct aacher_env aacher_env;
struct aacher_env {
  const aacher_descriptor *descriptor; /* [thread-safe] the descriptor this instance was created from */
  void *env_data;                      /* [instance] the plugin's own state; the host never touches it */

  /* [instance] Frees the instance; the host calls it once, never with NULL, and never uses `self` after. */
  void (*destroy)(aacher_env *self);
  /* [instance] The message of the last failed call, "" if none. Valid until the next call. */
  const char *(*last_error)(const aacher_env *self);
  /* [instance] The shapes. Never NULL. */
  const aacher_env_spec *(*spec)(const aacher_env *self);
  /* [instance] Starts an episode. `seed` reseeds the instance first unless it is AACHER_SEED_NONE: the same
   * seed reproduces the same episode bit for bit (unless the descriptor is NONDETERMINISTIC).
   * `observations[i]` points to numel floats for spec()->observations[i]; all are written. */
  aacher_status (*reset)(aacher_env *self, uint64_t seed, float *const *observations);
  /* [instance] Applies `action` (numel floats, within the action bounds; the env clips otherwise), writes the
   * new observations and fills `result`. Calling step after terminated/truncated without reset is an error. */
  aacher_status (*step)(aacher_env *self, const float *action, float *const *observations,
                        aacher_step_result *result);
  /* [instance] An extension table by id (e.g. AACHER_GOAL_ENV_EXTENSION), or NULL when not provided. */
  const void *(*get_extension)(const aacher_env *self, const char *extension_id);
};

/* A goal env's reward function: pure, vectorised, detached from any live instance so HER relabelling never
 * touches a simulator or a robot. */
typedef struct aacher_goal_reward aacher_goal_reward;
struct aacher_goal_reward {
  void *reward_data;        /* [thread-safe] the plugin's, read-only once created; the host never touches it */
  uint32_t goal_dim;        /* [thread-safe] elements per goal */
  /* [thread-safe] reward[k] = r(achieved[k], desired[k]) for k < n; goals are n x goal_dim, row-major.
   * Equals the reward step() reports for the same goals. */
  aacher_status (*compute_reward)(const aacher_goal_reward *self, uint32_t n, const float *achieved,
                                  const float *desired, float *reward);
  /* [thread-safe] success[k] = 1.0f if achieved[k] solves desired[k], else 0.0f, for k < n. Agrees with the
   * `success` step() reports for the same goals. */
  aacher_status (*is_success)(const aacher_goal_reward *self, uint32_t n, const float *achieved,
                              const float *desired, float *success);
  /* [main-thread] Frees it; the host calls it once, after its last compute_reward or is_success. */
  void (*destroy)(aacher_goal_reward *self);
};

/* The extension table a goal env returns for AACHER_GOAL_ENV_EXTENSION; valid for the instance's lifetime. */
typedef struct aacher_goal_env {
  uint32_t observation_index;   /* [thread-safe] index into spec()->observations of "observation" */
  uint32_t achieved_goal_index; /* [thread-safe] index of "achieved_goal" */
  uint32_t desired_goal_index;  /* [thread-safe] index of "desired_goal" */
  /* [instance] Creates a reward function with this instance's reward settings. It stays valid after the
   * instance is destroyed (until deinit) and must be freed with its destroy(). NULL on failure (last_error). */
  aacher_goal_reward *(*create_reward)(const aacher_env *self);
} aacher_goal_env;

/* Optional: an env whose reset or step can block (on a robot, a network) returns this table for
 * AACHER_INTERRUPT_EXTENSION, so the host can end a blocked call when it is told to stop (SIGINT, SIGTERM). */
#define AACHER_INTERRUPT_EXTENSION "aacher.interrupt/1"
typedef struct aacher_interrupt {
  /* [thread-safe] The one call that may run while another call of the same instance runs: asks the instance to
   * stop. A reset or step in progress returns soon with an error, and so does every later one; destroy() still
   * follows and brings any hardware to its controlled stop. Never blocks; never called during or after
   * destroy(). */
  void (*interrupt)(aacher_env *self);
} aacher_interrupt;

#ifdef __cplusplus
}
#endif

#endif /* AACHER_ENV_H */
