"""The mujoco_fetch plugin on a stand-in model (fetch_standin.xml, copied under each task's file name into a
folder given as `assets`): the observation layout, the start state and the sampling ranges, the relative finger
command and the held-closed fingers, a scripted grasp that lifts the box, seeding, and its errors."""

import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

import aacher

HERE = os.path.dirname(os.path.abspath(__file__))
TASKS = ("MujocoFetchReach", "MujocoFetchPush", "MujocoFetchSlide", "MujocoFetchPickAndPlace")
FILES = ("reach.xml", "push.xml", "slide.xml", "pick_and_place.xml")


def standin_folder(folder, text=None):
    """A folder with the stand-in model (or `text`) under each task's file name."""
    if text is None:
        with open(os.path.join(HERE, "fetch_standin.xml")) as f:
            text = f.read()
    for name in FILES:
        with open(os.path.join(folder, name), "w") as f:
            f.write(text)
    return folder


def grasp_and_lift(env, seed):
    """Above the box, down, close, then up 0.3 m: returns (how high the box rose, the last observation)."""
    obs, _ = env.reset(seed=seed)
    z0 = obs["observation"][5]
    high = z0
    for t in range(50):
        o = obs["observation"]
        grip, box = o[:3], o[3:6]
        target = box + np.array([0, 0, 0.06 if t < 12 else 0.0])
        if t >= 26:
            target = np.array([grip[0], grip[1], z0 + 0.3])
        action = np.append(np.clip((target - grip) / 0.05, -1, 1), -1.0 if t >= 20 else 1.0)
        obs, _, _, _, _ = env.step(action.astype(np.float32))
        high = max(high, obs["observation"][5])
    return high - z0, obs["observation"]


class MujocoFetch(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp()
        cls.assets = standin_folder(cls.tmp)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def make(self, task, **settings):
        return aacher.make(task, assets=self.assets, **settings)

    def test_layout_start_and_ranges(self):
        for task in TASKS:
            env = self.make(task)
            has_object = task != "MujocoFetchReach"
            starts, goals, objects = [], [], []
            for seed in range(40):
                obs, _ = env.reset(seed=seed)
                o = obs["observation"]
                self.assertEqual(o.shape, (25,) if has_object else (10,), task)
                starts.append(o[:3])
                goals.append(obs["desired_goal"])
                if has_object:
                    np.testing.assert_array_equal(obs["achieved_goal"], o[3:6])
                    np.testing.assert_allclose(o[6:9], o[3:6] - o[:3], atol=1e-6)
                    objects.append(o[3:6])
                else:
                    np.testing.assert_array_equal(obs["achieved_goal"], o[:3])
            starts, goals = np.array(starts), np.array(goals)
            np.testing.assert_array_equal(starts, np.repeat(starts[:1], 40, axis=0), err_msg=task)
            offset = np.array([0.4, 0, 0]) if task == "MujocoFetchSlide" else np.zeros(3)
            target_range = 0.3 if task == "MujocoFetchSlide" else 0.15
            xy = goals[:, :2] - starts[:, :2] - offset[:2]
            self.assertLessEqual(np.abs(xy).max(), target_range + 1e-6, task)
            self.assertGreater(np.abs(xy).max(), 0.6 * target_range, task)
            if has_object:
                objects = np.array(objects)
                d = np.linalg.norm(objects[:, :2] - starts[:, :2], axis=1)
                self.assertGreaterEqual(d.min(), 0.1 - 1e-6, task)
                rest = objects[0, 2]  # the goal height is read one MuJoCo step before the start state
                in_air = goals[:, 2] > rest + 1e-4
                np.testing.assert_allclose(goals[~in_air, 2], rest, atol=1e-5, err_msg=task)
                if task == "MujocoFetchPickAndPlace":
                    self.assertTrue(5 < in_air.sum() < 35, in_air.sum())
                    self.assertLessEqual(goals[:, 2].max(), rest + 0.45 + 1e-6)
                else:
                    self.assertEqual(in_air.sum(), 0, task)

    def test_a_scripted_grasp_lifts_the_box(self):
        env = self.make("MujocoFetchPickAndPlace")
        for seed in range(3):
            lifted, o = grasp_and_lift(env, seed)
            self.assertGreater(lifted, 0.2, seed)
            self.assertGreater(o[9] + o[10], 0.02, "the fingers stop at the box")

    def test_a3_zero_holds_the_fingers_and_push_keeps_them_shut(self):
        env = self.make("MujocoFetchPickAndPlace")
        obs, _ = env.reset(seed=1)
        for _ in range(5):
            obs, _, _, _, _ = env.step(np.array([0, 0, 0, 1], np.float32))
        opened = obs["observation"][9:11].copy()
        self.assertGreater(opened.min(), 0.04)
        for _ in range(3):
            obs, _, _, _, _ = env.step(np.array([0, 0, 0, 0], np.float32))
        np.testing.assert_allclose(obs["observation"][9:11], opened, atol=2e-3)
        push = self.make("MujocoFetchPush")
        push.reset(seed=1)
        for _ in range(5):
            obs, _, _, _, _ = push.step(np.array([0, 0, 0, 1], np.float32))
        np.testing.assert_array_equal(obs["observation"][9:11], [0, 0])

    def test_seeded_episodes_repeat_and_the_reward_is_compute_reward(self):
        runs = []
        for _ in range(2):
            env = self.make("MujocoFetchPickAndPlace", reward_type="dense")
            rng = np.random.default_rng(4)
            obs, _ = env.reset(seed=9)
            trace = [obs["observation"]]
            for _ in range(50):
                obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
                trace.append(obs["observation"])
                expected = env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
                self.assertAlmostEqual(reward, float(expected), places=6)
            self.assertTrue(truncated)
            self.assertFalse(terminated)
            runs.append(np.array(trace))
        np.testing.assert_array_equal(runs[0], runs[1])

    def test_errors_name_the_setting_and_the_file(self):
        with self.assertRaisesRegex(RuntimeError, "setting 'assets' is empty: .* or set AACHER_GYMNASIUM_FETCH"):
            aacher.make("MujocoFetchPush")
        with self.assertRaisesRegex(RuntimeError, "/nonexistent/push.xml"):
            aacher.make("MujocoFetchPush", assets="/nonexistent")
        with open(os.path.join(HERE, "fetch_standin.xml")) as f:
            text = f.read().replace('name="robot0:grip"', 'name="grip"')
        with tempfile.TemporaryDirectory() as folder:
            standin_folder(folder, text)
            with self.assertRaisesRegex(RuntimeError, r"push.xml: the model has no 'robot0:grip'"):
                aacher.make("MujocoFetchPush", assets=folder)

    def test_assets_default_is_the_environment_variable(self):
        # Read when the plugin is loaded: a fresh process.
        code = ("import aacher; env = aacher.make('MujocoFetchPush'); env.reset(seed=1); "
                "print(env.settings['assets']); print([d for d in aacher.plugins() if d['id'] == 'MujocoFetchPush']"
                "[0]['params'][0]['default'])")
        out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, AACHER_GYMNASIUM_FETCH=self.assets),
                             capture_output=True, text=True)
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertEqual(out.stdout.split(), [self.assets, self.assets])


if __name__ == "__main__":
    sys.exit(unittest.main())
