#!/usr/bin/python3
"""tools/demtools/scorecard_stats.py: the seed scatter of replicate samples and the comparisons that say 'not
resolved' when a difference lies within it (the scorecard's verdicts on a campaign with replicates).

usage: scorecard_stats.py --repo REPO
"""
import argparse
import math
import os
import sys

ap = argparse.ArgumentParser()
ap.add_argument("--repo", required=True)
a = ap.parse_args()
sys.path.insert(0, os.path.join(a.repo, "tools"))
from demtools import scorecard_stats as st  # noqa: E402

fails = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        fails.append(what)


# pooled standard deviation: cells with one value do not count
sd = st.pooled_sd([[1.0, 3.0], [10.0, 12.0, 14.0], [5.0]])
check(abs(sd - math.sqrt((2.0 + 8.0) / 3)) < 1e-12, f"pooled sd over (1, 3) and (10, 12, 14) = sqrt(10/3) (got {sd})")
check(math.isnan(st.pooled_sd([[1.0], [2.0]])), "no cell with two seeds: no scatter (NaN)")

# a difference: resolved beyond 2 sd of the difference, else None
check(st.greater(30.0, 29.0, 0.3, 0.3) is True, "30 > 29 with sd 0.3 each (margin 1 > 2 x 0.42): resolved, True")
check(st.greater(30.0, 29.5, 0.3, 0.3) is None, "30 > 29.5 with sd 0.3 each (margin 0.5 < 0.85): not resolved")
check(st.greater(29.0, 30.0, 0.3, 0.3) is False, "29 > 30 with sd 0.3 each: resolved, False")
check(st.greater(29.5, 30.0) is False, "without a scatter every comparison is resolved")
check(st.greater(0.85, 0.8, 0.01) is True and st.greater(0.81, 0.8, 0.01) is None,
      "a sample against a threshold: only its own sd counts")
check(st.within(0.01, 0.0, 0.03, 0.005) is True and st.within(0.025, 0.0, 0.03, 0.005) is None
      and st.within(0.05, 0.0, 0.03, 0.005) is False, "|a - b| < tol: resolved only away from the tolerance")

# a trend with b: the slope against its standard error
bs = [0, 0.2, 0.4, 0.6, 0.8, 1.0]
rising = [30.0, 30.5, 31.0, 31.5, 32.0, 32.5]
check(st.trend(bs, rising, +1, 0.3) is True, "slope 2.5 per unit b, sd 0.3 (SE 0.36): rises, resolved")
check(st.trend(bs, [30.0, 30.1, 30.0, 30.2, 30.1, 30.2], +1, 0.3) is None, "slope 0.17 with SE 0.36: not resolved")
check(st.trend(bs, rising, -1, 0.3) is False, "a resolved rise is not a fall")
check(st.trend(bs, [30.0, 30.1, 30.0, 30.2, 30.1, 30.2], +1) is True, "without a scatter the rank correlation decides")

# the position of a maximum
phi = [30.0, 31.0, 32.0, 34.0, 33.0, 31.5]
check(st.argmax_at(bs, phi, 0.6, 0.2) is True, "max at 0.6 by 1 over the next (> 2 sqrt2 x 0.2): resolved at the target")
check(st.argmax_at(bs, phi, 0.6, 0.5) is None, "the same with sd 0.5 (margin 1.41 needed): not resolved")
check(st.argmax_at(bs, phi, 0.8, 0.2) is False, "the max (b = 0.6) exceeds b = 0.8 by 1 > 2 sqrt2 x 0.2: resolved, not at 0.8")
check(st.argmax_at(bs, phi, 0.8, 0.4) is None, "the same with sd 0.4 (margin 1.13 needed): not resolved")
check(st.argmax_at(bs, phi, 0.0, 0.2) is False, "the max exceeds b = 0 by 4: resolved, not at the target")

# verdicts
check(st.verdict([True, True]) == "yes" and st.verdict([False, False]) == "no", "yes / no")
check(st.verdict([True, False, None]) == "partly", "resolved comparisons that disagree: partly")
check(st.verdict([True, None]) == "not resolved (1 yes, 0 no, 1 within the scatter)"
      and st.verdict([False, False, None]) == "not resolved (0 yes, 2 no, 1 within the scatter)"
      and st.verdict([None, None]) == st.NOT_RESOLVED, "comparisons within the scatter: not resolved, with the counts")
check(st.verdict(["skip", True]) == "yes" and st.verdict(["skip"]) == "n/a", "skipped comparisons do not count")
check(st.all3(True, None) is None and st.all3(False, None) is False and st.all3(True, True) is True, "all3")
print(f"{len(fails)} failure(s)")
sys.exit(1 if fails else 0)
