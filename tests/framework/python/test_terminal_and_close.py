"""What the CLI does for an agent and an env, the Python module does too: episodes that reached a terminal state are
stored with their flag (through the agent's aacher.terminal_episodes/1 extension), and closing an env whose destroy
takes its time (a hardware env stopping its arm) lets other Python threads run. With the experiment tests' plugins
(EXP_TEST_PLUGIN): ExpPoint, which can sleep in destroy, and ExpLinear, which counts the terminal flags it
receives."""

import os
import threading
import time
import unittest

import numpy as np

import aacher

PLUGIN = os.environ.get("EXP_TEST_PLUGIN", "")


def random_episode(env, rng, seed, steps):
    obs, _ = env.reset(seed=seed)
    rows = {k: [obs[k]] for k in ("observation", "achieved_goal")}
    rows["desired_goal"], rows["action"] = [], []
    for _ in range(steps):
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        rows["desired_goal"].append(obs["desired_goal"])
        rows["action"].append(action)
        obs, _, _, _, _ = env.step(action)
        rows["observation"].append(obs["observation"])
        rows["achieved_goal"].append(obs["achieved_goal"])
    return {k: np.stack(v) for k, v in rows.items()}


@unittest.skipUnless(os.path.isfile(PLUGIN), "the experiment tests' plugins are not built")
class LikeTheCli(unittest.TestCase):
    def test_terminal_flags_reach_the_agent(self):
        env = aacher.make("ExpPoint", plugin=PLUGIN)
        agent = aacher.make_agent("ExpLinear", env, plugin=PLUGIN)
        rng = np.random.default_rng(1)
        episodes = [random_episode(env, rng, seed, 5) for seed in range(4)]
        episodes[1]["terminated"] = True  # as if its last step had reported terminated
        episodes[3]["terminated"] = np.True_
        agent.store_episodes(episodes)
        self.assertEqual(agent.metrics()["stats/terminal_episodes"], 2)
        self.assertEqual(agent.metrics()["buffer/transitions"], 20)
        agent.store_episodes([random_episode(env, rng, 9, 3)])  # no flag: not terminated
        self.assertEqual(agent.metrics()["stats/terminal_episodes"], 2)

    def test_close_releases_the_gil(self):
        env = aacher.make("ExpPoint", plugin=PLUGIN, destroy_delay_ms=1000)
        env.reset(seed=1)
        ticks = [0]
        done = threading.Event()

        def close():
            env.close()
            done.set()

        closer = threading.Thread(target=close)
        start = time.monotonic()
        closer.start()
        while not done.is_set() and time.monotonic() - start < 10:
            ticks[0] += 1
            time.sleep(0.01)
        closer.join()
        elapsed = time.monotonic() - start
        self.assertGreaterEqual(elapsed, 0.9)
        # Holding the GIL through destroy, close() would stop this loop for the whole second.
        self.assertGreater(ticks[0], 20, f"{ticks[0]} ticks in {elapsed:.2f} s of close()")


if __name__ == "__main__":
    unittest.main()
