"""analysis/pick_and_place_lift.py runs on a saved FetchPickAndPlace agent: its test episodes split into goals on the
table and in the air add up, as do its failed air-goal episodes split by what went wrong, and a checkpoint it
cannot load is an error naming the file, not a traceback."""

import re
import tempfile
import unittest

import checkpoint_script
from checkpoint_script import run

SCRIPT = "pick_and_place_lift.py"
EPISODES = 6


class PickAndPlaceLift(checkpoint_script.Errors, unittest.TestCase):
    SCRIPT = SCRIPT

    def test_counts_add_up(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = checkpoint_script.untrained_checkpoint("FetchPickAndPlace", tmp)
            # with one episode one of the two goal groups is empty: it prints its count and no rates
            outs = {n: run(SCRIPT, path, "--episodes", str(n)) for n in (1, EPISODES)}
        for n, out in outs.items():
            self.assertEqual(out.returncode, 0, out.stderr)
            counts = [int(c) for c in re.findall(r"^test, goal .*?: (\d+) episodes(?:, success [01]\.\d{3}|$)",
                                                 out.stdout, re.M)]
            self.assertEqual(len(counts), 2, out.stdout)
            self.assertEqual(sum(counts), n)
            self.assertNotIn("nan", out.stdout)
            failed = re.search(r"failed: (\d+) episodes; box never raised > 2 cm in (\d+); raised, then: still held off "
                               r"the goal in (\d+), let go after a\[3\] >= 0 in (\d+), lost without it in (\d+)",
                               out.stdout)
            self.assertIsNotNone(failed, out.stdout)
            self.assertEqual(int(failed[1]), sum(int(c) for c in failed.groups()[1:]))
            self.assertRegex(out.stdout, rf"explore: {n} episodes, box raised > 2 cm in [01]\.\d{{3}}")

    def test_bad_urdf_and_set(self):
        ckpt = "/nonexistent/epoch_0001.agent"
        checkpoint_script.expect_errors(self, SCRIPT, (
            ([ckpt, "--urdf", "/nonexistent/fetch.urdf"], "/nonexistent/fetch.urdf"),
            ([ckpt, "--set", "assets"], "--set takes KEY=VALUE, got 'assets'"),
            ([ckpt, "--set", "colour=red"], "colour")))


if __name__ == "__main__":
    unittest.main()
