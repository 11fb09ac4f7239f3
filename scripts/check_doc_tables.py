#!/usr/bin/python3
"""Checks that the tables a Markdown file publishes from runs are what `aacher report` gives today.

A table that comes from runs is marked by the line right before it, `<!-- aacher report DIR OPTION... -->`, and
the same command is shown in a fenced command block above it in its `##` section, so readers see it too. For each
marked command this reruns `aacher report ... --no-plots --out TMP` in ROOT and compares the table line by line
with the report's summary.md table of the same header: every row the file shows (it may leave rows out) must be
the report's row exactly. Prints file:line, the expected line (from the CSVs) and the line found for each
difference; exit 1 when there is one, 2 for a bad marker or command.

  python3 scripts/check_doc_tables.py --aacher build/bin/aacher docs/results.md
"""
import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile

MARKER = re.compile(r"^<!-- (aacher report .*?) -->$")


class Marker:
    def __init__(self, path, line, command, table):
        self.path, self.line, self.command = path, line, command
        self.table = table  # [(line number, text)] of the table below the marker


def read_markers(path):
    """The marked tables of one Markdown file; a list of errors for markers that mark nothing or are not shown."""
    with open(path, encoding="utf-8") as f:
        lines = f.read().split("\n")
    markers, errors = [], []
    fenced, section_code = False, []  # section_code: the fenced lines of the section so far, comments cut
    for k, text in enumerate(lines):
        if text.startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            section_code.append(text.split("#")[0].strip())
            continue
        if re.match(r"##? ", text):  # a section: its ### subsections share its command blocks
            section_code = []
            continue
        m = MARKER.match(text)
        if not m:
            continue
        table = []
        for j in range(k + 1, len(lines)):
            if not lines[j].startswith("|"):
                break
            table.append((j + 1, lines[j]))
        where = f"{path}:{k + 1}"
        if len(table) < 3:
            errors.append(f"{where}: the marker `{m.group(1)}` is not right before a table (a header, a rule, rows)")
            continue
        if m.group(1) not in section_code:
            errors.append(f"{where}: `{m.group(1)}` is not shown in a command block of its section above the marker")
            continue
        markers.append(Marker(path, k + 1, m.group(1), table))
    if not markers and not errors:
        errors.append(f"{path}: no table is marked with `<!-- aacher report ... -->`")
    return markers, errors


def report_tables(summary):
    """summary.md's tables: [(header, rule, {row label: line})]."""
    tables, k, lines = [], 0, summary.split("\n")
    while k < len(lines):
        if lines[k].startswith("|") and k + 1 < len(lines) and lines[k + 1].startswith("|---"):
            rows, j = {}, k + 2
            while j < len(lines) and lines[j].startswith("|"):
                rows[row_label(lines[j])] = lines[j]
                j += 1
            tables.append((lines[k], lines[k + 1], rows))
            k = j
        else:
            k += 1
    return tables


def row_label(line):
    return line.split("|")[1].strip()


def run_report(aacher, root, command, out):
    """summary.md of the command run into `out`, or raises ValueError with what went wrong."""
    args = shlex.split(command)
    if args[:2] != ["aacher", "report"] or len(args) < 3:
        raise ValueError(f"`{command}`: expected `aacher report DIR [OPTION...]`")
    if "--out" in args or any(a.startswith("--out=") for a in args):
        raise ValueError(f"`{command}`: a published command writes into its DIR; leave --out out")
    args = [aacher] + args[1:] + ["--out", out] + ([] if "--no-plots" in args else ["--no-plots"])
    done = subprocess.run(args, cwd=root, capture_output=True, text=True)
    if done.returncode != 0:
        raise ValueError(f"`{command}` failed (exit {done.returncode}): {done.stderr.strip()}")
    with open(os.path.join(out, "summary.md"), encoding="utf-8") as f:
        return f.read()


def compare(marker, tables):
    """The differences between a marked table and the report's table of its header (none: an empty list)."""
    (header_at, header), (rule_at, rule) = marker.table[0], marker.table[1]
    candidates = [t for t in tables if t[0] == header]
    if not candidates:
        return [f"{marker.path}:{header_at}: `{marker.command}` has no table with this header:\n  found:    {header}\n"
                + "".join(f"  one of its headers: {t[0]}\n" for t in tables)]
    best = None
    for _, report_rule, rows in candidates:
        problems = []
        if rule != report_rule:
            problems.append(f"{marker.path}:{rule_at}: expected {report_rule}\n  found:    {rule}")
        for at, line in marker.table[2:]:
            label = row_label(line)
            if label not in rows:
                problems.append(f"{marker.path}:{at}: `{marker.command}` has no row '{label}' in this table; its "
                                f"rows: {', '.join(rows)}")
            elif rows[label] != line:
                problems.append(f"{marker.path}:{at}: expected {rows[label]}\n  found:    {line}")
        if best is None or len(problems) < len(best):
            best = problems
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("files", nargs="+", metavar="FILE.md")
    parser.add_argument("--aacher", required=True, help="the aacher binary")
    parser.add_argument("--root", default=".", help="where the commands run (the repository root; default: here)")
    o = parser.parse_args()
    markers, errors = [], []
    for path in o.files:
        found, bad = read_markers(path)
        markers += found
        errors += bad
    if errors:
        print("\n".join(errors), file=sys.stderr)
        return 2
    differences, summaries = [], {}
    with tempfile.TemporaryDirectory(prefix="check_doc_tables.") as tmp:
        for m in markers:
            if m.command not in summaries:
                try:
                    out = os.path.join(tmp, str(len(summaries)))
                    summaries[m.command] = report_tables(run_report(os.path.abspath(o.aacher), o.root, m.command, out))
                except ValueError as e:
                    print(f"{m.path}:{m.line}: {e}", file=sys.stderr)
                    return 2
            differences += compare(m, summaries[m.command])
    if differences:
        print("\n".join(differences), file=sys.stderr)
        print(f"{len(differences)} table line(s) differ from what the CSVs give: paste the report's lines "
              "(the expected ones above) or mend the runs", file=sys.stderr)
        return 1
    lines = sum(len(m.table) for m in markers)
    print(f"{len(markers)} tables ({lines} lines) from {len(summaries)} `aacher report` commands match the runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
