#!/usr/bin/python3
"""Bad dataset folders given to dem_calibrate (issue 7 "Bad input"): a missing column, a unit it
cannot read, an absent test file, NaNs, strain that does not increase. Each must give exit code 2,
a message naming the file and the row (line) or column, and leave the output folder uncreated.

  calib_bad_input.py --exe build/bin/dem_calibrate --work DIR
"""
import argparse
import os
import shutil
import subprocess
import sys

GOOD = "eps1_pct,epsv_pct,q_kPa\n0,0,0\n1,0.2,100\n2,0.1,150\n3,-0.2,170\n"
MANIFEST = "test_id,file,nominal_sigma3_kPa,Dr0_pct\nA,a.csv,100,60\n"

CASES = [
    # name, {file: text}, strings the message must contain
    ("missing column", {"tests.csv": MANIFEST, "a.csv": "eps1_pct,q_kPa\n0,0\n1,100\n2,150\n"},
     ["a.csv", "missing column 'epsv_pct'"]),
    ("unit it cannot read", {"tests.csv": MANIFEST, "a.csv": "eps1_pct,epsv_pct,q_psi\n0,0,0\n1,0.1,10\n2,0.2,15\n"},
     ["a.csv", "'q_psi'", "unit 'psi'"]),
    ("absent test file", {"tests.csv": MANIFEST + "B,b.csv,100,60\n", "a.csv": GOOD},
     ["tests.csv line 3, column 'file'", "b.csv", "does not exist"]),
    ("NaN", {"tests.csv": MANIFEST, "a.csv": "eps1_pct,epsv_pct,q_kPa\n0,0,0\n1,0.1,NaN\n2,0.2,150\n"},
     ["a.csv line 3, column 'q_kPa'", "NaN"]),
    ("strain not increasing", {"tests.csv": MANIFEST,
                               "a.csv": "eps1_pct,epsv_pct,q_kPa\n0,0,0\n1,0.1,100\n2,0.2,150\n0.5,0.2,150\n"},
     ["a.csv line 5, column 'eps1_pct'", "must increase"]),
    ("missing manifest column", {"tests.csv": "test_id,nominal_sigma3_kPa,Dr0_pct\nA,100,60\n", "a.csv": GOOD},
     ["tests.csv", "missing column 'file'"]),
    ("no density", {"tests.csv": "test_id,file,nominal_sigma3_kPa\nA,a.csv,100\n", "a.csv": GOOD},
     ["tests.csv", "'e0' or 'Dr0_pct'"]),
    ("ragged row", {"tests.csv": MANIFEST, "a.csv": "eps1_pct,epsv_pct,q_kPa\n0,0,0\n1,0.1\n2,0.2,150\n"},
     ["a.csv line 3", "2 cells"]),
]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--exe", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    failures = []
    for i, (name, files, must) in enumerate(CASES):
        d = os.path.join(a.work, f"case{i}")
        os.makedirs(d)
        for f, t in files.items():
            open(os.path.join(d, f), "w").write(t)
        out = os.path.join(a.work, f"out{i}")
        p = subprocess.run([a.exe, "--data", d, "--out", out, "--no-plot"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, env=env)
        msg = (p.stderr + p.stdout).strip()
        bad = []
        if p.returncode != 2:
            bad.append(f"exit {p.returncode} (expected 2)")
        for m in must:
            if m not in msg:
                bad.append(f"message lacks {m!r}")
        if os.path.exists(out):
            bad.append("output folder was created")
        print(f"[{'ok' if not bad else 'FAIL'}] {name}: {msg.splitlines()[-1] if msg else '(no message)'}")
        if bad:
            failures.append(f"{name}: " + "; ".join(bad))
    if failures:
        print("\n".join(failures))
        sys.exit(1)
    print("PASS")


if __name__ == "__main__":
    main()
