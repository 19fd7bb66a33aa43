#!/usr/bin/python3
"""A calibration stopped by a signal and run again gives the uninterrupted answer (issue 7, used as a
batch job: a time limit sends SIGTERM, the job script forwards SIGUSR1 to mpirun, a user presses
Ctrl-C). Sends SIGUSR1 to `mpiexec -n 2 dem_calibrate` right after a simulation finished (the other
group is then mid-run), and checks: exit code 3 with a "stopped" message; every cached simulation
result is complete (ok, a shear curve reaching the configured strain): a halted simulation must not
be cached as a short curve; the same command then finishes, using the cache, and its errors and
parameters equal those of an uninterrupted run with its own cache. Fails on any of these.

  calib_interrupt.py --exe build/bin/dem_calibrate --mpiexec mpiexec --config tests/calibration/undeclared_tiny.toml --work DIR
"""
import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from calib_cache import cached_results  # noqa: E402

SAFETY_S = 1800  # a hang guard, not a speed limit


def fail(msg):
    sys.exit("FAIL: " + msg)


def loop_cmd(a, data, out):
    return [a.mpiexec, "-n", "2", "--oversubscribe", a.exe, "--data", data, "--config", a.config, "--out", out,
            "--no-plot"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--exe", required=True)
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--config", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    env0 = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    data = os.path.join(a.work, "data")
    r = subprocess.run([a.exe, "--synthesize", "--config", a.config, "--out", data, "--truth",
                        os.path.join(a.work, "truth.json"), "--quiet"],
                       env=dict(env0, DEM_CALIB_CACHE=os.path.join(a.work, "cache_synth")), text=True,
                       capture_output=True)
    if r.returncode != 0:
        fail(f"--synthesize exit {r.returncode}: {r.stderr[-2000:]}")

    # 1. interrupted run
    cache = os.path.join(a.work, "cache")
    env = dict(env0, DEM_CALIB_CACHE=cache)
    out = os.path.join(a.work, "report")
    log = open(os.path.join(a.work, "interrupted.log"), "w+")
    p = subprocess.Popen(loop_cmd(a, data, out), env=env, stdout=log, stderr=subprocess.STDOUT, text=True)
    t0, seen = time.time(), 0
    while time.time() - t0 < SAFETY_S and p.poll() is None:
        log.flush()
        seen = sum(1 for line in open(log.name) if " done in " in line and " s1 " in line)
        if seen >= 3:  # three trial simulations done: the other group is inside one now
            break
        time.sleep(0.05)
    if p.poll() is not None:
        fail(f"the loop ended (exit {p.returncode}) before it could be interrupted:\n" + open(log.name).read()[-3000:])
    p.send_signal(signal.SIGUSR1)  # mpirun forwards SIGUSR1 to the ranks (job_scripts/ do the same on SIGTERM)
    rc = p.wait(timeout=SAFETY_S)
    text = open(log.name).read()
    print(text[-1500:])
    if rc != 3 or "stopped: interrupted by a signal" not in text:
        fail(f"interrupted loop: exit {rc} (want 3) and a 'stopped: interrupted by a signal' message")
    res = cached_results(cache)
    if not res:
        fail("nothing was cached before the signal")
    for f, h, rows in res:
        if h.get("ok") != "1":
            fail(f"{f}: a cached result that is not ok ({h.get('error')})")
        if h.get("kind") == "shear" and (not rows or rows[-1][0] < 5.0):
            fail(f"{f}: a cached shear curve that ends at eps1 {rows[-1][0] if rows else None} % (< 5 %): "
                 "a halted simulation was cached")
    n_before = len(res)
    print(f"{n_before} complete results cached before the signal")

    # 2. the same command again: finishes from the cache
    r = subprocess.run(loop_cmd(a, data, out), env=env, text=True, capture_output=True)
    if r.returncode != 0:
        fail(f"the resumed loop exit {r.returncode}:\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    resumed = json.load(open(os.path.join(out, "report.json")))
    if resumed["runtime"]["simulations_cached"] < n_before:
        fail(f"the resumed loop read {resumed['runtime']['simulations_cached']} results from the cache, "
             f"{n_before} were there")

    # 3. an uninterrupted run with its own cache gives the same answer
    out2 = os.path.join(a.work, "report_ref")
    r = subprocess.run(loop_cmd(a, data, out2), env=dict(env0, DEM_CALIB_CACHE=os.path.join(a.work, "cache_ref")),
                       text=True, capture_output=True)
    if r.returncode != 0:
        fail(f"the reference loop exit {r.returncode}:\n{r.stderr[-2000:]}")
    ref = json.load(open(os.path.join(out2, "report.json")))
    for k in ("errors", "parameters"):
        if resumed[k] != ref[k]:
            fail(f"report '{k}' differs between the interrupted+resumed and the uninterrupted run:\n"
                 f"{json.dumps(resumed[k])[:1500]}\n{json.dumps(ref[k])[:1500]}")
    if resumed["diagnosis"]["winner"] != ref["diagnosis"]["winner"]:
        fail("the winner differs between the interrupted+resumed and the uninterrupted run")
    print("errors:", json.dumps(ref["errors"])[:400])
    print("PASS")


if __name__ == "__main__":
    main()
