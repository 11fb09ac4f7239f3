"""The GIL is released around reset, step, act (and train): another Python thread runs while they work. Envs on
several threads give the results they give on one, and one env shared by threads is never called concurrently."""

import sys
import threading
import time
import unittest

import numpy as np

import aacher


class Ticker:
    """A thread that counts while it holds the GIL. With a switch interval longer than the test, the main thread
    hands the GIL over only where it releases it: the count grows during a call only if the call releases it."""

    def __init__(self):
        self.count, self.stop = 0, False
        self.thread = threading.Thread(target=self.run)

    def run(self):
        while not self.stop:
            self.count += 1
            time.sleep(0)

    def __enter__(self):
        self.interval = sys.getswitchinterval()
        sys.setswitchinterval(1000.0)
        self.thread.start()
        time.sleep(0.05)  # sleeping releases the GIL: let the ticker start
        return self

    def __exit__(self, *exc):
        self.stop = True
        self.thread.join()
        sys.setswitchinterval(self.interval)
        return False

    def ticks_during(self, fn, until_tick=False):
        before, start = self.count, time.monotonic()
        fn()
        # On a loaded machine the ticker may get no core during one call: call again (up to 5 s) until it ticks.
        # Between the calls this thread holds the GIL, so a tick still happens only inside one.
        while until_tick and self.count == before and time.monotonic() - start < 5.0:
            fn()
        return self.count - before


class GilReleased(unittest.TestCase):
    def test_calls_release_the_gil(self):
        env = aacher.make("FetchPush")
        # A Simbody reset takes about a millisecond: a Fetch reset is too short for the other thread to be sure to get
        # the GIL during it on a loaded machine.
        aubo = aacher.make("AuboReach", plugin="simbody_aubo")
        agent = aacher.make_agent("aacher", env, ensemble="A4C4", hidden=256)
        obs, _ = env.reset(seed=1)
        batch = {k: np.repeat(v[None], 256, axis=0) for k, v in obs.items()}
        T = env.max_episode_steps

        def steps():
            env.reset(seed=2)
            for _ in range(T):
                env.step(np.zeros(4, np.float32))

        def resets():
            for s in range(20):
                aubo.reset(seed=s)

        def acts():
            for _ in range(10):
                agent.act(batch, explore=True)

        def trains():
            ep = {"observation": np.zeros((T + 1, 25)), "achieved_goal": np.zeros((T + 1, 3)),
                  "desired_goal": np.zeros((T, 3)), "action": np.zeros((T, 4))}
            agent.store_episodes([ep])
            agent.train(2)

        def python_only():  # the control: pure Python holds the GIL throughout
            x = 0
            for i in range(3_000_000):
                x += i

        with Ticker() as ticker:
            counts = {name: ticker.ticks_during(fn, until_tick=name != "python") for name, fn in
                      (("step", steps), ("reset", resets), ("act", acts), ("train", trains),
                       ("python", python_only))}
        print("ticks of the other thread during each call:", counts)
        self.assertEqual(counts["python"], 0)
        for name in ("step", "reset", "act", "train"):
            self.assertGreater(counts[name], 0, name)

    def test_envs_on_threads_match_one_thread(self):
        actions = np.random.default_rng(1).uniform(-1, 1, (50, 4)).astype(np.float32)

        def trajectory(env, seed, out):
            obs, _ = env.reset(seed=seed)
            rows = [obs["observation"]]
            for a in actions:
                obs, _, _, truncated, _ = env.step(a)
                rows.append(obs["observation"])
                if truncated:
                    break
            out[seed] = np.stack(rows)

        envs = [aacher.make("FetchReach") for _ in range(2)]
        alone, together = {}, {}
        for env, seed in zip(envs, (7, 8)):
            trajectory(env, seed, alone)
        threads = [threading.Thread(target=trajectory, args=(env, seed, together)) for env, seed in zip(envs, (7, 8))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for seed in (7, 8):
            np.testing.assert_array_equal(alone[seed], together[seed])

    def test_one_env_shared_by_threads(self):
        env = aacher.make("PointMass", max_episode_steps=8000)
        env.reset(seed=1)
        truncations, errors = [], []

        def work():
            try:
                for _ in range(2000):
                    truncations.append(env.step(np.full(2, 0.1, np.float32))[3])
            except Exception as e:  # noqa: BLE001 - reported below
                errors.append(e)

        threads = [threading.Thread(target=work) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(errors, [])
        # 4 x 2000 steps, one at a time: the episode's time limit comes exactly at the last of them.
        self.assertEqual(truncations.count(True), 1)
        with self.assertRaisesRegex(RuntimeError, "step after the episode"):
            env.step(np.zeros(2, np.float32))

if __name__ == "__main__":
    unittest.main()
