#!/usr/bin/python3
"""Chaos test of the batch layer (issue 28): a sweep of 8 tiny tests (tests/sweep/sweep_chaos.toml,
2 shared preparations) run to completion while faults are injected at random moments, then every
result compared with an uninterrupted run of the same sweep.

  1. The sweep expanded twice: ref/ and chaos/, shearing long enough for this machine's speed (see
     SHEAR_S). ref/ is run by job_scripts/run_local.sh without faults (the reference).
  2. chaos/ is run by the local runner (--mode local: run_local.sh, restarted whenever it ends,
     with -j 1 -n 2 and -j 2 -n 1 in turn) or by the real SLURM of tests/sweep/slurm_cluster.py
     (--mode slurm: submit_slurm.sh, submitted again whenever the array has left the queue with
     tests not complete; 1 rank a task, under mpirun). Three of its test folders are small tmpfs
     mounts (a full disk can be made there). DEM_PYTHON is a wrapper whose status query fails while
     a flag file exists.
  3. Meanwhile, with a seeded random generator (--seed), a fault every 0.25-0.8 s (chaos_faults.py:
     SIGKILL of a rank, of mpirun, of the task script; SIGTERM/SIGUSR1 to a runner or the SLURM time
     limit's signal; a requeue of a running task, twice; a second runner on the folder; a checkpoint
     truncated or overwritten; a full disk; a failing status query) until each kind has been
     injected its number of times.
  4. All the while (chaos_checks.Watch): once a test is complete (a preparation: stopped after
     isotropic with its sample.h5) its files' inodes and sha256 and its runs.csv rows are kept;
     any later change fails the test, as does a 'failed' status.
  5. The sweep ends complete (tools/sweep.py status), a last run_local.sh pass finds every test
     complete, and: every test's /timeseries datasets and timeseries.csv equal ref/'s bit for bit;
     no finished result was written again; every injected fault is accounted for in runs.csv or a
     log (chaos_account.py). The count of each fault injected and accounted for is printed.
--mode slurm exits 77 (ctest: skipped) only when slurm-wlm and munge cannot be installed.
Timeouts are safety nets against a hang only; no check depends on timing.

usage: test_chaos.py --repo REPO --dem BIN --work DIR [--mode local|slurm] [--seed N]
"""
import csv
import os
import random
import shutil
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import chaos_procs  # noqa: E402
from chaos_account import account, runner_logs  # noqa: E402
from chaos_checks import Watch, same_bits  # noqa: E402
from chaos_faults import Faults, mount_small, unmount_below, write_python_wrapper  # noqa: E402
from checks import FAILURES, PY, args, check, job_env, summary  # noqa: E402

SAFETY_S = 900  # a hang guard only
SMALL = ("CS-100-b0.5-seed1", "CS-100-b0.25-seed2", "CS-100-b1.0-seed2")  # test folders on their own small tmpfs
PLAN = {
    "local": {"kill_rank": 2, "kill_mpirun": 2, "kill_script": 2, "signal_runner": 2, "second_runner": 2,
              "corrupt_ckpt": 2, "full_disk": 1, "status_fail": 2},
    "slurm": {"kill_rank": 1, "kill_mpirun": 1, "kill_script": 1, "signal_runner": 1, "requeue": 1,
              "second_runner": 1, "corrupt_ckpt": 1, "full_disk": 1, "status_fail": 1},
}
# How long the tests shear: long enough that a test's shearing lasts SHEAR_S seconds on this
# machine (its speed measured first), so that the faults find running tests to hit on an idle
# machine as on a loaded one; at least the sweep file's 1.5 % (under SLURM 3 %: a task also waits
# for its node, its preparation and, requeued, its credential), at most 10 %. The reference is
# expanded with the same value. Shearing takes about STEPS_PER_PCT steps per percent of strain.
SHEAR_S = 2.0
STEPS_PER_PCT = 4400
EPS1_RANGE = {"local": (1.5, 10.0), "slurm": (3.0, 10.0)}
# tried first: they need a folder in a particular state (and, under SLURM, a running task)
FIRST = {"local": ("full_disk", "corrupt_ckpt"),
         "slurm": ("full_disk", "requeue", "signal_runner", "kill_script", "corrupt_ckpt")}


class Campaign:
    def __init__(self, a, work, env, mode, cluster=None):
        self.a, self.work, self.env, self.mode, self.cluster = a, work, env, mode, cluster
        self.sweep = os.path.join(work, "chaos")
        self.rng = random.Random(a.seed)
        self.procs = []  # (Popen, log path, role, record)
        self.n_logs = 0
        self.names = open(os.path.join(self.sweep, "tests.txt")).read().split()
        preps = dict(l.split() for l in open(os.path.join(self.sweep, "preparations.txt")))
        self.watch = Watch(self.sweep, self.names, preps)
        self.small = []
        for n in SMALL:
            if mount_small(os.path.join(self.sweep, n), 4096):
                self.small.append(os.path.join(self.sweep, n))
        wrapper, flag, flag_log = write_python_wrapper(work)
        self.env = dict(env, DEM_PYTHON=wrapper)
        self.faults = Faults(self.sweep, self.rng, mode, self.small, flag, flag_log,
                             lambda: runner_logs(self.work, self.sweep), cluster)
        self.plan = dict(PLAN[mode])
        if not self.small:
            print("no tmpfs can be mounted here: the full_disk fault is not injected")
            self.plan.pop("full_disk")
        self.done = {k: 0 for k in self.plan}
        self.unplaced = []
        self.next_squeue, self.in_queue = 0.0, True

    def start(self, argv, role, rec=None):
        self.n_logs += 1
        log = os.path.join(self.work, "logs", f"{self.n_logs:03d}_{role}.log")
        fh = open(log, "w")
        p = subprocess.Popen(argv, env=self.env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append((p, log, role, rec))
        if rec is not None:
            rec["log"] = log
        return p

    def reap(self):
        for item in list(self.procs):
            p, log, role, rec = item
            if p.poll() is not None:
                if rec is not None:
                    rec["exit"] = p.returncode
                self.procs.remove(item)
                print(f"[chaos] {role} ({os.path.basename(log)}) exited {p.returncode}", flush=True)

    def running(self, role):
        return any(r == role for _, _, r, _ in self.procs)

    def run_local(self, role, rec=None):
        """run_local.sh on the sweep: 1 test at a time on 2 ranks (mpirun) and 2 tests at a time on 1
        rank (no mpirun), in turn."""
        self.n_runners = getattr(self, "n_runners", 0) + 1
        jn = ["-j", "1", "-n", "2"] if self.n_runners % 2 else ["-j", "2", "-n", "1"]
        return self.start([os.path.join(self.a.repo, "job_scripts", "run_local.sh"), self.sweep] + jn, role, rec)

    # ---- SLURM
    def submit(self):
        r = self.cluster.run([os.path.join(self.a.repo, "job_scripts", "submit_slurm.sh"), self.sweep, "--ranks", "1",
                              "--time", "20:00", "--signal-lead", "60", "--dem", self.a.dem], env=self.env)
        job = r.stdout.strip().splitlines()[-1].split(";")[0] if r.returncode == 0 and r.stdout.strip() else ""
        if job.isdigit():
            self.faults.jobs.append(job)
            print(f"[chaos] submitted array job {job}", flush=True)
        else:
            print(f"[chaos] submit_slurm.sh: exit {r.returncode}: {r.stdout.strip()[-300:]}", flush=True)
        return job

    def queued(self):
        """Whether a task of the submitted arrays is still queued or running (squeue, once a second)."""
        if not self.faults.jobs:
            return False
        if time.time() >= self.next_squeue:
            r = self.cluster.run(["squeue", "-h", "-j", ",".join(self.faults.jobs), "-o", "%i"])
            self.in_queue = r.returncode != 0 or bool(r.stdout.strip())
            self.next_squeue = time.time() + 1.0
        return self.in_queue

    # ---- faults
    def remaining(self):
        return {k: n - self.done[k] for k, n in self.plan.items() if self.done[k] < n}

    def inject(self):
        """One fault on a target that exists now: the kinds needing a folder in a particular state
        first, then the others, most remaining first (ties in random order)."""
        left = self.remaining()
        rest = sorted(set(left) - set(FIRST[self.mode]), key=lambda k: (-left[k], self.rng.random()))
        order = [k for k in FIRST[self.mode] if k in left] + rest
        snap = chaos_procs.Snapshot(self.sweep)
        placed = sum(self.done.values())
        for k in order:
            if k == "second_runner":
                if self.mode == "local" and not self.running("runner"):
                    continue
                # under SLURM a second runner takes tests from the array: not before half the faults
                if self.mode == "slurm" and placed < sum(self.plan.values()) // 2:
                    continue
                rec = self.faults._record("second_runner", "another run_local.sh on the same sweep folder", [])
                self.run_local("second_runner", rec)
            elif k == "corrupt_ckpt":
                rec = self.faults.corrupt_ckpt(snap, set(self.watch.done))
            else:
                rec = getattr(self.faults, k)(snap)
            if rec is not None:
                if k != "status_fail":
                    self.done[k] += 1
                return True
        if os.environ.get("CHAOS_DEBUG"):
            print(f"[chaos] {time.time() - self.faults.t0:6.1f} s  no target for {order}: {len(snap.solvers())} solver(s)")
        return False

    def complete(self):
        return all(n in self.watch.done for n in self.names)

    def run(self):
        t0 = time.time()
        next_fault = t0 + self.rng.uniform(0.5, 1.5)
        restart_at = t0
        while time.time() - t0 < SAFETY_S:
            now = time.time()
            self.faults.tick()
            rec = getattr(self.faults, "flag_rec", None)
            if rec is not None and "landed" in rec and not rec.get("counted"):
                rec["counted"] = True
                if rec["landed"]:
                    self.done["status_fail"] += 1
            self.watch.poll()
            if self.watch.failed:
                check(False, f"no fault turns into a 'failed' status ({self.watch.failed})")
                return
            self.reap()
            if self.mode == "local":
                if not self.running("runner") and now >= restart_at and not self.complete():
                    self.run_local("runner")
                    restart_at = now + self.rng.uniform(0.1, 0.6)
                busy = self.running("runner")
            else:
                busy = self.queued()
                if not busy and not self.complete() and now >= restart_at:
                    self.submit()
                    self.next_squeue = 0.0
                    restart_at = now + 3.0
            if self.remaining() and now >= next_fault:
                next_fault = now + (self.rng.uniform(0.25, 0.8) if self.inject() else 0.1)
            elif "full_disk" in self.remaining():
                # a full disk needs its folder running with a checkpoint already: looked for at every tick
                if self.faults.full_disk(chaos_procs.Snapshot(self.sweep)) is not None:
                    self.done["full_disk"] += 1
            for rec in self.faults.missed():  # filled as its test was ending: no run wrote there again
                self.done["full_disk"] -= 1
            if self.complete() and not busy and not self.procs:
                if not self.faults.busy():
                    break
            if self.complete() and self.remaining() and not self.faults.busy():
                break
            time.sleep(0.05)
        self.unplaced = sorted(self.remaining())
        print(f"[chaos] campaign: {time.time() - t0:.1f} s", flush=True)


def main():
    a = args(("--mode", {"choices": ["local", "slurm"], "default": "local"}), ("--seed", {"type": int, "default": 28}))
    work = os.path.abspath(a.work)
    if os.path.exists(work):
        unmount_below(work)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(os.path.join(work, "logs"))
    env = job_env(a.dem)
    cluster = None
    if a.mode == "slurm":
        from slurm_cluster import Cluster, install_slurm
        if not install_slurm():
            print("SKIP: slurm-wlm and munge are not installed and cannot be installed here")
            return 77
        os.makedirs(os.path.join(work, "slurm"))
        cluster = Cluster(os.path.join(work, "slurm"), cred_expire=5)
        if not cluster.start():
            return summary()
        env = dict(cluster.env, **{k: v for k, v in env.items() if not k.startswith("SLURM_")})
    jobs = []
    try:
        body(a, work, env, cluster, jobs)
    finally:
        if cluster is not None:
            if FAILURES:
                cluster.dump_logs()
            for j in jobs:  # (after a failed campaign: no task outlives the test)
                cluster.run(["scancel", j])
            cluster.stop()
        unmount_below(work)
    return summary()


def shear_strain(a, work, env):
    """The shear.eps1_end_pct of the sweep (see SHEAR_S), from the speed of a short run (the
    rearrangement of a tests/regression/crash_tiny.toml sample, its timing.csv)."""
    d = os.path.join(work, "speed")
    subprocess.run([a.dem, os.path.join(a.repo, "tests", "regression", "crash_tiny.toml"), "--set", f"output.dir={d}",
                    "--stop-after", "rearrange", "--quiet", "--overwrite"], env=env, capture_output=True)
    try:
        row = list(csv.DictReader(open(os.path.join(d, "timing.csv"))))[0]
        sps = float(row["steps"]) / max(float(row["wall_s"]), 1e-3)
    except (OSError, IndexError, KeyError, ValueError):
        sps = 0.0
    lo, hi = EPS1_RANGE[a.mode]
    eps1 = round(min(hi, max(lo, SHEAR_S * sps / STEPS_PER_PCT)), 1)
    print(f"this machine: {sps:.0f} steps/s on the tiny sample: the tests shear to {eps1} %")
    return eps1


def body(a, work, env, cluster, jobs):
    spec = os.path.join(a.repo, "tests", "sweep", "sweep_chaos.toml")
    sweep_py = os.path.join(a.repo, "tools", "sweep.py")
    run_local = os.path.join(a.repo, "job_scripts", "run_local.sh")
    ref, chaos = os.path.join(work, "ref"), os.path.join(work, "chaos")
    eps1 = shear_strain(a, work, env)
    for d in (ref, chaos):
        r = subprocess.run([PY, sweep_py, "expand", spec, d, "--dem", a.dem, "--set", f"shear.eps1_end_pct={eps1}"],
                           env=env, capture_output=True, text=True)
        if not check(r.returncode == 0, f"expand {os.path.basename(d)}/ ({r.stdout.strip().splitlines()[-1:]})"):
            return
    t = time.time()
    r = subprocess.run([run_local, ref, "-j", "2", "-n", "1"], env=env, capture_output=True, text=True)
    if not check(r.returncode == 0, f"the reference: run_local.sh ref/ without faults, exit {r.returncode} "
                 f"({time.time() - t:.1f} s)"):
        print(r.stdout[-2000:], r.stderr[-2000:])
        return

    c = Campaign(a, work, env, a.mode, cluster)
    c.faults.jobs = jobs
    if a.mode == "slurm":
        c.submit()
    c.run()
    check(not c.unplaced, "every planned fault was injected before the sweep finished" +
          (f" (not placed: {c.unplaced})" if c.unplaced else ""))
    for p, _, _, _ in c.procs:  # (only after a failed campaign)
        p.kill()
    if FAILURES:
        return
    c.env.pop("DEM_PYTHON")
    r = subprocess.run([PY, sweep_py, "status", chaos], env=c.env, capture_output=True, text=True)
    last = (r.stdout.strip().splitlines() or [""])[-1]
    check(f"{len(c.names)} complete (of {len(c.names)})" in last, f"the sweep reports every test complete ({last})")
    r = subprocess.run([run_local, chaos, "-j", "2", "-n", "1"], env=c.env, capture_output=True, text=True)
    check(r.returncode == 0 and r.stdout.count("complete, skipped") == len(c.names),
          f"a last run_local.sh pass finds all {len(c.names)} tests complete (exit {r.returncode})")

    for d in c.small:  # (their tmpfs goes when the test ends: a copy to look at afterwards)
        shutil.copytree(d, os.path.join(work, "small_copies", os.path.basename(d)), dirs_exist_ok=True)
    for n in c.names:
        diff = same_bits(os.path.join(ref, n), os.path.join(chaos, n))
        check(not diff, f"{n}: every /timeseries dataset and timeseries.csv equal the uninterrupted run's bit for bit"
              + (f" ({diff})" if diff else ""))
    bad = c.watch.final()
    check(not bad, f"no finished result was written again ({len(c.watch.done)} folders watched from their end)"
          + (f": {bad}" if bad else ""))

    logs = runner_logs(work, chaos)
    counted = [r for r in c.faults.records if r.get("landed", True)]
    missed = [r for r in c.faults.records if r["kind"] == "full_disk" and not r.get("landed", True)]
    tally = {}
    for rec in counted:
        ok, why = account(rec, logs, c.faults.corrupted)
        tally.setdefault(rec["kind"], [0, 0])
        tally[rec["kind"]][0] += 1
        tally[rec["kind"]][1] += ok
        check(ok, f"accounted for: {rec['kind']}: {rec['what']} -> {why}")
    unlanded = len(c.faults.records) - len(counted)
    print("\nfaults injected / accounted for (and survived: every result above is bit-identical):")
    for k in c.plan:
        n, ok = tally.get(k, [0, 0])
        print(f"  {k:<14} {n:>3} injected, {ok:>3} accounted for")
    if unlanded - len(missed):
        print(f"  ({unlanded - len(missed)} status_fail window(s) in which no status query was made: not counted)")
    if missed:
        print(f"  ({len(missed)} full disk(s) made as their test was finishing, never written again: not counted)")
    check(all(tally.get(k, [0])[0] >= n for k, n in c.plan.items()), "each kind injected its planned number of times")


if __name__ == "__main__":
    sys.exit(main())
