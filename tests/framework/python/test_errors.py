"""Settings errors are ConfigError (a ValueError) with the message `aacher train` prints for the same mistake in a
config file; a plugin's failure is a RuntimeError, and the process goes on."""

import os
import re
import subprocess
import tempfile
import unittest

import numpy as np

import aacher

AACHER = os.environ["AACHER_BIN"]

# (what Python is given, the same mistake in a config file's env and agent sections)
CASES = [
    (lambda: aacher.make("PointMass", dimm=2), "env: {id: PointMass, dimm: 2}"),
    (lambda: aacher.make("FetchPush", reward_type="dens"), "env: {id: FetchPush, reward_type: dens}"),
    (lambda: aacher.make("PointMass", dim=7), "env: {id: PointMass, dim: 7}"),
    (lambda: aacher.make("PointMass", dim="2"), 'env: {id: PointMass, dim: "2"}'),
    (lambda: aacher.make("PointMass", dim=1.5), "env: {id: PointMass, dim: 1.5}"),
    (lambda: aacher.make("PointMass", step_size=True), "env: {id: PointMass, step_size: true}"),
    (lambda: aacher.make("PointMas"), "env: {id: PointMas}"),
    (lambda: aacher.make("AuboReach"), "env: {id: AuboReach}"),
    (lambda: aacher.make("PointMass", plugin="pointmas"), "env: {id: PointMass, plugin: pointmas}"),
    (lambda: aacher.make("PointMass", plugin="simbody_aubo"), "env: {id: PointMass, plugin: simbody_aubo}"),
    (lambda: aacher.make("aacher"), "env: {id: aacher}"),
    (lambda: aacher.make("AuboReachFixed", plugin="simbody_aubo", goal=[0, 0, 9, 0]),
     "env: {id: AuboReachFixed, plugin: simbody_aubo, goal: [0, 0, 9, 0]}"),
    (lambda: aacher.make("AuboReachFixed", plugin="simbody_aubo", goal=np.array([0.5, "x"], dtype=object)),
     'env: {id: AuboReachFixed, plugin: simbody_aubo, goal: [0.5, "x"]}'),
    (lambda: aacher.make_agent("aacher", aacher.make("PointMass"), actrs=3), "agent: {id: aacher, actrs: 3}"),
    (lambda: aacher.make_agent("aacher", aacher.make("PointMass"), ensemble=["A2C2"]),
     "agent: {id: aacher, ensemble: [A2C2]}"),
    (lambda: aacher.make_agent("PointMass", aacher.make("PointMass")), "agent: {id: PointMass}"),
]


def cli_message(sections):
    """The message `aacher train` prints for a config with these sections (the missing one is a valid default),
    without 'aacher: error: ' and the file:line prefix."""
    if not sections.startswith("env:"):
        sections = "env: {id: PointMass}\n" + sections
    if "agent:" not in sections:
        sections += "\nagent: {id: ddpg_her}"
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bad.yaml")
        with open(path, "w") as f:
            f.write("seed: 1\n" + sections + "\n")
        p = subprocess.run([AACHER, "train", path, "--run-dir", os.path.join(tmp, "run")], capture_output=True,
                           text=True)
        assert p.returncode == 2, (p.returncode, p.stderr)
        m = re.match(r"aacher: error: " + re.escape(path) + r"(?::\d+)?: (.*)\n\Z", p.stderr, re.S)
        assert m, p.stderr
        return m.group(1)


class SettingsErrors(unittest.TestCase):
    def test_the_messages_are_the_clis(self):
        for make, sections in CASES:
            with self.subTest(config=sections):
                with self.assertRaises(aacher.ConfigError) as caught:
                    make()
                self.assertIsInstance(caught.exception, ValueError)
                m = re.match(r"aacher\.make(?:_agent)?: (.*)\Z", str(caught.exception), re.S)
                self.assertIsNotNone(m, str(caught.exception))
                self.assertEqual(m.group(1), cli_message(sections))

    def test_a_value_no_config_could_hold_is_a_type_error(self):
        with self.assertRaisesRegex(TypeError, "cannot use a value of type object"):
            aacher.make("PointMass", dim=object())


class PluginFailures(unittest.TestCase):
    def test_create_failure(self):
        with self.assertRaisesRegex(RuntimeError, r"cannot create env 'FetchReach': env plugin .*bullet_fetch\.so: "
                                                  r".*/no/such\.urdf"):
            aacher.make("FetchReach", urdf="/no/such.urdf")

    def test_checkpoint_failures(self):
        env = aacher.make("PointMass")
        agent = aacher.make_agent("ddpg_her", env, hidden=16, layers=1)
        obs, _ = env.reset(seed=1)
        before = agent.act(obs)
        with tempfile.TemporaryDirectory() as tmp:
            with self.assertRaisesRegex(RuntimeError, "does not exist"):
                agent.load(os.path.join(tmp, "missing.agent"))
            bad = os.path.join(tmp, "garbage.agent")
            with open(bad, "wb") as f:
                f.write(b"not a checkpoint")
            with self.assertRaisesRegex(RuntimeError, r"cannot load checkpoint '.*garbage\.agent': agent load\(\) failed"):
                agent.load(bad)
            other = aacher.make_agent("ddpg_her", env, hidden=32, layers=1)  # another network size
            other.save(os.path.join(tmp, "other.agent"))
            with self.assertRaisesRegex(RuntimeError, "agent load"):
                agent.load(os.path.join(tmp, "other.agent"))
            truncated = os.path.join(tmp, "truncated.agent")
            agent.save(truncated)
            with open(truncated, "r+b") as f:
                f.truncate(os.path.getsize(truncated) // 2)
            with self.assertRaisesRegex(RuntimeError, "agent load"):
                agent.load(truncated)
        np.testing.assert_array_equal(agent.act(obs), before)  # refused files leave the agent unchanged

    def test_another_envs_checkpoint_loads_only_where_trained_on_names_it(self):
        push, pnp = aacher.make("FetchPush"), aacher.make("FetchPickAndPlace")  # the same spaces
        trained = aacher.make_agent("ddpg_her", push, seed=3, hidden=16, layers=1)
        obs, _ = pnp.reset(seed=1)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "push.agent")
            trained.save(path)
            with self.assertRaisesRegex(RuntimeError, "trained on env 'FetchPush', this agent is set up for "
                                                      "'FetchPickAndPlace'"):
                aacher.make_agent("ddpg_her", pnp, hidden=16, layers=1).load(path)
            agent = aacher.make_agent("ddpg_her", pnp, trained_on="FetchPush", hidden=16, layers=1)
            self.assertFalse(np.array_equal(agent.act(obs), trained.act(obs)))
            agent.load(path)
            with self.assertRaisesRegex(RuntimeError, "env shape obs 25 goal 3 action 4, this agent has obs 10"):
                aacher.make_agent("ddpg_her", aacher.make("FetchReach"), trained_on="FetchPush", hidden=16,
                                  layers=1).load(path)
        np.testing.assert_array_equal(agent.act(obs), trained.act(obs))

    def test_bad_agent_inputs(self):
        env = aacher.make("PointMass")
        agent = aacher.make_agent("ddpg_her", env, hidden=16, layers=1)
        with self.assertRaisesRegex(ValueError, r"act\(\): observation: expected shape"):
            agent.act({"observation": np.zeros(3), "desired_goal": np.zeros(2)})
        with self.assertRaisesRegex(ValueError, "3 observations but 2 goals"):
            agent.act({"observation": np.zeros((3, 2)), "desired_goal": np.zeros((2, 2))})
        T = env.max_episode_steps
        good = {"observation": np.zeros((T + 1, 2)), "achieved_goal": np.zeros((T + 1, 2)),
                "desired_goal": np.zeros((T, 2)), "action": np.zeros((T, 2))}
        agent.store_episodes([good])
        with self.assertRaisesRegex(ValueError, r"episode 1: 25 actions need 26 observations"):
            agent.store_episodes([good, dict(good, observation=np.zeros((T, 2)))])
        with self.assertRaisesRegex(ValueError, "an episode has 1 to 25"):
            agent.store_episodes([dict(good, action=np.zeros((T + 1, 2)))])


if __name__ == "__main__":
    unittest.main()
