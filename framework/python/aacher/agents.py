"""Agent plugins driven from Python: act on goal-env observations, learn from stored episodes, load checkpoints."""

import numpy as np

from aacher import _aacher
from aacher.envs import leading_shape


class Agent:
    """One agent instance, set up with an env's spaces and reward function. act(obs) takes an observation dict (one,
    or a batch with leading dimensions) and returns actions; store_episodes, train and update_targets are the
    steps of the host's loop; load(checkpoint) restores a run's agent."""

    def __init__(self, agent_id, env, plugin=None, seed=0, trained_on=None, **settings):
        self._agent = _aacher.Agent(agent_id, env._env, plugin, seed, settings, trained_on or "")
        self._obs_shape = tuple(env.observation_space[env._env.goal_keys[0]].shape)
        self._goal_shape = tuple(env.observation_space[env._env.goal_keys[2]].shape)
        self._keys = env._env.goal_keys

    @property
    def agent_id(self):
        return self._agent.id

    @property
    def settings(self):
        """Every setting of the agent, defaults filled in, as the plugin received them."""
        return self._agent.settings

    def act(self, obs, explore=False, return_q=False):
        """Actions for obs["observation"] and obs["desired_goal"]: the mean action, or with explore=True the
        training noise added. With return_q also the critics' mean Q at those actions."""
        o = np.asarray(obs[self._keys[0]], np.float32)
        g = np.asarray(obs[self._keys[2]], np.float32)
        lead = leading_shape(o.shape, self._obs_shape, "act(): observation")
        action, q = self._agent.act(o.reshape(-1, int(np.prod(self._obs_shape, dtype=np.int64))),
                                    g.reshape(-1, int(np.prod(self._goal_shape, dtype=np.int64))), explore, return_q)
        action = action.reshape(lead + action.shape[1:])
        if not return_q:
            return action
        return action, (q.reshape(lead) if lead else q[0])

    def store_episodes(self, episodes):
        """Stores finished episodes in the replay buffer (and updates the normaliser). Each is a dict of arrays:
        observation and achieved_goal with T+1 rows (the last one after the final step), desired_goal and action
        with T rows, T at most the env's max_episode_steps; and "terminated", true when the last step reported
        it (default false), so the critic does not bootstrap past a terminal state, as in `aacher train`."""
        rows = []
        for ep in episodes:
            arrays = [np.asarray(ep[k], np.float32) for k in ("observation", "achieved_goal", "desired_goal", "action")]
            rows.append(tuple(a.reshape(a.shape[0], -1) if a.ndim > 2 else a for a in arrays) +
                        (bool(ep.get("terminated", False)),))
        self._agent.store_episodes(rows)

    def train(self, batches=1):
        """Runs `batches` training batches (one gradient step each)."""
        self._agent.train(batches)

    def update_targets(self):
        """Moves the target networks towards the current ones (once per cycle in the host's loop)."""
        self._agent.update_targets()

    def metrics(self):
        """The agent's metrics since the last call (losses, normaliser statistics, ...), name -> value."""
        return self._agent.metrics()

    def save(self, path, replay=False):
        """Writes the agent's whole learning state (with the replay buffer when replay=True) to path."""
        self._agent.save(str(path), replay)

    def load(self, checkpoint):
        """Restores a checkpoint: a run folder of `aacher train` (its latest complete epoch), its checkpoints
        folder, or an agent file. A run's checkpoint must be of this agent and env; the agent must have the
        settings it was trained with (make_agent's trained_on names another env). Returns the agent file loaded."""
        return self._agent.load(str(checkpoint))

    def __repr__(self):
        return f"<aacher.Agent {self.agent_id} ({self._agent.plugin})>"


def make_agent(agent_id, env, plugin=None, seed=0, trained_on=None, **settings):
    """An agent for env: agent_id a descriptor id (aacher, ddpg_her), settings its settings. seed plays the part of
    a config's top-level seed: the agent starts as `aacher train` with that seed starts it. trained_on names
    another env id with env's spaces: the agent then loads that env's checkpoints (which are otherwise refused)
    and plays them on env, e.g. a policy trained on MujocoFetchPickAndPlace played on FetchPickAndPlace."""
    return Agent(agent_id, env, plugin=plugin, seed=seed, trained_on=trained_on, **settings)
