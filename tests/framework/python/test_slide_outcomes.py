"""analysis/slide_outcomes.py runs on a saved FetchSlide agent: its test episodes split by the goal's distance add
up, as do its failed episodes split by where the puck ended, and a checkpoint it cannot load is an error naming
the file, not a traceback."""

import re
import tempfile
import unittest

import checkpoint_script
from checkpoint_script import run

SCRIPT = "slide_outcomes.py"
EPISODES = 6


class SlideOutcomes(checkpoint_script.Errors, unittest.TestCase):
    SCRIPT = SCRIPT

    def test_counts_add_up(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = checkpoint_script.untrained_checkpoint("FetchSlide", tmp)
            outs = {f: run(SCRIPT, path, "--episodes", str(EPISODES), "--set", f"puck_friction={f}")
                    for f in ("0.2", "1.0")}
        for out in outs.values():
            self.assertEqual(out.returncode, 0, out.stderr)
            total = re.search(r"^test: (\d+) episodes, success ([01]\.\d{3})$", out.stdout, re.M)
            self.assertIsNotNone(total, out.stdout)
            self.assertEqual(int(total[1]), EPISODES)
            bins = re.findall(r"^  goal \d\.\d-\d\.\d m from the puck: (\d+) episodes", out.stdout, re.M)
            bins = [int(c) for c in bins]
            self.assertEqual(sum(bins), EPISODES, out.stdout)
            failed = re.search(r"^failed: (\d+) episodes; never struck (\d+), short (\d+), past the goal (\d+), "
                               r"wide of the line (\d+)$", out.stdout, re.M)
            self.assertIsNotNone(failed, out.stdout)
            self.assertEqual(int(failed[1]), sum(int(c) for c in failed.groups()[1:]))
            self.assertEqual(int(failed[1]), round(EPISODES * (1 - float(total[2]))))
            self.assertNotIn("nan", out.stdout)

    def test_bad_puck_friction(self):
        checkpoint_script.expect_errors(
            self, SCRIPT, ((["/nonexistent/epoch_0001.agent", "--set", "puck_friction=5"], "puck_friction"),))


if __name__ == "__main__":
    unittest.main()
