#!/usr/bin/env python3
"""Servo quality and wall time of every test of a sweep.

usage: servo_qc.py SWEEP_DIR [--after-pct 0.5] [--csv OUT.csv]

For each test folder with a timeseries.csv: over the shearing rows (stage == 4) with eps1 >= AFTER
(eps1 in %), the largest sigma3 / sigma0 - 1 (with its sign) and the largest b_measured - b (with its
sign), and both at the phi_m peak (argmax of phi_m_deg over all shearing rows, as tools/sweep.py
summarize). Also the wall time, the number of runs, the steps (total / shearing) and steps/s (total /
wall) from runs.csv and the time series, and the code_version attribute of results.h5.
Prints a markdown table (one row per test) and a summary line; --csv writes the numbers.
"""
import argparse
import csv
import os
import sys

import numpy as np

from demtools.readers import SHEAR_STAGE, read_runs, read_toml, text_attr, timeseries_csv


def signed_max(x):
    if len(x) == 0:
        return float("nan")
    return float(x[np.argmax(np.abs(x))])


def code_version(d):
    try:
        return text_attr(d, "code_version")
    except Exception:
        return ""


def sample_config(d):
    """(sigma0 in Pa, b) from the test's config.toml."""
    c = read_toml(os.path.join(d, "config.toml"))
    return 1e3 * float(c["isotropic"]["sigma0_kPa"]), float(c["shear"]["b"])


def one(d, after):
    c = timeseries_csv(os.path.join(d, "timeseries.csv"))
    s0, b = sample_config(d)
    sh = c["stage"] == SHEAR_STAGE
    if not sh.any():
        raise ValueError("no shearing rows")
    cs = {k: v[sh] for k, v in c.items()}
    e1 = 100 * cs["eps1_frac"]
    k = int(np.argmax(cs["phi_m_deg"]))
    m = e1 >= after
    d3 = cs["sigma3_Pa"] / s0 - 1
    db = cs["b_measured"] - b
    runs = read_runs(d)
    wall = sum(float(r["wall_seconds"]) for r in runs)
    steps = int(c["step"][-1])
    shear_steps = int(cs["step"][-1] - cs["step"][0])
    return dict(
        test=os.path.basename(d), sigma0_kPa=s0 / 1e3, b=b,
        sigma3_dev_max_pct=100 * signed_max(d3[m]), sigma3_dev_peak_pct=100 * float(d3[k]),
        b_dev_max=signed_max(db[m]), b_dev_peak=float(db[k]),
        eps1_peak_pct=float(e1[k]), eps1_end_pct=float(e1[-1]),
        wall_seconds=wall, runs=len(runs), steps=steps, shear_steps=shear_steps,
        steps_per_s=steps / wall if wall > 0 else float("nan"), code_version=code_version(d),
        ranks=",".join(sorted({r["ranks"] for r in runs})),
    )


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("sweep")
    ap.add_argument("--after-pct", type=float, default=0.5, help="ignore the shearing rows below this eps1 [%%]")
    ap.add_argument("--csv")
    a = ap.parse_args(argv)
    tests = []
    order = os.path.join(a.sweep, "tests.txt")
    names = [l.strip() for l in open(order) if l.strip()] if os.path.exists(order) else sorted(os.listdir(a.sweep))
    for n in names:
        d = os.path.join(a.sweep, n)
        if not os.path.exists(os.path.join(d, "timeseries.csv")) or not os.path.exists(os.path.join(d, "runs.csv")):
            print(f"# {n}: no timeseries.csv or runs.csv, skipped", file=sys.stderr)
            continue
        try:
            t = one(d, a.after_pct)
        except ValueError:  # no shearing rows yet
            print(f"# {n}: no shearing rows, skipped", file=sys.stderr)
            continue
        if t["eps1_end_pct"] < 15.0 - 1e-6:
            print(f"# {n}: eps1 reached {t['eps1_end_pct']:.2f} % only (running or stopped), skipped", file=sys.stderr)
            continue
        tests.append(t)
    print(f"| test | max σ3/σ0 − 1 after ε1 = {a.after_pct:g} % [%] | σ3/σ0 − 1 at φp [%] | "
          f"max b_meas − b after {a.after_pct:g} % | b_meas − b at φp | ε1 at φp [%] | wall s | runs | "
          "steps (total / shear) | steps/s | code_version |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for t in tests:
        print(f"| {t['test']} | {t['sigma3_dev_max_pct']:+.2f} | {t['sigma3_dev_peak_pct']:+.2f} | {t['b_dev_max']:+.4f} | "
              f"{t['b_dev_peak']:+.4f} | {t['eps1_peak_pct']:.2f} | {t['wall_seconds']:.0f} | {t['runs']} | "
              f"{t['steps']} / {t['shear_steps']} | {t['steps_per_s']:.0f} | {t['code_version']} |")
    if tests:
        w3 = max(tests, key=lambda t: abs(t["sigma3_dev_max_pct"]))
        wb = max(tests, key=lambda t: abs(t["b_dev_max"]))
        w3p = max(tests, key=lambda t: abs(t["sigma3_dev_peak_pct"]))
        wbp = max(tests, key=lambda t: abs(t["b_dev_peak"]))
        n3 = sum(abs(t["sigma3_dev_max_pct"]) > 2 for t in tests)
        nb = sum(abs(t["b_dev_max"]) > 0.02 for t in tests)
        walls = [t["wall_seconds"] for t in tests]
        print(f"\n{len(tests)} tests. Worst sigma3 after {a.after_pct:g} %: {w3['sigma3_dev_max_pct']:+.2f} % ({w3['test']}); "
              f"at the peak: {w3p['sigma3_dev_peak_pct']:+.2f} % ({w3p['test']}). Worst b: {wb['b_dev_max']:+.4f} ({wb['test']}); "
              f"at the peak: {wbp['b_dev_peak']:+.4f} ({wbp['test']}). Outside ±2 %: {n3}; outside ±0.02: {nb}. "
              f"Wall time: mean {np.mean(walls):.0f} s, min {min(walls):.0f}, max {max(walls):.0f}, sum {sum(walls):.0f} s.")
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(tests[0].keys()))
            w.writeheader()
            w.writerows(tests)


if __name__ == "__main__":
    main(sys.argv[1:])
