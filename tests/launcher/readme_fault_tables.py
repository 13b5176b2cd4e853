#!/usr/bin/env python3
"""The README's two fault-campaign tables are those of the committed campaign results.

Runs scripts/fault-table on experiments/results/fault_matrix.md and fault_matrix_rough.md
and compares each row with the README's table of the same header, the README's "(was ...)"
remarks and footnote marks left out: a table not regenerated with its results fails.

  readme_fault_tables.py SOURCE_DIR
"""
import re
import subprocess
import sys


def strip_was(line):
    line = re.sub(r" \(was [^)]*\)", "", line)
    line = re.sub(r"; was [^)]*\)", ")", line)
    return re.sub("[⁰¹²³⁴⁵⁶⁷⁸⁹]", "", line)


def readme_table(readme, header):
    """The rows of the README's first table whose header is `header`."""
    lines = readme.splitlines()
    for i, line in enumerate(lines):
        if line.strip() == header:
            rows = []
            for row in lines[i + 2:]:
                if not row.startswith("|"):
                    return rows
                rows.append(strip_was(row.strip()))
            return rows
    sys.exit(f"README.md: no table with the header {header}")


def main():
    src = sys.argv[1]
    with open(f"{src}/README.md", encoding="utf-8") as f:
        readme = f.read()
    failed = False
    for results, course in (("fault_matrix", False), ("fault_matrix_rough", True)):
        out = subprocess.run([sys.executable, f"{src}/scripts/fault-table",
                              f"{src}/experiments/results/{results}.md"] +
                             (["--course"] if course else []),
                             check=True, capture_output=True, text=True).stdout.splitlines()
        want = [strip_was(line.strip()) for line in out[2:]]
        got = readme_table(readme, out[0].strip())
        if got != want:
            failed = True
            print(f"README.md's {results} table is not experiments/results/{results}.md's "
                  "(scripts/fault-table):")
            for g, w in zip(got, want):
                if g != w:
                    print(f"  README:  {g}\n  results: {w}")
            if len(got) != len(want):
                print(f"  {len(got)} rows in the README, {len(want)} in the results")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
