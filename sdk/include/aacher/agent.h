/* AACHER agent interface "aacher.agent/1": the host drives the loop (docs/design.md, Algorithm), the agent owns
 * its networks, optimiser, normaliser and replay buffer.
 *
 * Call order: create -> setup -> { act, store_episodes, train, update_targets, metrics, save, load }* -> destroy.
 */
#ifndef AACHER_AGENT_H
#define AACHER_AGENT_H

#include "aacher/env.h"

#ifdef __cplusplus
extern "C" {
#endif

/* AACHER_AGENT_INTERFACE, "aacher.agent/1", is defined in plugin.h. */

/* What the agent learns on, given once to setup(): the struct and its arrays are valid during that call only
 * (the agent copies what it keeps), but for `reward`. */
typedef struct aacher_agent_setup {
  uint32_t obs_dim;                 /* [instance] elements of "observation" */
  uint32_t goal_dim;                /* [instance] elements of "achieved_goal" and "desired_goal" */
  uint32_t action_dim;              /* [instance] elements of the action */
  const float *action_low;          /* [instance] action_dim lower bounds, in the env's action units */
  const float *action_high;         /* [instance] action_dim upper bounds, in the env's action units */
  uint32_t max_episode_steps;       /* [instance] T: the longest episode store_episodes() will see, in steps */
  const aacher_goal_reward *reward; /* [instance] HER relabelling; valid until the agent is destroyed */
  const char *env_id;               /* [instance] descriptor id of the env, recorded in checkpoints */
  uint64_t seed;                    /* [instance] seeds every random stream of the agent */
  uint32_t threads;                 /* [instance] worker threads the agent may use (>= 1) */
} aacher_agent_setup;

/* One finished episode of T = steps transitions (T <= max_episode_steps; shorter when truncated early).
 * All arrays are row-major and only read during the call. */
typedef struct aacher_episode {
  uint32_t steps;              /* [instance] T, in steps (at most max_episode_steps) */
  const float *obs;            /* [instance] (T+1) x obs_dim: the observation before each step and after the last */
  const float *achieved_goal;  /* [instance] (T+1) x goal_dim, likewise */
  const float *desired_goal;   /* [instance] T x goal_dim: the goal at each step */
  const float *actions;        /* [instance] T x action_dim: the action of each step, in the env's action units */
} aacher_episode;

/* One entry of metrics(). */
typedef struct aacher_metric {
  const char *name;  /* [instance] e.g. "train/critic_loss"; baselines' names where they exist */
  /* [instance] Its value in the unit its name implies: a loss as the agent computes it, a mean or standard
   * deviation in the units of what it summarises, a count, a rate in 0..1. NaN when there is none yet. */
  double value;
} aacher_metric;

#define AACHER_SAVE_REPLAY 0x1u /* save(): include the replay buffer */

typedef struct aacher_agent aacher_agent;
struct aacher_agent {
  const aacher_descriptor *descriptor; /* [thread-safe] the descriptor this instance was created from */
  void *agent_data;                    /* [instance] the plugin's own state; the host never touches it */

  /* [instance] Frees the instance; the host calls it once, never with NULL, and never uses `self` after. */
  void (*destroy)(aacher_agent *self);
  /* [instance] The message of the last failed call, "" if none. Valid until the next call. */
  const char *(*last_error)(const aacher_agent *self);
  /* [instance] Sizes and allocates everything from the env's shapes. Called exactly once, before anything else. */
  aacher_status (*setup)(aacher_agent *self, const aacher_agent_setup *setup);
  /* [instance] Actions for n states: obs n x obs_dim, goal n x goal_dim -> action n x action_dim (within the
   * action bounds). explore = 1 adds the training noise; 0 gives the deterministic (mean) action. If q is not
   * NULL it receives n values: the critic's estimate at the returned action. */
  aacher_status (*act)(aacher_agent *self, uint32_t n, const float *obs, const float *goal, int32_t explore,
                       float *action, float *q);
  /* [instance] Stores n finished episodes in the replay buffer and updates the normaliser from them. */
  aacher_status (*store_episodes)(aacher_agent *self, uint32_t n, const aacher_episode *episodes);
  /* [instance] Runs `batches` training batches (one gradient step each). */
  aacher_status (*train)(aacher_agent *self, uint32_t batches);
  /* [instance] Moves the target networks towards the current ones (Polyak). */
  aacher_status (*update_targets)(aacher_agent *self);
  /* [instance] Name/value pairs describing the agent's state since the last call (losses, normaliser stats,
   * buffer size...). *out stays valid until the next call on this instance. */
  aacher_status (*metrics)(aacher_agent *self, const aacher_metric **out, uint32_t *count);
  /* [instance] Writes the whole learning state to `path` (a file the host names; the agent writes it
   * atomically). flags: AACHER_SAVE_*. */
  aacher_status (*save)(aacher_agent *self, const char *path, uint32_t flags);
  /* [instance] Restores a state written by save(). Refuses, with a message saying which, a file from another
   * agent, ensemble size or env shape, or a truncated/corrupted file; the agent is then unchanged. */
  aacher_status (*load)(aacher_agent *self, const char *path);
  /* [instance] An extension table by id, or NULL. */
  const void *(*get_extension)(const aacher_agent *self, const char *extension_id);
};

/* ------------------------------------------------------------------------------------------------ */
/* Agent extension "aacher.terminal_episodes/1": store_episodes() with each episode's terminal flag.
 *
 * An episode whose last step reported `terminated` (the task reached a terminal state, not a time limit or a
 * safety stop) has no future after that step, so its last transition's critic target must not bootstrap.
 * aacher_episode has no field for it (published structs never grow), so an agent that masks the bootstrap
 * offers this table from get_extension(); a host stores every episode through it when it is offered. An
 * episode can only terminate at its last step, so one flag per episode says it all. */

#define AACHER_TERMINAL_EPISODES_EXTENSION "aacher.terminal_episodes/1"

typedef struct aacher_terminal_episodes {
  /* [instance] As store_episodes(); terminated[k] is 1 when episode k's last step reported terminated, else 0
   * (n values, NULL only when n is 0). */
  aacher_status (*store_episodes)(aacher_agent *self, uint32_t n, const aacher_episode *episodes,
                                  const int32_t *terminated);
} aacher_terminal_episodes;

/* ------------------------------------------------------------------------------------------------ */
/* Agent extension "aacher.policy_snapshot/1": a frozen copy of the exploring policy that acts while the agent
 * trains, so a host can collect the next cycle's episodes on one core while the other runs train().
 *
 * take() copies what act() uses now (the actors and the observation/goal normalisers) into the snapshot; act()
 * then acts with that copy and the agent's exploration stream, whatever train() or update_targets() change
 * meanwhile. Threading: act() and last_error() may run on another thread while this instance runs train() or
 * update_targets(), and only those; take() and act() are never called concurrently with each other or with any
 * other function of the instance. A failed call's message is this table's last_error(), not the instance's (so
 * the two threads never write one message). */

#define AACHER_POLICY_SNAPSHOT_EXTENSION "aacher.policy_snapshot/1"

typedef struct aacher_policy_snapshot {
  /* [instance] Freezes the current policy into the snapshot. */
  aacher_status (*take)(aacher_agent *self);
  /* [beside-train] As the agent's act() without q, with the snapshot's policy (take() first). */
  aacher_status (*act)(aacher_agent *self, uint32_t n, const float *obs, const float *goal, int32_t explore,
                       float *action);
  /* [beside-train] The message of this table's last failed call, "" if none. Valid until its next call. */
  const char *(*last_error)(const aacher_agent *self);
} aacher_policy_snapshot;

/* ------------------------------------------------------------------------------------------------ */
/* Host extension "aacher.collective/1": present when the host runs as one of several workers (MPI ranks).
 * An agent that finds it sums gradients and normaliser statistics over all workers. */

#define AACHER_COLLECTIVE_EXTENSION "aacher.collective/1"

/* The table the host returns from get_extension(AACHER_COLLECTIVE_EXTENSION); valid until deinit(). */
typedef struct aacher_collective {
  uint32_t rank; /* [thread-safe] this worker, 0..size-1 */
  uint32_t size; /* [thread-safe] number of workers (>= 1) */
  /* [collective] Element-wise sum of `data` (n floats) over all workers, in place. */
  aacher_status (*allreduce_sum_f32)(const struct aacher_collective *self, float *data, uint64_t n);
  /* [collective] Element-wise sum of `data` (n doubles) over all workers, in place (normaliser sums and counts). */
  aacher_status (*allreduce_sum_f64)(const struct aacher_collective *self, double *data, uint64_t n);
  /* [collective] Overwrites `data` (n bytes) on every worker with rank 0's. */
  aacher_status (*broadcast)(const struct aacher_collective *self, void *data, uint64_t n);
  void *collective_data; /* [thread-safe] the host's; a plugin never touches it */
} aacher_collective;

#ifdef __cplusplus
}
#endif

#endif /* AACHER_AGENT_H */
