#!/usr/bin/python3
"""Bad dataset folders and calibration configs given to dem_calibrate (issue 7 "Bad input", issue
27): a missing column, a unit it cannot read, an absent test file, NaNs, strain that does not
increase, a file separated by semicolons, a config naming a test the dataset does not have, a
stress typed in Pa, a mistyped key. Each must give exit code 2, a message naming the file and the
row (line) or column (or the key), and leave the output folder uncreated; `dem_calibrate --check`
must refuse what the run refuses. A dataset with strain jitter is accepted, and --check says how
many rows of which file it dropped.

  calib_bad_input.py --exe build/bin/dem_calibrate --work DIR [--markdown docs/bad_input.md]
"""
import argparse
import hashlib
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "regression"))
from md_section import write_section  # noqa: E402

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
    # issue 27
    ("semicolon-separated test file", {"tests.csv": MANIFEST, "a.csv": GOOD.replace(",", ";")},
     ["a.csv line 1", "is one column: the file is separated by semicolons (';')", "comma-separated"]),
    ("semicolon-separated manifest", {"tests.csv": MANIFEST.replace(",", ";"), "a.csv": GOOD},
     ["tests.csv line 1", "separated by semicolons"]),
    ("tab-separated test file", {"tests.csv": MANIFEST, "a.csv": GOOD.replace(",", "\t")},
     ["a.csv line 1", "separated by tabs"]),
]

# issue 27: a calibration config that does not fit the dataset (or itself), given to --check and to
# the run: name, config text, mode ("check" or "run"), strings the message must contain
CONFIG_CASES = [
    ("calibrate names a test the dataset does not have (--check)", '[data]\ncalibrate = ["B"]\n', "check",
     ["[data] calibrate names test 'B'", "does not have (its tests: A); did you mean 'A'?"]),
    ("the same, the run", '[data]\ncalibrate = ["B"]\n', "run",
     ["[data] calibrate names test 'B'", "does not have (its tests: A); did you mean 'A'?"]),
    ("validate names a test the dataset does not have (--check)", '[data]\nvalidate = ["A2"]\n', "check",
     ["[data] validate names test 'A2'"]),
    ("calibrate_sigma3_kPa selects no test (--check)", "[data]\ncalibrate_sigma3_kPa = [50.0]\n", "check",
     ["calibrate_sigma3_kPa = [50] selects no test", "nominal sigma3 [kPa]: 100"]),
    ("the same, the run", "[data]\ncalibrate_sigma3_kPa = [50.0]\n", "run",
     ["calibrate_sigma3_kPa = [50] selects no test", "nominal sigma3 [kPa]: 100"]),
    ("a stress in Pa in a kPa key (--check)", "[data]\ncalibrate_sigma3_kPa = [100e3]\n", "check",
     ["'data.calibrate_sigma3_kPa' = 100000 is out of range (0, 100000) kPa",
      "looks like Pa typed into a kPa key (100000 Pa = 100 kPa)"]),
    ("a mistyped key (--check)", '[data]\ncalibrat = ["A"]\n', "check",
     ["unknown calibration key 'data.calibrat'; did you mean 'data.calibrate'?"]),
    ("a mistyped solver key (--check)", "[solver.isotropic]\nsigma0 = 100.0\n", "check",
     ["unknown key 'isotropic.sigma0'; did you mean 'isotropic.sigma0_kPa'?"]),
    ("an integer key given 2.5 (--check)", "[calibration]\nmaxeval = 2.5\n", "check",
     ["'calibration.maxeval' must be an integer, got 2.5"]),
    ("more ranks per simulation than the job has", '[run]\nranks_per_sim = 4\n', "run",
     ["run.ranks_per_sim = 4 needs 4 MPI ranks", "this job has 1"]),
    ("an unknown gate", '[diagnosis]\ngate = "strict"\n', "check", ["'diagnosis.gate' must be noise or paired"]),
    ("a simulation cap no budget fits (diagnosis.sizing = auto)", '[diagnosis]\nsizing = "auto"\n[run]\nmax_simulations = 10\n',
     "run", ["run.max_simulations = 10 cannot pay for the sizing", "no resolve is reachable within it"]),
    ("an unknown sizing", '[diagnosis]\nsizing = "big"\n', "check", ["'diagnosis.sizing' = \"big\" (valid: \"fixed\", \"auto\")"]),
]

# accepted with a note: axial strain stepping back within the 0.1 % jitter tolerance (line 4) and
# repeating (line 6); --check must say how many rows of which file it dropped
JITTER = "eps1_pct,epsv_pct,q_kPa\n0,0,0\n1,0.2,100\n0.95,0.2,101\n2,0.1,150\n2,0.1,151\n3,-0.2,170\n"


def tree_digest(d):
    out = {}
    for root, _, files in os.walk(d):
        for x in files:
            p = os.path.join(root, x)
            out[os.path.relpath(p, d)] = hashlib.sha256(open(p, "rb").read()).hexdigest()
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--exe", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--markdown", help="write the table of cases as the dem_calibrate section of this file")
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               DEM_CALIB_CACHE=os.path.join(a.work, "cache"))
    failures, rows = [], []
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
        rows.append((name, "dataset: " + ", ".join(sorted(files)), "dem_calibrate --data DATA --out OUT --no-plot",
                     p.returncode, msg.splitlines()[-1] if msg else "", "ok" if not bad else "FAIL"))
        if bad:
            failures.append(f"{name}: " + "; ".join(bad))

    # a good dataset, bad configs: --check refuses what the run refuses
    data = os.path.join(a.work, "good")
    os.makedirs(data)
    open(os.path.join(data, "tests.csv"), "w").write(MANIFEST)
    open(os.path.join(data, "a.csv"), "w").write(GOOD)
    before = tree_digest(data)
    for i, (name, cfg, mode, must) in enumerate(CONFIG_CASES):
        cp = os.path.join(a.work, f"config{i}.toml")
        open(cp, "w").write(cfg)
        out = os.path.join(a.work, f"config_out{i}")
        args = ["--check", "--data", data, "--config", cp] if mode == "check" else \
            ["--data", data, "--config", cp, "--out", out, "--no-plot"]
        p = subprocess.run([a.exe] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        msg = (p.stderr + p.stdout).strip()
        bad = []
        if p.returncode != 2:
            bad.append(f"exit {p.returncode} (expected 2)")
        for m in must:
            if m not in msg:
                bad.append(f"message lacks {m!r}")
        if os.path.exists(out):
            bad.append("output folder was created")
        if tree_digest(data) != before:
            bad.append("the dataset folder changed")
        last = msg.splitlines()[-1] if msg else "(no message)"
        print(f"[{'ok' if not bad else 'FAIL'}] {name}: {last}")
        shown = "dem_calibrate " + " ".join(args).replace(a.work + "/", "")
        rows.append((name, "config: `" + cfg.strip().replace("\n", " ") + "`", shown, p.returncode, last,
                     "ok" if not bad else "FAIL"))
        if bad:
            failures.append(f"{name}: " + "; ".join(bad))

    # accepted: jitter rows dropped, and said so per file
    jd = os.path.join(a.work, "jitter")
    os.makedirs(jd)
    open(os.path.join(jd, "tests.csv"), "w").write(MANIFEST)
    open(os.path.join(jd, "a.csv"), "w").write(JITTER)
    p = subprocess.run([a.exe, "--check", "--data", jd], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                       env=env)
    must = [os.path.join(jd, "a.csv") + ": 2 of 6 rows dropped as jitter", "by at most 0.05 %", "lines 4, 6",
            "(test A)", "A            TC  sigma3   100.0 kPa  Dr 60.00 %  RC   0.0 %  4 points"]
    bad = ([f"exit {p.returncode} (expected 0)"] if p.returncode != 0 else []) + \
        [f"output lacks {m!r}" for m in must if m not in p.stdout]
    note = next((l for l in p.stdout.splitlines() if l.startswith("note:")), "(no note)")
    print(f"[{'ok' if not bad else 'FAIL'}] strain jitter: {note}")
    rows.append(("strain jitter (accepted)", "a.csv: axial strain back by 0.05 % (line 4), repeated (line 6)",
                 "dem_calibrate --check --data DATA", p.returncode, note.replace(a.work + "/", ""),
                 "ok" if not bad else "FAIL"))
    if bad:
        failures.append("strain jitter: " + "; ".join(bad))

    if a.markdown:
        esc = lambda s: s.replace("|", "\\|")  # noqa: E731
        body = ("Every case below is run by the `calib_bad_input` test (`tests/calibration/calib_bad_input.py`, "
                "`ctest -L badinput`): a dataset folder or a calibration config that must be refused with exit "
                "code 2, a message naming the file and line (or the key), and no output folder; `--check` refuses "
                "what the run refuses. The last case is accepted: rows whose axial strain steps back within the "
                "0.1 % jitter tolerance are dropped and counted per file. `DATA` is the case's dataset folder "
                "(`tests.csv` and `a.csv`), paths are relative to the test's work folder.\n\n"
                "| case | bad input | command | exit | message | result |\n|---|---|---|---|---|---|\n")
        for name, what, cmd, rc, msg, status in rows:
            body += f"| {name} | {esc(what)} | `{esc(cmd)}` | {rc} | {esc(msg.replace(a.work + '/', ''))} | {status} |\n"
        write_section(a.markdown, "# Bad input", "## `dem_calibrate`", body)
        print("wrote " + a.markdown)
    if failures:
        print("\n".join(failures))
        sys.exit(1)
    print("PASS")


if __name__ == "__main__":
    main()
