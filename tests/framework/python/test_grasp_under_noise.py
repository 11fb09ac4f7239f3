"""analysis/grasp_under_noise.py: without noise its scripted grasp lifts the Bullet box every time, with noise it
prints counts within the episodes run, and bad arguments are errors, not tracebacks."""

import re
import unittest

from checkpoint_script import expect_errors, run

SCRIPT = "grasp_under_noise.py"
COUNTS = r"(\d+) episodes, box moved > 1 cm in (\d+), raised > 5 cm in (\d+), > 10 cm in (\d+)"


class GraspUnderNoise(unittest.TestCase):
    def counts(self, *args):
        out = run(SCRIPT, *args)
        self.assertEqual(out.returncode, 0, out.stderr)
        m = re.search(COUNTS, out.stdout)
        self.assertIsNotNone(m, out.stdout)
        return [int(x) for x in m.groups()]

    def test_the_scripted_grasp_lifts_without_noise(self):
        self.assertEqual(self.counts("--noise-on", "none", "--episodes", "3"), [3, 3, 3, 3])
        self.assertEqual(self.counts("--noise-on", "none", "--episodes", "3", "--untrained"), [3, 0, 0, 0])
        # A number in --set reaches a float setting as a number.
        self.assertEqual(self.counts("--noise-on", "none", "--episodes", "2", "--set", "box_friction=1.0"), [2, 2, 2, 2])

    def test_noisy_counts_are_within_the_episodes(self):
        n, moved, five, ten = self.counts("--noise-on", "all", "--episodes", "4", "--set", "grip_command=accumulated")
        self.assertEqual(n, 4)
        self.assertLessEqual(ten, five)
        self.assertLessEqual(five, moved)
        self.assertLessEqual(moved, n)

    def test_errors(self):
        expect_errors(self, SCRIPT, ((["--episodes", "0"], "--episodes must be at least 1, got 0"),
                                     (["--set", "grip_command"], "--set takes KEY=VALUE, got 'grip_command'"),
                                     (["--set", "grip_command=sideways"], "sideways"),
                                     (["--set", "box_friction=slippery"], "box_friction"),
                                     (["--env", "FetchReach"], "FetchReach has no object in its observation")))


if __name__ == "__main__":
    unittest.main()
