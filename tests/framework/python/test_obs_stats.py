"""analysis/obs_stats.py on a saved FetchPickAndPlace agent: a row per observation component over all the steps
played, the floor keeps the box's height near the table's, and bad arguments are errors, not tracebacks."""

import re
import tempfile
import unittest

import checkpoint_script
from checkpoint_script import expect_errors, run

SCRIPT = "obs_stats.py"
ROW = r"^ *(\d+) (\S.{11}) +(-?\d+\.\d{4}) +(\d+\.\d{4}) +(\d+\.\d{4})$"


class ObsStats(checkpoint_script.Errors, unittest.TestCase):
    SCRIPT = SCRIPT

    def test_a_row_per_component(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = checkpoint_script.untrained_checkpoint("FetchPickAndPlace", tmp)
            out = run(SCRIPT, path, "--episodes", "2", "--explore")
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertIn("FetchPickAndPlace, 2 episodes (exploring), 100 steps", out.stdout)
        rows = re.findall(ROW, out.stdout, re.M)
        self.assertEqual([int(r[0]) for r in rows], list(range(25)), out.stdout)
        box_z = rows[5]
        self.assertEqual(box_z[1].strip(), "object")
        self.assertLess(abs(float(box_z[2]) - 0.425), 0.05)  # an untrained agent leaves the box on the table

    def test_errors(self):
        expect_errors(self, SCRIPT, ((["x.agent", "--env", "FetchReach"], "FetchReach has no object in its observation"),
                                     (["x.agent", "--set", "floor"], "--set takes KEY=VALUE, got 'floor'")))


if __name__ == "__main__":
    unittest.main()
