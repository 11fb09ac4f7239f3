"""scripts/slide_outcomes.py runs on a saved FetchSlide agent: its test episodes split by the goal's distance add
up, as do its failed episodes split by where the puck ended, and a checkpoint it cannot load is an error naming
the file, not a traceback."""

import os
import re
import subprocess
import sys
import tempfile
import unittest

import aacher

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "..", "scripts", "slide_outcomes.py")
EPISODES = 6


def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)


class SlideOutcomes(unittest.TestCase):
    def test_counts_add_up(self):
        env = aacher.make("FetchSlide")
        agent = aacher.make_agent("ddpg_her", env, seed=1, layernorm=False)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "untrained.agent")
            agent.save(path)
            outs = {f: run(path, "--episodes", str(EPISODES), "--puck-friction", f) for f in ("0.2", "1.0")}
        for out in outs.values():
            self.assertEqual(out.returncode, 0, out.stderr)
            total = re.search(r"^test: (\d+) episodes, success ([01]\.\d{3})$", out.stdout, re.M)
            self.assertIsNotNone(total, out.stdout)
            self.assertEqual(int(total[1]), EPISODES)
            bins = [int(c) for c in re.findall(r"^  goal \d\.\d-\d\.\d m from the puck: (\d+) episodes", out.stdout, re.M)]
            self.assertEqual(sum(bins), EPISODES, out.stdout)
            failed = re.search(r"^failed: (\d+) episodes; never struck (\d+), short (\d+), past the goal (\d+), "
                               r"wide of the line (\d+)$", out.stdout, re.M)
            self.assertIsNotNone(failed, out.stdout)
            self.assertEqual(int(failed[1]), sum(int(c) for c in failed.groups()[1:]))
            self.assertEqual(int(failed[1]), round(EPISODES * (1 - float(total[2]))))
            self.assertNotIn("nan", out.stdout)

    def test_bad_episode_count(self):
        out = run("/nonexistent/epoch_0001.agent", "--episodes", "0")
        self.assertEqual(out.returncode, 1)
        self.assertIn("--episodes must be at least 1, got 0", out.stderr)

    def test_missing_checkpoint(self):
        out = run("/nonexistent/epoch_0001.agent")
        self.assertEqual(out.returncode, 1)
        self.assertIn("/nonexistent/epoch_0001.agent", out.stderr)
        self.assertNotIn("Traceback", out.stderr)

    def test_bad_puck_friction(self):
        out = run("/nonexistent/epoch_0001.agent", "--puck-friction", "5")
        self.assertEqual(out.returncode, 1)
        self.assertIn("puck_friction", out.stderr)
        self.assertNotIn("Traceback", out.stderr)


if __name__ == "__main__":
    unittest.main()
