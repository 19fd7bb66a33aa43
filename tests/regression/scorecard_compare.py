#!/usr/bin/python3
"""tools/scorecard_compare.py on the committed scorecard: against itself no claim changes; against a
copy with one verdict flipped exactly that claim changes; a file without a summary table is refused.

usage: scorecard_compare.py --repo REPO --work DIR
"""
import argparse
import os
import shutil
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repo", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    tool = os.path.join(a.repo, "tools", "scorecard_compare.py")
    card = os.path.join(a.repo, "results", "SCORECARD.md")
    fails = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            fails.append(what)

    def run(*args):
        return subprocess.run([sys.executable, tool, *args], capture_output=True, text=True)

    r = run(card, card, "--labels", "a", "b", "--out", os.path.join(a.work, "same.md"))
    check(r.returncode == 0 and " claims change: none." in r.stdout, f"a scorecard against itself: no claim changes "
          f"(exit {r.returncode}; {r.stderr.strip()[-200:]})")
    # flip the sigma3 = 100 verdict of M3b (yes -> no)
    lines = open(card).read().splitlines()
    flipped = []
    for l in lines:
        if l.startswith("| M3b |"):
            cells = l.split(" | ")
            cells[2] = "no" if cells[2] != "no" else "yes"
            l = " | ".join(cells)
        flipped.append(l)
    other = os.path.join(a.work, "flipped.md")
    open(other, "w").write("\n".join(flipped) + "\n")
    r = run(card, other, "--labels", "scale 0.4", "scale 1")
    check(r.returncode == 0 and "1 of " in r.stdout and "claims change: M3b." in r.stdout,
          "one flipped verdict: exactly that claim changes")
    row = [l for l in r.stdout.splitlines() if l.startswith("| M3b |")]
    check(len(row) == 1 and "**yes**" in row[0] and "scale 1: sigma3 = 100" in r.stdout,
          "the changed claim is marked and the columns are labelled")
    bad = os.path.join(a.work, "bad.md")
    open(bad, "w").write("# no summary here\n")
    r = run(card, bad, "--labels", "a", "b")
    check(r.returncode != 0 and "no '## Summary' table" in r.stderr, "a file without a summary table is refused")
    print(f"{len(fails)} failed" if fails else "all passed")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
