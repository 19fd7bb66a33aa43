#!/usr/bin/python3
"""Job-script test (issue 6): signal a running test, resume it, compare with an uninterrupted run.

  1. tools/sweep.py expand tests/sweep/sweep_tiny.toml twice (ref/, int/): names, tests.txt, configs;
     --no-shared-preparation, so that each test prepares its own sample (shared preparations:
     tests/sweep/test_prepare.py).
  2. ref: job_scripts/run_one.sh ref 0 on 1 rank, uninterrupted -> exit 0, status complete.
  3. int: the same test, interrupted twice by SIGTERM sent to run_one.sh (as SLURM/PBS/a user
     would): once while the isotropic stage runs (2 ranks, mpirun: checks that mpirun passes the
     SIGUSR1 that run_one.sh sends on), once while shearing (1 rank, direct). Each time: exit 3, a
     checkpoint file, status 'halted ...'. Then a third run (2 ranks) finishes (exit 0, complete) and a
     fourth is skipped (complete; runs.csv unchanged).
  4. The interrupted run's time series equals the uninterrupted one EXACTLY: every /timeseries
     dataset of results.h5 bit for bit, and timeseries.csv byte for byte (the solver is bit-identical
     across restarts and rank counts).
  5. job_scripts/run_local.sh on ref/ with -j 2: test 0 is skipped, test 1 runs; SIGTERM to the
     runner while test 1 shears -> exit 3 and a checkpoint; again -> exit 0, both complete.
  6. tools/sweep.py summarize on ref/: summary.csv/h5 values against the time series and runs.csv,
     and the figures (tools/figures.py).
Every failed check is printed; exit 0 only when all pass.

usage: test_restart.py --repo REPO --dem BIN --work DIR
"""
import csv
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import PY, args, check, differing, fresh_dir, job_env, runs, status, summary, timeseries  # noqa: E402

SAFETY_S = 600  # only against a hung process; the checks never depend on timing


def log_size(d):
    p = os.path.join(d, "run.log")
    return os.path.getsize(p) if os.path.exists(p) else 0


def wait_for_line(proc, d, marker, offset):
    """Waits until run.log (from byte offset on) shows marker; False if proc ended first. (Under mpirun the
    solver's stdout is a pty, so its progress lines are \\r-refreshed, not newline-ended: search the text.)"""
    t0 = time.time()
    p = os.path.join(d, "run.log")
    tail = ""
    while time.time() - t0 < SAFETY_S:
        if os.path.exists(p):
            with open(p, "rb") as fh:
                fh.seek(offset)
                new = fh.read()
            offset += len(new)
            tail = tail[-len(marker):] + new.decode(errors="replace")
            if marker in tail:
                return True
        if proc.poll() is not None:
            return False
        time.sleep(0.05)
    proc.kill()
    return False


def interrupted_segment(cmd, env, d, prefix, what):
    off = log_size(d)
    p = subprocess.Popen(cmd, env=env)
    seen = wait_for_line(p, d, prefix, off)
    if not check(seen, f"{what}: the run reached '{prefix}' (exit {p.poll()} otherwise)"):
        p.wait()
        return False
    p.send_signal(signal.SIGTERM)
    rc = p.wait(timeout=SAFETY_S)
    check(rc == 3, f"{what}: SIGTERM -> checkpoint and exit 3 (got {rc})")
    ck = sorted(f for f in os.listdir(os.path.join(d, "checkpoints")) if f.startswith("ckpt_"))
    check(len(ck) > 0, f"{what}: a checkpoint file was written ({ck})")
    st = status(d)
    check(st.startswith("halted"), f"{what}: status is 'halted ...' (got '{st}')")
    return rc == 3


def main():
    a = args()
    py, sweep_py, run_one, run_local, spec = PY, a.sweep_py, a.run_one, a.run_local, a.spec
    fresh_dir(a.work)
    env = job_env(a.dem)

    # 1. expand
    ref, intr = os.path.join(a.work, "ref"), os.path.join(a.work, "int")
    for d in (ref, intr):
        r = subprocess.run([py, sweep_py, "expand", spec, d, "--dem", a.dem, "--no-shared-preparation"], env=env)
        check(r.returncode == 0, f"expand into {d}")
    names = open(os.path.join(ref, "tests.txt")).read().split()
    check(names == ["CS-100-b0.0", "CS-100-b1.0"], f"tests.txt lists the paper's labels in order ({names})")
    name = names[0]
    dref, dint = os.path.join(ref, name), os.path.join(intr, name)

    # 2. uninterrupted reference (1 rank)
    r = subprocess.run([run_one, ref, "0"], env=dict(env, DEM_RANKS="1"))
    check(r.returncode == 0 and status(dref) == "complete", f"reference run: exit {r.returncode}, status {status(dref)}")

    # 3. interrupted twice, resumed at another rank count each time
    ok = interrupted_segment([run_one, intr, name], dict(env, DEM_RANKS="2"), dint, "[isotropic] step",
                             "segment 1 (2 ranks, mpirun, isotropic stage)")
    ok = ok and interrupted_segment([run_one, intr, "0"], dict(env, DEM_RANKS="1"), dint, "[shear] step",
                                    "segment 2 (1 rank, shearing)")
    r = subprocess.run([run_one, intr, "0"], env=dict(env, DEM_RANKS="2"))
    check(r.returncode == 0 and status(dint) == "complete", f"segment 3 (2 ranks) finishes: exit {r.returncode}, "
          f"status {status(dint)}")
    rr = runs(dint)
    check([x["exit_code"] for x in rr] == ["3", "3", "0"], f"runs.csv: exit codes 3, 3, 0 ({[x['exit_code'] for x in rr]})")
    check(len(rr) == 3 and rr[0]["action"] == "start" and rr[1]["action"].startswith("resume ckpt_")
          and rr[2]["action"].startswith("resume ckpt_"), f"runs.csv actions start, resume, resume")
    check(all(float(x["wall_seconds"]) > 0 for x in rr), "runs.csv records the wall time of every run")
    r = subprocess.run([run_one, intr, "0"], env=env, stdout=subprocess.PIPE, text=True)
    check(r.returncode == 0 and "complete, skipped" in r.stdout and len(runs(dint)) == 3,
          f"a complete test is skipped ({r.stdout.strip()})")

    # 4. exact comparison
    if os.path.exists(os.path.join(dref, "results.h5")) and os.path.exists(os.path.join(dint, "results.h5")):
        tr, ti = timeseries(dref), timeseries(dint)
        check(sorted(tr) == sorted(ti), "same time-series columns")
        n_sh = int((tr["stage"] == 4).sum())
        check(n_sh > 5, f"the reference has shearing rows ({n_sh})")
        diff = differing(tr, ti)
        check(not diff, "interrupted + resumed == uninterrupted, bit for bit, every /timeseries dataset" +
              (f" (differ: {diff[:8]})" if diff else f" ({len(tr)} datasets, {len(tr['step'])} rows)"))
        same_csv = open(os.path.join(dref, "timeseries.csv")).read() == open(os.path.join(dint, "timeseries.csv")).read()
        check(same_csv, "timeseries.csv identical")

    # 5. the local runner: skip test 0, run test 1, stop it with SIGTERM, resume
    d1 = os.path.join(ref, names[1])
    off = log_size(d1)
    p = subprocess.Popen([run_local, ref, "-j", "2", "-n", "1"], env=env)
    seen = wait_for_line(p, d1, "[shear] step", off)
    if check(seen, "run_local: test 1 reached shearing"):
        p.send_signal(signal.SIGTERM)
    rc = p.wait(timeout=SAFETY_S)
    check(rc == 3, f"run_local stopped by SIGTERM exits 3 (got {rc})")
    check(status(d1).startswith("halted"), f"run_local: test 1 halted with a checkpoint ({status(d1)})")
    check(len(runs(dref)) == 1, "run_local skipped the complete test 0 (no new run recorded)")
    r = subprocess.run([run_local, ref, "-j", "2", "-n", "1"], env=env)
    check(r.returncode == 0 and status(d1) == "complete", f"run_local again: exit {r.returncode}, test 1 {status(d1)}")
    r = subprocess.run([py, sweep_py, "status", ref], env=env, stdout=subprocess.PIPE, text=True)
    check("2 complete (of 2)" in r.stdout, f"tools/sweep.py status: {r.stdout.strip().splitlines()[-1]}")

    # 6. the summary of the sweep (and the figures through tools/figures.py)
    r = subprocess.run([py, sweep_py, "summarize", ref], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True)
    check(r.returncode == 0, f"tools/sweep.py summarize exits 0 ({r.stdout.strip().splitlines()[:1]})")
    summ = os.path.join(ref, "summary")
    rows = list(csv.DictReader(open(os.path.join(summ, "summary.csv")))) if r.returncode == 0 else []
    check([x["test"] for x in rows] == names, f"summary.csv: one row per test in order ({[x['test'] for x in rows]})")
    for x in rows:
        d = os.path.join(ref, x["test"])
        sh = timeseries(d, stage=4)
        phi, ev, e1, zm, fn = sh["phi_m_deg"], sh["epsv"], sh["eps1"], sh["Zm"], sh["mean_fn"]
        k = int(np.argmax(phi))
        wall = sum(float(y["wall_seconds"]) for y in runs(d))
        rel = lambda a_, b_: abs(float(a_) - b_) <= 1e-5 * max(abs(b_), 1e-12)  # noqa: E731 (6 digits in the CSV)
        check(rel(x["phi_p_deg"], phi.max()) and rel(x["eps1_peak_pct"], 100 * e1[k]) and rel(x["Zm_peak"], zm[k])
              and rel(x["mean_fn_peak_N"], fn[k]) and rel(x["mean_fn_end_N"], fn[-1]),
              f"{x['test']}: phi_p = max phi_m, eps1, Zm and <fn> at the peak, <fn> at the end")
        check(x["short"] == "1" and rel(x["epsv_15_pct"], 100 * ev[-1]), f"{x['test']}: shorter than 15 %: flagged, "
              "eps_v at the end")
        check(abs(float(x["wall_seconds"]) - wall) < 0.06 and x["runs"] == str(len(runs(d))),
              f"{x['test']}: wall time = sum over runs.csv ({x['wall_seconds']} s, {x['runs']} runs)")
    if os.path.exists(os.path.join(summ, "summary.h5")):
        with h5py.File(os.path.join(summ, "summary.h5"), "r") as f:
            check(f["phi_p_deg"].shape == (len(names),) and "doc" in f["phi_p_deg"].attrs, "summary.h5 columns with docs")
    else:
        check(False, "summary.h5 written")
    check(os.path.exists(os.path.join(summ, "figures", "index.csv")) and
          os.path.exists(os.path.join(summ, "figures", "fig06a_phip_vs_b_s100.png")), "figures written by tools/figures.py")

    return summary()


if __name__ == "__main__":
    sys.exit(main())
