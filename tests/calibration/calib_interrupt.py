#!/usr/bin/python3
"""A calibration stopped by a signal, or killed (kill -9), and run again gives the uninterrupted
answer (issue 7, issue 28; used as a batch job: a time limit sends SIGTERM, the job script forwards
SIGUSR1 to mpirun, a user presses Ctrl-C, a node dies).

  1. SIGUSR1 to `mpiexec -n 2 dem_calibrate` right after a simulation finished (the other group is
     then mid-run): exit code 3 with a "stopped" message; every cached simulation result is
     complete (ok, a shear curve reaching the configured strain, its end line counting its rows): a
     halted simulation must not be cached as a short curve.
  2. The same command twice more, each SIGKILLed at a random moment (seeded: after 1-2 more
     simulations finished plus 0-1.5 s), the mpiexec or one rank (the job dies): every entry of
     the cache under its final name is still whole (*.tmp files may be left).
  3. A torn entry planted under a final name (an entry cut at a random byte or after half its rows,
     as a writer without rename or a power loss leaves) and a stale .tmp: the resumed loop must name the torn entry as
     incomplete and run that simulation again, never read it as a result.
  4. The same command then finishes from the cache; its errors, parameters and winner equal those of
     an uninterrupted run with its own cache to the last digit.
Fails on any of these.

  calib_interrupt.py --exe build/bin/dem_calibrate --mpiexec mpiexec --config tests/calibration/undeclared_tiny.toml --work DIR [--seed N]
"""
import argparse
import glob
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from calib_cache import cached_results, whole  # noqa: E402

SAFETY_S = 1800  # a hang guard, not a speed limit


def fail(msg):
    sys.exit("FAIL: " + msg)


def loop_cmd(a, data, out):
    return [a.mpiexec, "-n", "2", "--oversubscribe", a.exe, "--data", data, "--config", a.config, "--out", out,
            "--no-plot"]


def n_done(path):
    return sum(1 for line in open(path, errors="replace") if " done in " in line and " s1 " in line)


def ranks_of(pid):
    """The pids of the processes started by `pid` (mpiexec's ranks)."""
    out = []
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                st = open(f"/proc/{p}/stat").read()
            except OSError:
                continue
            if int(st[st.rfind(")") + 2:].split()[1]) == pid:
                out.append(int(p))
    return out


def killed_segment(a, data, out, env, rng, k, log_dir):
    """Runs the loop and SIGKILLs it (its mpiexec or one rank) at a random moment; returns what it did."""
    logp = os.path.join(log_dir, f"killed_{k}.log")
    log = open(logp, "w")
    p = subprocess.Popen(loop_cmd(a, data, out), env=env, stdout=log, stderr=subprocess.STDOUT, text=True)
    more, extra = rng.randint(1, 2), rng.uniform(0.0, 1.5)
    t0, base = time.time(), None
    while time.time() - t0 < SAFETY_S and p.poll() is None:
        log.flush()
        n = n_done(logp)
        if base is None:
            base = n
        if n >= base + more:
            break
        time.sleep(0.05)
    time.sleep(extra)
    if p.poll() is not None:
        return f"segment {k}: the loop ended (exit {p.returncode}) before the kill"
    ranks = ranks_of(p.pid)
    target = rng.choice(["mpiexec"] + (["a rank"] if ranks else []))
    os.kill(p.pid if target == "mpiexec" else rng.choice(ranks), signal.SIGKILL)
    rc = p.wait(timeout=SAFETY_S)
    for r in ranks:  # (mpiexec ends them; a rank left alone must not write on)
        try:
            os.kill(r, signal.SIGKILL)
        except ProcessLookupError:
            pass
    if rc == 0:
        fail(f"segment {k}: SIGKILL of {target} but the loop exited 0")
    return (f"segment {k}: SIGKILL of {target} after {more} more simulation(s) + {extra:.2f} s, exit {rc} "
            f"({time.time() - t0:.1f} s)")


def check_whole(cache, when):
    res = cached_results(cache)
    for f, h, rows in res:
        if not whole(h, rows):
            fail(f"{when}: {f} is not a whole entry under its final name (end line {h.get('end')}, {len(rows)} rows)")
        if h.get("ok") != "1":
            fail(f"{when}: {f}: a cached result that is not ok ({h.get('error')})")
        if h.get("kind") == "shear" and (not rows or rows[-1][0] < 5.0):
            fail(f"{when}: {f}: a cached shear curve that ends at eps1 {rows[-1][0] if rows else None} % (< 5 %): "
                 "a halted simulation was cached")
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--exe", required=True)
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--config", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--seed", type=int, default=28)
    a = ap.parse_args()
    rng = random.Random(a.seed)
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
    res = check_whole(cache, "after the signal")
    if not res:
        fail("nothing was cached before the signal")
    print(f"{len(res)} complete results cached before the signal")

    # 2. kill -9 at random moments
    for k in (1, 2):
        print(killed_segment(a, data, out, env, rng, k, a.work))
        res = check_whole(cache, f"after kill {k}")
        print(f"  {len(res)} whole entries in the cache, {len(glob.glob(os.path.join(cache, 'runs', '*.tmp')))} *.tmp")

    # 3. a torn entry under a final name (and a stale temporary): never read as a result
    f, h, rows = res[rng.randrange(len(res))]
    text = open(f).read()
    cut = rng.randrange(len(text) // 3, len(text) - 1)  # its end line is lost, maybe part of a row or header
    if len(rows) >= 3 and rng.random() < 0.5:  # or cut at a row boundary: what a line-by-line reader cannot see
        lines = text.splitlines(keepends=True)
        first_row = next(i for i, l in enumerate(lines) if not l.startswith("#")) + 1
        cut = len("".join(lines[:first_row + len(rows) // 2]))
    open(f, "w").write(text[:cut])
    open(os.path.join(cache, "runs", "0123456789abcdef.csv.tmp"), "w").write("# ok = 1\n# kind = shear\n1,2")
    n_before = len(res) - 1
    print(f"planted: {os.path.basename(f)} ({h.get('kind')}, {len(rows)} rows) cut to {cut} of {len(text)} bytes")

    # 4. the same command again: finishes from the cache
    r = subprocess.run(loop_cmd(a, data, out), env=env, text=True, capture_output=True)
    if r.returncode != 0:
        fail(f"the resumed loop exit {r.returncode}:\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    if f"cache entry {f} is incomplete or corrupt" not in r.stdout:
        fail(f"the resumed loop did not name the torn entry {f} as incomplete:\n{r.stdout[-2000:]}")
    check_whole(cache, "after the resumed loop")
    resumed = json.load(open(os.path.join(out, "report.json")))
    if resumed["runtime"]["simulations_cached"] < n_before:
        fail(f"the resumed loop read {resumed['runtime']['simulations_cached']} results from the cache, "
             f"{n_before} were there")

    # 5. an uninterrupted run with its own cache gives the same answer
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
