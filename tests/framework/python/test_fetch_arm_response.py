"""analysis/fetch_arm_response.py: a step moves the Bullet gripper 0.6-0.7 of 0.05 m x a along every axis (what
Gymnasium-Robotics' gripper moves), the earlier accumulated command the whole of it, and bad arguments are errors."""

import re
import unittest

from checkpoint_script import expect_errors, run

SCRIPT = "fetch_arm_response.py"


def fractions(out):
    return [float(f) for f in re.findall(r"[xyz] (\d\.\d\d)", "\n".join(re.findall(r"^a step at .*$", out, re.M)))]


class FetchArmResponse(unittest.TestCase):
    def test_a_step_moves_what_gymnasiums_moves(self):
        for setting, lo, hi in ((None, 0.6, 0.7), ("grip_command=accumulated", 0.95, 1.05)):
            out = run(SCRIPT, *(["--set", setting] if setting else []))
            self.assertEqual(out.returncode, 0, out.stderr)
            f = fractions(out.stdout)
            self.assertEqual(len(f), 6, out.stdout)
            self.assertTrue(all(lo <= x <= hi for x in f), (setting, f))
            self.assertRegex(out.stdout, r"76 moves: the gripper moves > 1 cm after stopping in \d+")

    def test_errors(self):
        expect_errors(self, SCRIPT, ((["--set", "urdf"], "--set takes KEY=VALUE, got 'urdf'"),
                                     (["--urdf", "/nonexistent/fetch.urdf"], "/nonexistent/fetch.urdf")))


if __name__ == "__main__":
    unittest.main()
