"""A policy trained by `aacher train` runs in a Python loop with the same results as `aacher eval`: the same test
episodes (aacher.eval_seeds), so the same success rate exactly, and the same mean Q."""

import os
import subprocess
import tempfile
import unittest

import numpy as np

import aacher

AACHER = os.environ["AACHER_BIN"]
SEED = 3
ENV = {"dim": 2, "max_episode_steps": 25}
AGENT = {"ensemble": "A2C2", "hidden": 32, "layers": 2, "batch_size": 64, "polyak": 0.95}
EPISODES = 40


def yaml_map(d):
    return "{" + ", ".join(f"{k}: {v}" for k, v in d.items()) + "}"


def cli_eval(config, checkpoint):
    out = subprocess.run([AACHER, "eval", config, "--checkpoint", checkpoint,
                          "--set", f"train.test_episodes={EPISODES}"], capture_output=True, text=True, check=True).stdout
    metrics = dict(line.split() for line in out.splitlines() if line.startswith("test/"))
    return float(metrics["test/success_rate"]), float(metrics["test/mean_Q"])


def python_eval(agent, env):
    """aacher eval's test episodes in a plain Python loop: the success of each episode's last step, and the
    mean over all steps of Q at the mean action."""
    successes, q_sum, steps = [], 0.0, 0
    for seed in aacher.eval_seeds(SEED, EPISODES):
        obs, _ = env.reset(seed=seed)
        while True:
            action, q = agent.act(obs, explore=False, return_q=True)
            q_sum += float(q)
            steps += 1
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        successes.append(info["is_success"])
    return successes, q_sum / steps


class CheckpointInPython(unittest.TestCase):
    def test_same_success_as_aacher_eval(self):
        with tempfile.TemporaryDirectory() as tmp:
            config = os.path.join(tmp, "pm.yaml")
            with open(config, "w") as f:
                f.write(f"seed: {SEED}\nenv: {yaml_map(dict(id='PointMass', **ENV))}\n"
                        f"agent: {yaml_map(dict(id='aacher', **AGENT))}\n"
                        "train: {epochs: 8, cycles: 10, episodes_per_cycle: 2, batches_per_cycle: 10, test_episodes: 4}\n")
            run = os.path.join(tmp, "run")
            subprocess.run([AACHER, "train", config, "--run-dir", run], check=True, capture_output=True)
            cli_success, cli_q = cli_eval(os.path.join(run, "config.yaml"), run)

            env = aacher.make("PointMass", **ENV)
            agent = aacher.make_agent("aacher", env, **AGENT)
            loaded = agent.load(run)
            self.assertTrue(loaded.endswith(os.path.join("checkpoints", "epoch_0007.agent")), loaded)
            successes, q = python_eval(agent, env)
            print(f"aacher eval: success {cli_success}, mean Q {cli_q}; Python: success {np.mean(successes)}, "
                  f"mean Q {q}")
            self.assertEqual(round(cli_success * EPISODES), sum(successes))
            self.assertAlmostEqual(cli_success, float(np.mean(successes)), places=6)
            self.assertAlmostEqual(cli_q, q, delta=1e-5 * max(1.0, abs(cli_q)))
            # Not a foregone result: some episodes succeed and some fail after this short training.
            self.assertTrue(0 < sum(successes) < EPISODES, successes)

            # The checkpoints folder and the agent file name the same checkpoint.
            for other in (os.path.join(run, "checkpoints"), loaded):
                fresh = aacher.make_agent("aacher", env, **AGENT)
                fresh.load(other)
                self.assertEqual(python_eval(fresh, env)[0], successes)

            # A run's checkpoint is refused by another agent id, naming both.
            ddpg = aacher.make_agent("ddpg_her", env, hidden=32, layers=2)
            with self.assertRaisesRegex(RuntimeError, "written by agent 'aacher', this config uses 'ddpg_her'"):
                ddpg.load(run)


if __name__ == "__main__":
    unittest.main()
