"""AACHER's plugins in Python: goal envs with Gymnasium's API and the agents, through the host's own code.

    import aacher
    env = aacher.make("FetchPush", reward_type="dense")
    agent = aacher.make_agent("aacher", env, ensemble="A2C2")
    obs, info = env.reset(seed=1)
    obs, reward, terminated, truncated, info = env.step(agent.act(obs))

Plugins are found as `aacher` finds them (AACHER_PLUGIN_PATH, then an installed tree's lib/aacher/plugins, found
from this package's extension, or the build tree's plugin folders), once per process. Bad settings raise
ConfigError (a ValueError) with the CLI's message; a plugin's failure raises RuntimeError. `aacher.gym.register()`
registers with Gymnasium, when it is installed, every env id that makes with no arguments.
"""

from aacher._aacher import ConfigError, __version__, eval_seeds
from aacher.agents import Agent, make_agent
from aacher.envs import GoalEnv, make, plugins

__all__ = ["Agent", "ConfigError", "GoalEnv", "eval_seeds", "gym", "make", "make_agent", "plugins", "__version__"]


def __getattr__(name):
    # aacher.gym imports gymnasium; only load it when asked for.
    if name == "gym":
        import aacher.gym

        return aacher.gym
    raise AttributeError(f"module 'aacher' has no attribute {name!r}")
