"""aacher.gym.register() with gymnasium: every registered id makes through gymnasium.make with no arguments, a
gymnasium.Env subclass with gymnasium's Dict and Box spaces that passes gymnasium's own env checker and stops at
its spec's max_episode_steps; the ids that cannot make are left out with one warning. Skipped (exit 77) where
gymnasium is not importable: Debian 12 does not package it (test_gym_ids.py checks the choices without it)."""

import importlib.util
import os
import subprocess
import sys
import tempfile
import unittest
import warnings

if importlib.util.find_spec("gymnasium") is None:
    print("skipped: gymnasium is not importable (Debian 12 does not package it)")
    sys.exit(77)

import gymnasium
import numpy as np
from gymnasium.utils.env_checker import check_env

import aacher
import aacher.gym
from test_gym_ids import MUJOCO, env_ids, standin_assets


def check_registered(test, name):
    """gymnasium's env checker on a registered id, then one episode through gymnasium.make's wrappers."""
    env = gymnasium.make(name)
    check_env(env.unwrapped, skip_render_check=True)
    env.reset(seed=1)
    hold = np.zeros(env.action_space.shape, np.float32)
    T = gymnasium.spec(name).max_episode_steps
    for t in range(T):
        _, _, terminated, truncated, _ = env.step(hold)
        if terminated or truncated:
            break
    test.assertTrue(terminated or (truncated and t == T - 1), (name, t))
    env.close()


class GymnasiumRegistration(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.ids, cls.left_out = aacher.gym.registrations()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            cls.registered = aacher.gym.register()
        cls.warnings = [str(w.message) for w in caught if "aacher.gym.register()" in str(w.message)]

    def test_each_id_that_makes_is_registered_once_the_others_named_in_one_warning(self):
        self.assertEqual(set(self.registered), {f"aacher/{i}" for i in self.ids})
        self.assertEqual(aacher.gym.register(), [])  # already there
        if self.left_out:
            self.assertEqual(len(self.warnings), 1, self.warnings)
            for i in self.left_out:
                self.assertIn(f"aacher/{i}", self.warnings[0])
        else:
            self.assertEqual(self.warnings, [])
        if set(MUJOCO) <= env_ids() and not os.environ.get("AACHER_GYMNASIUM_FETCH"):
            self.assertRegex(self.warnings[0], "aacher/MujocoFetchReach, .*: setting 'assets' is empty")

    def test_gymnasium_env_checker_on_every_registered_id(self):
        for name in self.registered:
            with self.subTest(env=name):
                check_registered(self, name)

    def test_specs(self):
        for i, T in (("FetchPush", 50), ("AuboReach", 50), ("PointMass", 25)):
            self.assertEqual(gymnasium.spec(f"aacher/{i}").max_episode_steps, T)
        spec = gymnasium.spec("aacher/AuboReach")
        self.assertEqual(spec.kwargs, {"env_id": "AuboReach", "plugin": "simbody_aubo"})
        self.assertFalse(spec.nondeterministic)
        env = gymnasium.make("aacher/AuboReach")
        self.assertEqual(env.unwrapped.plugin, "simbody_aubo")  # a real arm is never the default
        env.close()

    def test_make_gives_a_gymnasium_goal_env(self):
        env = gymnasium.make("aacher/FetchPush", reward_type="dense")
        base = env.unwrapped
        self.assertIsInstance(base, gymnasium.Env)
        self.assertIsInstance(base, aacher.GoalEnv)
        self.assertIsInstance(env.observation_space, gymnasium.spaces.Dict)
        self.assertIsInstance(env.observation_space["desired_goal"], gymnasium.spaces.Box)
        self.assertIsInstance(env.action_space, gymnasium.spaces.Box)
        self.assertEqual(base.settings["reward_type"], "dense")
        obs, info = env.reset(seed=3)
        self.assertIn(obs, env.observation_space)
        if hasattr(base, "np_random_seed"):  # Gymnasium 1.0 on
            self.assertEqual(base.np_random_seed, 3)
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        self.assertEqual(float(base.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)), reward)
        env.close()

    def test_settings_errors_through_gymnasium_make(self):
        with self.assertRaisesRegex(aacher.ConfigError, "did you mean 'reward_type'"):
            gymnasium.make("aacher/FetchReach", reward_typ="dense")

    def test_seeding_through_gymnasium(self):
        a, b = gymnasium.make("aacher/PointMass"), gymnasium.make("aacher/PointMass")
        np.testing.assert_array_equal(a.reset(seed=9)[0]["desired_goal"], b.reset(seed=9)[0]["desired_goal"])

    @unittest.skipUnless(set(MUJOCO) <= env_ids(), "mujoco_fetch is not built")
    def test_mujoco_ids_with_their_assets_known(self):
        # AACHER_GYMNASIUM_FETCH is read when the plugin is loaded: a fresh process.
        code = ("import aacher.gym, gymnasium, unittest, test_gym; "
                "names = aacher.gym.register(); "
                f"assert {[f'aacher/{i}' for i in MUJOCO]!r} == [n for n in names if 'Mujoco' in n], names; "
                "t = unittest.TestCase(); [test_gym.check_registered(t, n) for n in names if 'Mujoco' in n]")
        with tempfile.TemporaryDirectory() as folder:
            env = dict(os.environ, AACHER_GYMNASIUM_FETCH=standin_assets(folder),
                       PYTHONPATH=os.pathsep.join([os.path.dirname(os.path.abspath(__file__)),
                                                   os.environ.get("PYTHONPATH", "")]))
            run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        self.assertEqual(run.returncode, 0, run.stderr)


if __name__ == "__main__":
    unittest.main()
