#!/usr/bin/python3
"""Prepare once, shear many (issue 24 item 1): the job scripts against today's per-test runs.

  1. tests/sweep/sweep_tiny.toml (2 b values of one preparation) expanded three times: own/
     (--no-shared-preparation), shared/ and par/. expand names one preparation for both tests.
  2. own/: each test prepares and shears itself (run_one.sh, 1 rank): the reference.
  3. shared/: test 0 on 2 ranks (prepares _prep/<key> on 2 ranks, shears on 2), test 1 on 1 rank
     (shears on 1 rank from the 2-rank sample): the preparation runs once (one row in its
     runs.csv), each test shears from it, and every /timeseries dataset of results.h5 (the stages
     before shearing included) and timeseries.csv equal own/'s BIT FOR BIT.
  4. par/: job_scripts/run_local.sh -j 2: both tests start at once, one prepares, the other waits
     for it (the message), the preparation runs once, both equal own/ bit for bit.
  5. A preparation that fails (isotropic.max_steps = 10): the first test fails naming it; the second
     is not sheared (exit 4, no results), `status` shows why; a preparation whose config is missing
     stops its test (exit 2) with a message.
  6. Wall time and particle-steps of own/ and shared/ (runs.csv), printed.
Every failed check is printed; exit 0 only when all pass.

usage: test_prepare.py --repo REPO --dem BIN --work DIR
"""
import csv
import os
import re
import subprocess
import sys

import h5py

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import (PY, args, check, differing, fresh_dir, job_env, runs, status, summary, text_attr,  # noqa: E402
                    timeseries)


def wall(d):
    return sum(float(r["wall_seconds"]) for r in runs(d))


def same_results(d_ref, d, what):
    if not (os.path.exists(os.path.join(d_ref, "results.h5")) and os.path.exists(os.path.join(d, "results.h5"))):
        return check(False, f"{what}: both results.h5 exist")
    tr, ti = timeseries(d_ref), timeseries(d)
    diff = differing(tr, ti)
    stages = sorted(set(int(x) for x in tr["stage"]))
    check(not diff and stages == [2, 3, 4], f"{what}: every /timeseries dataset equal to the per-test run bit for bit "
          f"(stages {stages}, {len(tr['step'])} rows)" + (f"; differ: {diff[:8]}" if diff else ""))
    same_csv = open(os.path.join(d_ref, "timeseries.csv")).read() == open(os.path.join(d, "timeseries.csv")).read()
    return check(same_csv, f"{what}: timeseries.csv byte for byte")


def main():
    a = args()
    py, sweep_py, run_one, run_local, spec = PY, a.sweep_py, a.run_one, a.run_local, a.spec
    fresh_dir(a.work)
    env = job_env(a.dem)

    def sh(cmd, **kw):
        return subprocess.run(cmd, env=kw.pop("env", env), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              **kw)

    # 1. expand
    own, shared, par, bad = (os.path.join(a.work, x) for x in ("own", "shared", "par", "bad"))
    r = sh([py, sweep_py, "expand", spec, own, "--dem", a.dem, "--no-shared-preparation"])
    check(r.returncode == 0 and not os.path.exists(os.path.join(own, "preparations.txt")), "expand own/ (per test)")
    for d in (shared, par):
        r = sh([py, sweep_py, "expand", spec, d, "--dem", a.dem])
        check(r.returncode == 0 and "1 preparation(s)" in r.stdout, f"expand {d}: one shared preparation "
              f"({r.stdout.strip().splitlines()[-1:]})")
    names = open(os.path.join(shared, "tests.txt")).read().split()
    preps = dict(l.split() for l in open(os.path.join(shared, "preparations.txt")))
    key = preps.get(names[0], "?")
    check(sorted(preps) == sorted(names) and len(set(preps.values())) == 1,
          f"both tests ({names}) share preparation {key}")
    pdir = os.path.join(shared, "_prep", key)

    # 2. the reference: per test, 1 rank
    for n in names:
        r = sh([run_one, own, n], env=dict(env, DEM_RANKS="1"))
        check(r.returncode == 0 and status(os.path.join(own, n)) == "complete", f"own/{n}: exit {r.returncode}")

    # 3. shared: prepare on 2 ranks, shear on 2 and on 1
    r = sh([run_one, shared, names[0]], env=dict(env, DEM_RANKS="2"))
    check(r.returncode == 0 and status(os.path.join(shared, names[0])) == "complete",
          f"shared/{names[0]} (2 ranks): exit {r.returncode} {r.stderr.strip()[-300:]}")
    pst = status(pdir)
    check(pst.startswith("stopped after isotropic") and os.path.exists(os.path.join(pdir, "sample.h5")),
          f"_prep/{key}: status '{pst[:40]}...' and sample.h5")
    r = sh([run_one, shared, names[1]], env=dict(env, DEM_RANKS="1"))
    check(r.returncode == 0 and status(os.path.join(shared, names[1])) == "complete",
          f"shared/{names[1]} (1 rank, from the 2-rank sample): exit {r.returncode} {r.stderr.strip()[-300:]}")
    pr = runs(pdir)
    check(len(pr) == 1 and pr[0]["action"].startswith("prepare") and pr[0]["ranks"] == "2",
          f"the preparation ran once, on 2 ranks ({[(x['action'], x['ranks']) for x in pr]})")
    for n in names:
        rr = runs(os.path.join(shared, n))
        check([x["action"] for x in rr] == [f"shear from _prep/{key}"], f"shared/{n}: one run, sheared from the "
              f"preparation ({[x['action'] for x in rr]})")
        ps = text_attr(os.path.join(shared, n), "prepared_sample")
        check(ps == os.path.join(pdir, "sample.h5"), f"shared/{n}: results.h5 names the sample ({ps})")
        same_results(os.path.join(own, n), os.path.join(shared, n), f"shared/{n}")

    # 4. two runners at once: one prepares, the other waits
    r = sh([run_local, par, "-j", "2", "-n", "1"], env=dict(env, DEM_PREP_WAIT_MESSAGE_S="5"))
    check(r.returncode == 0, f"run_local -j 2 on par/: exit {r.returncode} {r.stderr.strip()[-300:]}")
    check("waiting for preparation" in r.stdout, "the second runner waited for the preparation (message)")
    check(len(runs(os.path.join(par, "_prep", key))) == 1, "par/: the preparation ran once")
    for n in names:
        same_results(os.path.join(own, n), os.path.join(par, n), f"par/{n}")
    r = sh([py, sweep_py, "status", par])
    check("2 complete (of 2)" in r.stdout and key in r.stdout, f"status lists the tests and the preparation "
          f"({r.stdout.strip().splitlines()[-1]})")
    # the sweep's run table: one preparation row and one row per test; the busy time is the union of
    # the intervals (two tests at once: less than the sum of their walls)
    table = os.path.join(a.work, "par_runs.csv")
    r = sh([py, sweep_py, "runs", par, "--out", table, "--cores", "2", "64"])
    rows = list(csv.DictReader(open(table))) if os.path.exists(table) else []
    kinds = sorted(x["kind"] for x in rows)
    check(r.returncode == 0 and kinds == ["preparation", "test", "test"], f"runs: the table holds the preparation "
          f"and both tests ({kinds})")
    m = re.search(r"busy wall time \(union of the runs' intervals\): (\d+) s", r.stdout)
    total = sum(float(x["wall_seconds"]) for x in rows)
    check(m is not None and 0 < float(m.group(1)) <= total + 2, f"runs: busy time {m.group(1) if m else '?'} s "
          f"<= the summed walls {total:.0f} s")
    check("projection on 64 cores" in r.stdout, "runs: projection printed")

    # 5. a preparation that fails, and one that is missing
    r = sh([py, sweep_py, "expand", spec, bad, "--dem", a.dem, "--set", "isotropic.max_steps=10"])
    check(r.returncode == 0, "expand bad/ (isotropic.max_steps = 10)")
    bkey = open(os.path.join(bad, "preparations.txt")).read().split()[1]
    r = sh([run_one, bad, names[0]], env=dict(env, DEM_RANKS="1"))
    check(r.returncode not in (0, 3) and f"preparation {bkey} FAILED" in r.stderr,
          f"bad/{names[0]}: the failed preparation is named (exit {r.returncode}: {r.stderr.strip()[:160]})")
    check(status(os.path.join(bad, "_prep", bkey)).startswith("failed"), "bad/: the preparation's status is failed")
    r = sh([run_one, bad, names[1]], env=dict(env, DEM_RANKS="1"))
    check(r.returncode == 4 and f"preparation {bkey} FAILED" in r.stderr and
          not os.path.exists(os.path.join(bad, names[1], "results.h5")),
          f"bad/{names[1]}: not sheared, exit 4, the preparation named ({r.stderr.strip()[:160]})")
    r = sh([py, sweep_py, "status", bad])
    check(f"its preparation {bkey} failed" in r.stdout, "status shows the tests of a failed preparation")
    os.remove(os.path.join(bad, "_prep", bkey, "config.toml"))
    r = sh([run_one, bad, names[0]], env=dict(env, DEM_RANKS="1"))
    check(r.returncode == 2 and "preparation" in r.stderr and "missing" in r.stderr and
          not os.path.exists(os.path.join(bad, names[0], "results.h5")),
          f"a missing preparation stops its test (exit {r.returncode}: {r.stderr.strip()[:160]})")

    # 6. what sharing saved on this sweep
    w_own = sum(wall(os.path.join(own, n)) for n in names)
    w_sh = wall(pdir) + sum(wall(os.path.join(shared, n)) for n in names)
    ts = timeseries(os.path.join(own, names[0]))
    n_prep = int(ts["step"][ts["stage"] == 3][-1])
    n_all = sum(int(timeseries(os.path.join(own, n))["step"][-1]) for n in names)
    with h5py.File(os.path.join(own, names[0], "results.h5"), "r") as f:
        n_part = int(f.attrs["n_particles"])
    print(f"wall time: per test {w_own:.1f} s, shared preparation {w_sh:.1f} s (preparation {wall(pdir):.1f} s); "
          f"steps: {n_all} per test, {n_all - n_prep} shared: {n_prep} steps x {n_part} particles = "
          f"{n_prep * n_part:.3g} particle-steps avoided ({100 * n_prep / n_all:.0f} %)")
    return summary()


if __name__ == "__main__":
    sys.exit(main())
