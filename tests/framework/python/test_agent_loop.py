"""A short training loop written in Python: DDPG+HER learns PointMass with the host's schedule (cycles of exploring
episodes, store, training batches, one target update), and a saved agent acts as the trained one."""

import os
import tempfile
import unittest

import numpy as np

import aacher


def episode(env, agent, seed, explore):
    """One episode as store_episodes takes it, and its final success."""
    obs, _ = env.reset(seed=seed)
    rows = {k: [obs[k]] for k in ("observation", "achieved_goal")}
    rows["desired_goal"], rows["action"] = [], []
    while True:
        action = agent.act(obs, explore=explore)
        rows["desired_goal"].append(obs["desired_goal"])
        rows["action"].append(action)
        obs, _, terminated, truncated, info = env.step(action)
        rows["observation"].append(obs["observation"])
        rows["achieved_goal"].append(obs["achieved_goal"])
        if terminated or truncated:
            return {k: np.stack(v) for k, v in rows.items()}, info["is_success"]


def success_rate(env, agent, seeds):
    return float(np.mean([episode(env, agent, s, explore=False)[1] for s in seeds]))


class TrainingLoop(unittest.TestCase):
    def test_pointmass_is_learned(self):
        env = aacher.make("PointMass")
        agent = aacher.make_agent("ddpg_her", env, seed=1, hidden=64, layers=2, batch_size=256, polyak=0.9)
        test_seeds = range(1000, 1020)
        before = success_rate(env, agent, test_seeds)
        seed, history = 0, []
        for epoch in range(10):
            for cycle in range(10):
                episodes = []
                for _ in range(2):
                    seed += 1
                    episodes.append(episode(env, agent, seed, explore=True)[0])
                agent.store_episodes(episodes)
                agent.train(20)
                agent.update_targets()
            history.append(success_rate(env, agent, test_seeds))
            metrics = agent.metrics()
            self.assertTrue(np.isfinite(metrics["train/critic_loss"]), metrics)
        print("test success before training", before, "after each epoch", history)
        self.assertLessEqual(before, 0.3)
        self.assertGreaterEqual(history[-1], 0.9)

        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "trained.agent")
            agent.save(path, replay=True)
            copy = aacher.make_agent("ddpg_her", env, seed=2, hidden=64, layers=2, batch_size=256, polyak=0.9)
            self.assertEqual(copy.load(path), path)
        obs, _ = env.reset(seed=5)
        batch = {k: np.stack([obs[k], obs[k] * 0.5]) for k in obs}
        np.testing.assert_array_equal(copy.act(batch), agent.act(batch))
        a, q = copy.act(obs, return_q=True)
        self.assertEqual(a.shape, (2,))
        self.assertIsInstance(q, np.float32)
        actions, qs = copy.act(batch, return_q=True)
        self.assertEqual((actions.shape, qs.shape), ((2, 2), (2,)))
        np.testing.assert_array_equal(actions[0], a)


if __name__ == "__main__":
    unittest.main()
