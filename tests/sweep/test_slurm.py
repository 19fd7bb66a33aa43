#!/usr/bin/python3
"""SLURM test (issue 6): the project's array-job scripts on a real single-node SLURM.

  1. Installs Debian's slurm-wlm and munge with apt-get when missing; exits 77 (ctest SKIP) only
     when that is impossible.
  2. Starts a private munged (own key and socket) and a one-node cluster on this host (slurm.conf
     in the work folder: this hostname, 2 CPUs, free ports, no cgroups): slurmctld and slurmd in
     the foreground as children of this script.
  3. Expands tests/sweep/sweep_tiny.toml (two tiny tests) and submits it with
     job_scripts/submit_slurm.sh: one array job, one task per test, 1 rank each (mpirun).
  4. While task 1 shears, sends it the signal SLURM sends before a time limit
     (scancel --signal=USR1 --batch, as --signal=B:USR1@LEAD does): the task must checkpoint
     (exit 3), requeue itself (scontrol requeue) and, run again by SLURM, resume and finish.
  5. Waits for the array to leave the queue; checks both tests complete with their time series,
     runs.csv (task 0: one run; task 1: exit 3 then a resumed run with exit 0, both with the
     array job's id), the task logs, and that a second submit_slurm.sh finds nothing to do.
  6. Shuts the daemons down (also on failure).
Timeouts exist only as safety nets against hung daemons; no check depends on timing.

usage: test_slurm.py --repo REPO --dem BIN --work DIR
"""
import os
import sys
import time


sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import FAILURES, args, check, fresh_dir, runs, status, summary, timeseries  # noqa: E402
from slurm_cluster import Cluster, install_slurm  # noqa: E402

SKIP = 77
SAFETY_S = 900


def wait_for(pred, what, timeout=SAFETY_S):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.5)
    print(f"safety timeout waiting for {what}")
    return False


def main():
    a = args()
    if not install_slurm():
        print("SKIP: slurm-wlm and munge are not installed and cannot be installed here")
        return SKIP
    work = fresh_dir(os.path.abspath(a.work))
    cl = Cluster(work)
    try:
        if not cl.start():
            return 1
        body(a, cl, work)
    finally:
        if FAILURES:
            cl.dump_logs()
        cl.stop()
    return summary()


def body(a, cl, work):
    sweep = os.path.join(work, "sweep")
    env = dict(cl.env, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    r = cl.run(["/usr/bin/python3", os.path.join(a.repo, "tools", "sweep.py"), "expand",
                os.path.join(a.repo, "tests", "sweep", "sweep_tiny.toml"), sweep, "--dem", a.dem], env=env)
    if not check(r.returncode == 0, f"expand the tiny sweep ({r.stdout.strip()})"):
        return
    names = open(os.path.join(sweep, "tests.txt")).read().split()
    submit = os.path.join(a.repo, "job_scripts", "submit_slurm.sh")
    r = cl.run([submit, sweep, "--ranks", "1", "--time", "20:00", "--signal-lead", "60", "--dem", a.dem], env=env)
    print(r.stdout)
    job = r.stdout.strip().splitlines()[-1].split(";")[0] if r.returncode == 0 and r.stdout.strip() else ""
    if not check(r.returncode == 0 and job.isdigit(), f"submit_slurm.sh submitted an array job (id '{job}')"):
        return
    d0, d1 = (os.path.join(sweep, n) for n in names)

    # the pre-time-limit signal to task 1 while it shears
    def shearing():
        p = os.path.join(d1, "run.log")
        return os.path.exists(p) and "[shear] step" in open(p, errors="replace").read()
    signalled = False
    if check(wait_for(lambda: shearing() or status(d1) == "complete", "task 1 to shear"), "task 1 started"):
        if status(d1) == "complete":
            check(False, "task 1 finished before it could be signalled (make sweep_tiny longer)")
        else:
            r = cl.run(["scancel", "--signal=USR1", "--batch", f"{job}_1"])
            signalled = check(r.returncode == 0, f"scancel --signal=USR1 --batch {job}_1 ({r.stdout.strip()})")

    def queue_empty():
        r = cl.run(["squeue", "-h", "-j", job, "-o", "%i %T"])
        return r.returncode == 0 and r.stdout.strip() == ""
    check(wait_for(queue_empty, "the array job to leave the queue"), "the array job left the queue")
    r = cl.run(["sacct", "-n", "-j", job], env=env)  # (no accounting: informational only)
    for k, (n, d) in enumerate(zip(names, (d0, d1))):
        st = status(d)
        check(st == "complete", f"task {k} ({n}): status '{st}'")
        if os.path.exists(os.path.join(d, "results.h5")):
            ts = timeseries(d)
            stage, eps1 = ts["stage"], ts["eps1"]
            n_sh = int((stage == 4).sum())
            check(n_sh > 5 and eps1[-1] >= 0.0099, f"task {k}: time series with {n_sh} shearing rows to eps1 = "
                  f"{100 * eps1[-1]:.3f} %")
        check(os.path.exists(os.path.join(d, "timeseries.csv")), f"task {k}: timeseries.csv written")
    r0, r1 = runs(d0), runs(d1)
    check(len(r0) == 1 and r0[0]["exit_code"] == "0" and r0[0]["job_id"] == f"{job}_0",
          f"task 0: one run, exit 0, job id {job}_0 ({[(x['exit_code'], x['job_id']) for x in r0]})")
    if signalled:
        codes = [x["exit_code"] for x in r1]
        check(codes == ["3", "0"], f"task 1: checkpointed on the signal (exit 3), requeued, finished (exit 0): {codes}")
        check(len(r1) == 2 and r1[1]["action"].startswith("resume ckpt_") and all(x["job_id"] == f"{job}_1" for x in r1),
              f"task 1: the requeued run resumed from the checkpoint ({[x['action'] for x in r1]})")
        outs = [f for f in os.listdir(os.path.join(sweep, "slurm")) if f.startswith(f"{job}_1")]
        text = "".join(open(os.path.join(sweep, "slurm", f)).read() for f in outs)
        check("requeueing job" in text and "restart 1" in text,
              f"task 1's SLURM output shows the requeue and the second start (SLURM_RESTART_COUNT = 1): {outs}")
    r = cl.run([submit, sweep, "--ranks", "1", "--dem", a.dem], env=env)
    check(r.returncode == 0 and "every test" in r.stdout and "complete" in r.stdout,
          f"submitting again finds nothing to do ({r.stdout.strip()})")


if __name__ == "__main__":
    sys.exit(main())
