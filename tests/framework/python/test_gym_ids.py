"""aacher.gym.registrations(), what register() registers with Gymnasium, checked without gymnasium: every env id
is either kept, made with the kwargs it is registered with and stepped to its time limit, or left out with the
reason; the AuboReach ids make the Simbody arm, never the hardware bridge; MujocoFetch* are kept only when their
`assets` are known (AACHER_GYMNASIUM_FETCH or a setting)."""

import os
import shutil
import subprocess
import sys
import tempfile
import unittest
from unittest import mock

import numpy as np

import aacher
import aacher.gym

HERE = os.path.dirname(os.path.abspath(__file__))
MUJOCO = ("MujocoFetchReach", "MujocoFetchPush", "MujocoFetchSlide", "MujocoFetchPickAndPlace")


def env_ids():
    return {d["id"] for d in aacher.plugins() if d["kind"] == "env"}


def standin_assets(folder):
    """Gymnasium-Robotics' file names, each holding the tests' stand-in model (tests/plugins/mujoco_fetch)."""
    for name in ("reach.xml", "push.xml", "slide.xml", "pick_and_place.xml"):
        standin = os.path.join(HERE, "..", "..", "plugins", "mujoco_fetch", "fetch_standin.xml")
        shutil.copy(standin, os.path.join(folder, name))
    return folder


class Registrations(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.ids, cls.left_out = aacher.gym.registrations()

    def test_every_env_id_is_kept_or_left_out(self):
        self.assertEqual(set(self.ids) | set(self.left_out), env_ids())
        self.assertEqual(set(self.ids) & set(self.left_out), set())
        for i in ("PointMass", "FetchReach", "FetchPush", "FetchSlide", "FetchPickAndPlace", "AuboReach",
                  "AuboReachFixed"):
            self.assertIn(i, self.ids)

    def test_each_kept_id_makes_with_its_kwargs_and_runs_to_its_time_limit(self):
        for env_id, r in self.ids.items():
            with self.subTest(env=env_id):
                env = aacher.make(**r["kwargs"])
                T = r["max_episode_steps"]
                self.assertEqual(T, env.max_episode_steps)
                env.reset(seed=0)
                hold = np.zeros(env.action_space.shape, np.float32)  # no collision, no early end
                for t in range(T):
                    _, _, terminated, truncated, _ = env.step(hold)
                    if terminated or truncated:
                        break
                self.assertTrue(terminated or (truncated and t == T - 1), (env_id, t, terminated, truncated))
                env.close()

    def test_the_shared_aubo_ids_make_the_simbody_arm(self):
        for i in ("AuboReach", "AuboReachFixed"):
            providers = {d["plugin"] for d in aacher.plugins() if d["id"] == i}
            self.assertEqual(providers, {"simbody_aubo", "aubo_bridge"})
            self.assertEqual(self.ids[i]["kwargs"], {"env_id": i, "plugin": "simbody_aubo"})
            self.assertEqual(self.ids[i]["max_episode_steps"], 50)

    @unittest.skipUnless(set(MUJOCO) <= env_ids(), "mujoco_fetch is not built")
    def test_mujoco_ids_need_their_assets(self):
        if os.environ.get("AACHER_GYMNASIUM_FETCH"):
            self.assertTrue(set(MUJOCO) <= set(self.ids))
        else:
            for i in MUJOCO:
                self.assertRegex(self.left_out[i], "setting 'assets' is empty.*AACHER_GYMNASIUM_FETCH")
        with tempfile.TemporaryDirectory() as folder:
            ids, left_out = aacher.gym.registrations({"MujocoFetchPush": {"assets": standin_assets(folder)}})
            self.assertEqual(ids["MujocoFetchPush"]["kwargs"], {"env_id": "MujocoFetchPush", "assets": folder})
            self.assertEqual(ids["MujocoFetchPush"]["max_episode_steps"], 50)
            # The variable is the plugin's default, read when it is loaded: a fresh process.
            code = ("import aacher.gym; ids, out = aacher.gym.registrations(); "
                    f"print(sorted(i for i in ids if i.startswith('Mujoco')), sorted(i for i in out if i in {MUJOCO}))")
            run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                 env=dict(os.environ, AACHER_GYMNASIUM_FETCH=folder))
            self.assertEqual(run.returncode, 0, run.stderr)
            self.assertEqual(run.stdout.strip(), f"{sorted(MUJOCO)} []")

    def test_settings_for_an_unknown_id_are_refused(self):
        with self.assertRaisesRegex(ValueError, "unknown env ids \\['FetchRech'\\]"):
            aacher.gym.registrations({"FetchRech": {}})


class Choices(unittest.TestCase):
    """Which plugin an id makes with, on made-up descriptors."""

    def descriptor(self, env_id, plugin, nondeterministic=False):
        return {"id": env_id, "kind": "env", "plugin": plugin, "flags": ["nondeterministic"] if nondeterministic else []}

    def test_hardware_is_never_the_default(self):
        made = []

        class Env:
            max_episode_steps = 7

            def close(self):
                pass

        def make(**kwargs):
            made.append(kwargs)
            if kwargs["env_id"] == "Broken":
                raise RuntimeError("setting 'x' is empty")
            return Env()

        listing = [self.descriptor("Arm", "arm_bridge", True), self.descriptor("Arm", "arm_sim"),
                   self.descriptor("Real", "real_bridge", True),
                   self.descriptor("Twice", "sim_a"), self.descriptor("Twice", "sim_b"),
                   self.descriptor("Broken", "broken"), self.descriptor("agent", "x") | {"kind": "agent"}]
        with mock.patch.object(aacher.gym.envs, "plugins", lambda: listing), \
                mock.patch.object(aacher.gym.envs, "make", make):
            ids, left_out = aacher.gym.registrations()
        self.assertEqual(ids, {"Arm": {"kwargs": {"env_id": "Arm", "plugin": "arm_sim"}, "max_episode_steps": 7}})
        self.assertEqual(made, [{"env_id": "Arm", "plugin": "arm_sim"}, {"env_id": "Broken"}])  # never a bridge
        self.assertEqual(left_out, {
            "Real": "its plugin real_bridge is nondeterministic (real hardware?), never made by default",
            "Twice": "offered by sim_a, sim_b, 2 of them deterministic: name one with plugin=",
            "Broken": "setting 'x' is empty"})


if __name__ == "__main__":
    unittest.main()
