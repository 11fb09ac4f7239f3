"""The goal-env contract from Python: shapes and dtypes, spaces, seeding, compute_reward against the step reward,
the time limit, and the duck-typed spaces used when gymnasium is missing."""

import importlib.util
import unittest

import numpy as np

import aacher

HAVE_GYMNASIUM = importlib.util.find_spec("gymnasium") is not None
KEYS = ("observation", "achieved_goal", "desired_goal")


def run_episode(env, seed, actions):
    """(observations, rewards, infos, flags) of one episode reset with `seed`, stepping actions[t]."""
    obs, info = env.reset(seed=seed)
    assert info == {}
    observations, rewards, infos, flags = [obs], [], [], []
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        flags.append((terminated, truncated))
        if terminated or truncated:
            break
    return observations, rewards, infos, flags


class GoalEnvContract(unittest.TestCase):
    def setUp(self):
        self.envs = {
            "PointMass": aacher.make("PointMass", dim=3, max_episode_steps=20),
            "FetchPush": aacher.make("FetchPush", reward_type="dense"),
        }
        rng = np.random.default_rng(0)
        self.actions = {name: rng.uniform(-1, 1, size=(60,) + env.action_space.shape).astype(np.float32)
                        for name, env in self.envs.items()}

    def tearDown(self):
        for env in self.envs.values():
            env.close()

    def test_plugins_lists_every_descriptor_with_its_library_and_schema(self):
        found = {(d["id"], d["plugin"]): d for d in aacher.plugins()}
        pm = found[("PointMass", "pointmass")]
        self.assertEqual(pm["kind"], "env")
        self.assertEqual([p["key"] for p in pm["params"]][:2], ["dim", "max_episode_steps"])
        self.assertEqual(found[("aacher", "aacher")]["kind"], "agent")
        self.assertTrue(found[("AuboReach", "simbody_aubo")]["also_offered_by"])

    def test_spaces_shapes_and_dtypes(self):
        for name, env in self.envs.items():
            with self.subTest(env=name):
                self.assertEqual(list(env.observation_space.keys()), list(KEYS))
                obs, _ = env.reset(seed=3)
                self.assertEqual(list(obs.keys()), list(KEYS))
                for key in KEYS:
                    self.assertEqual(obs[key].dtype, np.float32)
                    self.assertEqual(obs[key].shape, env.observation_space[key].shape)
                    self.assertEqual(env.observation_space[key].dtype, np.float32)
                self.assertEqual(obs["achieved_goal"].shape, obs["desired_goal"].shape)
                self.assertIn(obs, env.observation_space)
                self.assertEqual(env.action_space.dtype, np.float32)
                self.assertIn(env.action_space.sample(), env.action_space)
                next_obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
                self.assertIsInstance(reward, float)
                self.assertIsInstance(terminated, bool)
                self.assertIsInstance(truncated, bool)
                self.assertIn(info["is_success"], (0.0, 1.0))
                self.assertIsNot(next_obs["observation"], obs["observation"])  # a new array per call
        pm = self.envs["PointMass"]
        self.assertEqual(pm.observation_space["observation"].shape, (3,))
        self.assertEqual(pm.action_space.shape, (3,))
        np.testing.assert_array_equal(pm.action_space.low, -np.ones(3, np.float32))
        push = self.envs["FetchPush"]
        self.assertEqual(push.observation_space["observation"].shape, (25,))
        self.assertEqual(push.observation_space["desired_goal"].shape, (3,))
        self.assertEqual(push.action_space.shape, (4,))
        self.assertEqual(push.settings["reward_type"], "dense")
        self.assertEqual(push.plugin, "bullet_fetch")

    def test_duck_typed_spaces_without_gymnasium(self):
        if HAVE_GYMNASIUM:
            self.skipTest("gymnasium is importable: the spaces are its own (test_gym.py)")
        space = self.envs["PointMass"].observation_space
        self.assertIsInstance(space, aacher.spaces.Dict)
        self.assertIsInstance(space["observation"], aacher.spaces.Box)
        space.seed(7)
        a = space.sample()
        space.seed(7)
        np.testing.assert_array_equal(a["desired_goal"], space.sample()["desired_goal"])
        self.assertNotIn({"observation": np.zeros(3, np.float32)}, space)  # keys missing
        box = self.envs["PointMass"].action_space
        self.assertNotIn(np.full(3, 2.0, np.float32), box)
        self.assertNotIn(np.zeros(2, np.float32), box)
        with self.assertRaisesRegex(ImportError, "needs gymnasium"):
            aacher.gym.register()

    def test_the_same_seed_reproduces_an_episode(self):
        for name, env in self.envs.items():
            with self.subTest(env=name):
                first = run_episode(env, 11, self.actions[name])
                other = aacher.make(name, **env.settings)  # a second instance
                again = run_episode(other, 11, self.actions[name])
                other.close()
                for a, b in zip(first[0], again[0]):
                    for key in KEYS:
                        np.testing.assert_array_equal(a[key], b[key])
                self.assertEqual(first[1], again[1])
                self.assertEqual(first[3], again[3])
                different = run_episode(env, 12, self.actions[name])
                self.assertFalse(np.array_equal(first[0][0]["desired_goal"], different[0][0]["desired_goal"]))

    def test_reset_without_a_seed_continues_the_stream(self):
        a, b = aacher.make("PointMass"), aacher.make("PointMass")
        a.reset(seed=5)
        b.reset(seed=5)
        np.testing.assert_array_equal(a.reset()[0]["desired_goal"], b.reset()[0]["desired_goal"])
        fresh1, fresh2 = aacher.make("PointMass"), aacher.make("PointMass")  # first reset unseeded: from entropy
        self.assertFalse(np.array_equal(fresh1.reset()[0]["desired_goal"], fresh2.reset()[0]["desired_goal"]))
        with self.assertRaises(ValueError):
            a.reset(seed=-1)
        with self.assertRaises(TypeError):
            a.reset(seed=1.5)
        with self.assertRaisesRegex(ValueError, "takes no options"):
            a.reset(options={"x": 1})
        a.reset(options={})

    def test_compute_reward_equals_the_step_reward(self):
        for name, reward_type in (("PointMass", "sparse"), ("PointMass", "dense"), ("FetchPush", "dense"),
                                  ("FetchPush", "sparse")):
            with self.subTest(env=name, reward_type=reward_type):
                env = aacher.make(name, reward_type=reward_type)
                actions = self.actions[name][:, :env.action_space.shape[0]]  # the setUp PointMass has dim 3
                observations, rewards, infos, _ = run_episode(env, 4, actions)
                for obs, reward, info in zip(observations[1:], rewards, infos):
                    r = env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
                    self.assertIsInstance(r, np.float32)
                    self.assertEqual(float(r), reward)
                achieved = np.stack([o["achieved_goal"] for o in observations[1:]])
                desired = np.stack([o["desired_goal"] for o in observations[1:]])
                batch = env.compute_reward(achieved, desired, infos)
                self.assertEqual(batch.shape, (len(rewards),))
                np.testing.assert_array_equal(batch, np.float32(rewards))
                two = env.compute_reward(np.stack([achieved, achieved]), np.stack([desired, desired]), None)
                self.assertEqual(two.shape, (2, len(rewards)))
                np.testing.assert_array_equal(two[1], batch)
                # Broadcast: one desired goal against every achieved goal (HER's relabelling the other way round).
                one = env.compute_reward(achieved, desired[0], None)
                tiled = np.broadcast_to(desired[0], achieved.shape)
                np.testing.assert_array_equal(one, env.compute_reward(achieved, tiled, None))
                with self.assertRaisesRegex(ValueError, "expected shape"):
                    env.compute_reward(achieved[:, :-1], desired[:, :-1], None)
                env.close()

    def test_the_time_limit_truncates_and_a_step_after_the_end_is_refused(self):
        env = aacher.make("PointMass", max_episode_steps=7)
        self.assertEqual(env.max_episode_steps, 7)
        _, _, _, flags = run_episode(env, 1, np.zeros((20, 2), np.float32))  # zero actions: never reaches the goal
        self.assertEqual(len(flags), 7)
        self.assertEqual(flags[:-1], [(False, False)] * 6)
        self.assertEqual(flags[-1], (False, True))
        with self.assertRaisesRegex(RuntimeError, "step after the episode was truncated"):
            env.step(np.zeros(2, np.float32))
        env.reset()
        env.step(np.zeros(2, np.float32))  # a reset starts a new episode
        push = self.envs["FetchPush"]
        _, _, _, flags = run_episode(push, 2, self.actions["FetchPush"])
        self.assertEqual(len(flags), 50)
        self.assertEqual(flags[-1], (False, True))

    def test_bad_actions_and_calls_are_errors_not_crashes(self):
        env = aacher.make("PointMass")
        with self.assertRaisesRegex(RuntimeError, r"step\(\) before reset\(\)"):
            env.step(np.zeros(2, np.float32))
        env.reset(seed=1)
        with self.assertRaisesRegex(ValueError, r"shape \(2,\), got \(3,\)"):
            env.step(np.zeros(3, np.float32))
        with self.assertRaisesRegex(ValueError, "not finite"):
            env.step(np.array([np.nan, 0], np.float32))
        with self.assertRaisesRegex(ValueError, "array of numbers"):
            env.step(["a", "b"])
        env.step([0.5, -0.5])  # any sequence of numbers works as an action
        env.close()
        env.close()  # a second close does nothing
        with self.assertRaisesRegex(RuntimeError, "closed"):
            env.reset()


if __name__ == "__main__":
    unittest.main()
