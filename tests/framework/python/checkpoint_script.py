"""What the tests of the scripts that play a saved agent (analysis/pick_and_place_lift.py and slide_outcomes.py)
share: running one, an untrained agent's checkpoint to run it on, and the errors every such script must give."""

import os
import subprocess
import sys

import aacher


def run(script, *args):
    """Runs analysis/<script> with the given arguments; returns the finished process."""
    path = os.path.join(os.path.dirname(__file__), "..", "..", "..", "analysis", script)
    return subprocess.run([sys.executable, path, *args], capture_output=True, text=True)


def expect_errors(case, script, cases):
    """For each (args, message): running the script with args exits 1 with message on stderr, and no traceback."""
    for args, message in cases:
        out = run(script, *args)
        case.assertEqual(out.returncode, 1, args)
        case.assertIn(message, out.stderr)
        case.assertNotIn("Traceback", out.stderr)


def untrained_checkpoint(env_id, folder):
    """Saves an untrained DDPG+HER agent (seed 1, no LayerNorm) for env_id into folder; returns the file's path."""
    agent = aacher.make_agent("ddpg_her", aacher.make(env_id), seed=1, layernorm=False)
    path = os.path.join(folder, "untrained.agent")
    agent.save(path)
    return path


class Errors:
    """Mixed into a unittest.TestCase whose SCRIPT names the script: bad arguments exit 1 with a message, and a
    checkpoint it cannot load is an error naming the file, not a traceback."""

    SCRIPT = None

    def test_bad_episode_count(self):
        expect_errors(self, self.SCRIPT, ((["/nonexistent/epoch_0001.agent", "--episodes", "0"],
                                           "--episodes must be at least 1, got 0"),))

    def test_missing_checkpoint(self):
        expect_errors(self, self.SCRIPT, ((["/nonexistent/epoch_0001.agent"], "/nonexistent/epoch_0001.agent"),))
