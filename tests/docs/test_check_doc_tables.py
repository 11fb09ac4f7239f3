"""scripts/check_doc_tables.py on a page written here over two runs written here: a pasted table passes, a
changed number, a row or header the report does not have, a marker not shown or not before a table, a page with no
marker and a command that fails are each reported with the file and line."""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

AACHER = os.environ["AACHER_BIN"]
CHECKER = os.path.join(os.environ["AACHER_SOURCE_DIR"], "scripts", "check_doc_tables.py")
COMMAND = "aacher report runs/push --window 0-1 --per-run"


class CheckDocTables(unittest.TestCase):
    def setUp(self):
        self.root = tempfile.mkdtemp(prefix="test_check_doc_tables.")
        for seed, rates in ((1, "0.1,0.6"), (2, "0.3,0.4")):
            run = os.path.join(self.root, "runs", "push", "DDPG+HER", f"seed_{seed}")
            os.makedirs(run)
            with open(os.path.join(run, "config.yaml"), "w") as f:
                f.write("env:\n  id: FetchPush\n")
            with open(os.path.join(run, "progress.csv"), "w") as f:
                f.write("epoch,test/success_rate,train/episode,time/total_s,time/epoch_s\n")
                for e, r in enumerate(rates.split(",")):
                    f.write(f"{e},{r},{100 * (e + 1)},{10 * (e + 1)},10\n")
        out = os.path.join(self.root, "report")
        subprocess.run([AACHER, "report", "runs/push", "--window", "0-1", "--per-run", "--no-plots", "--out", out],
                       cwd=self.root, check=True, capture_output=True)
        with open(os.path.join(out, "summary.md"), encoding="utf-8") as f:
            lines = f.read().split("\n")
        start = next(k for k, line in enumerate(lines) if line.startswith("| run |"))
        self.table = lines[start:start + 4]  # header, rule, seed 1, seed 2
        self.assertTrue(self.table[2].startswith("| DDPG+HER/seed_1 | 2 | 0.350 |"), self.table)

    def tearDown(self):
        shutil.rmtree(self.root)

    def page(self, table=None, shown=COMMAND, marker=COMMAND, between=""):
        """A page: a section that shows `shown` in a sh block, then the marker and the table. Returns its path and
        the line number of the table's first row."""
        text = ["# Results", "", "## Push", "", "```sh", shown + "   # from the runs", "```", "",
                f"<!-- {marker} -->"] + ([between] if between else []) + (table or self.table) + ["", "The end."]
        path = os.path.join(self.root, "page.md")
        with open(path, "w", encoding="utf-8") as f:
            f.write("\n".join(text))
        return path, 12 + (1 if between else 0)

    def check(self, path):
        return subprocess.run([sys.executable, CHECKER, "--aacher", AACHER, "--root", self.root, path],
                              capture_output=True, text=True)

    def test_pasted_table_and_a_subset_of_its_rows_pass(self):
        path, _ = self.page()
        done = self.check(path)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertIn("1 tables (4 lines) from 1 `aacher report` commands match the runs", done.stdout)
        path, _ = self.page(self.table[:2] + self.table[3:])
        self.assertEqual(self.check(path).returncode, 0)

    def test_a_changed_number_names_the_line_and_both_texts(self):
        changed = self.table[2].replace("| 0.350 |", "| 0.360 |")
        self.assertNotEqual(changed, self.table[2])
        path, row = self.page(self.table[:2] + [changed] + self.table[3:])
        done = self.check(path)
        self.assertEqual(done.returncode, 1, done.stderr)
        self.assertIn(f"{path}:{row}: expected {self.table[2]}\n  found:    {changed}", done.stderr)
        self.assertIn("1 table line(s) differ from what the CSVs give", done.stderr)

    def test_a_row_or_header_the_report_lacks(self):
        path, row = self.page(self.table[:3] + [self.table[3].replace("seed_2", "seed_3")])
        done = self.check(path)
        self.assertEqual(done.returncode, 1)
        self.assertIn(f"{path}:{row + 1}: `{COMMAND}` has no row 'DDPG+HER/seed_3' in this table", done.stderr)
        path, row = self.page([self.table[0].replace("| best |", "| worst |")] + self.table[1:])
        done = self.check(path)
        self.assertEqual(done.returncode, 1)
        self.assertIn(f"{path}:{row - 2}: `{COMMAND}` has no table with this header", done.stderr)

    def test_a_marker_not_shown_or_not_before_a_table(self):
        path, _ = self.page(shown="aacher report runs/push")
        done = self.check(path)
        self.assertEqual(done.returncode, 2)
        self.assertIn(f"{path}:9: `{COMMAND}` is not shown in a command block of its section", done.stderr)
        path, _ = self.page(between="Some words.")
        done = self.check(path)
        self.assertEqual(done.returncode, 2)
        self.assertIn(f"{path}:9: the marker `{COMMAND}` is not right before a table", done.stderr)

    def test_no_marker_and_a_failing_command(self):
        path = os.path.join(self.root, "plain.md")
        with open(path, "w") as f:
            f.write("# Nothing\n\n| a | b |\n|---|---|\n| 1 | 2 |\n")
        done = self.check(path)
        self.assertEqual(done.returncode, 2)
        self.assertIn(f"{path}: no table is marked", done.stderr)
        path, _ = self.page(shown="aacher report runs/pull --per-run", marker="aacher report runs/pull --per-run")
        done = self.check(path)
        self.assertEqual(done.returncode, 2)
        self.assertIn(f"{path}:9: `aacher report runs/pull --per-run` failed (exit 2)", done.stderr)
        self.assertIn("runs/pull", done.stderr)


if __name__ == "__main__":
    unittest.main()
