#!/usr/bin/python3
"""Crash safety (issue 9 item 3): kill -9 of ONE rank in the middle of a 2-rank run, restart from
the last checkpoint, and the result is bit-identical to an uninterrupted run at the same rank
count; the files the killed run left are never half-written as if complete.

  crash_restart.py --exe build/bin/dem_triaxial --mpiexec mpiexec --config crash_tiny.toml --work DIR

1. ref:   the uninterrupted run at np 2 (exit 0, status complete).
2. crash: the same run at np 2; as soon as its 5th checkpoint file exists (written to
          ckpt_*.h5.tmp, then renamed; step 5000, in the isotropic compression), rank 1 gets
          SIGKILL; the job must die (non-zero exit).
3. the folder it left: results.h5 opens and says 'running' (not complete), timeseries.csv has
   whole rows only, every snapshot and checkpoint under its final name opens (checkpoints: with
   its checksum verified by the restart below); temporaries are only ever *.tmp.
4. restart: --restart auto at np 2 to the end (exit 0, status complete).
5. compare: every time-series column (and the force PDFs), every snapshot (particles and
   contacts) and the final checkpoint's state of 4 against 1, bit for bit.
"""
import argparse
import csv
import glob
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
from demtools.readers import checkpoints as final_checkpoints  # noqa: E402
from demtools.readers import read_status, snapshot_names, timeseries  # noqa: E402


def log(*a):
    print("[crash_restart]", *a, flush=True)


def fail(msg):
    print(f"[crash_restart] FAIL: {msg}", flush=True)
    sys.exit(1)


def rank_pids(parent):
    """dem_triaxial processes started by mpiexec (its children), by MPI rank."""
    out = {}
    for p in os.listdir("/proc"):
        if not p.isdigit():
            continue
        try:
            with open(f"/proc/{p}/stat") as f:
                st = f.read()
            ppid = int(st[st.rindex(")") + 2:].split()[1])
            if ppid != parent or "dem_triaxial" not in st[:st.rindex(")")]:
                continue
            with open(f"/proc/{p}/environ", "rb") as f:
                env = dict(kv.split(b"=", 1) for kv in f.read().split(b"\0") if b"=" in kv)
            out[int(env.get(b"OMPI_COMM_WORLD_RANK", b"-1"))] = int(p)
        except (OSError, ValueError):
            continue
    return out


def same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind == "f":
        return a.tobytes() == b.tobytes()
    return np.array_equal(a, b)


def compare(ref, got):
    diffs = []
    ta, tb = timeseries(ref), timeseries(got)
    if sorted(ta) != sorted(tb):
        diffs.append("time-series columns differ")
    for k in ta:
        if k in tb and not same(ta[k], tb[k]):
            diffs.append(f"time series '{k}' differs")
    n = len(ta["step"])
    sa, sb = snapshot_names(ref), snapshot_names(got)
    if sa != sb:
        diffs.append(f"snapshots differ: {sa} vs {sb}")
    for s in sa:
        if s not in sb:
            continue
        with h5py.File(os.path.join(ref, "snapshots", s), "r") as fa, \
                h5py.File(os.path.join(got, "snapshots", s), "r") as fb:
            def walk(g, prefix=""):
                for k, v in g.items():
                    if isinstance(v, h5py.Dataset):
                        yield prefix + k
                    else:
                        yield from walk(v, prefix + k + "/")
            for k in walk(fa):
                if not same(fa[k][...], fb[k][...]):
                    diffs.append(f"snapshot {s}: '{k}' differs")
    ca, cb = final_checkpoints(ref)[-1], final_checkpoints(got)[-1]
    if os.path.basename(ca) != os.path.basename(cb):
        diffs.append(f"last checkpoints {os.path.basename(ca)} vs {os.path.basename(cb)}")
    else:
        with h5py.File(ca, "r") as fa, h5py.File(cb, "r") as fb:
            ia, ib = np.argsort(fa["particles/id"][...]), np.argsort(fb["particles/id"][...])
            if not same(fa["particles/state"][...][ia], fb["particles/state"][...][ib]):
                diffs.append(f"{os.path.basename(ca)}: particle state differs")
            if not same(fa["walls"][...], fb["walls"][...]):
                diffs.append(f"{os.path.basename(ca)}: walls differ")
    return n, diffs


def check_left_files(d):
    """Nothing under a final name may be half-written."""
    problems = []
    s = read_status(d)  # results.h5 must open
    if s.startswith("complete"):
        problems.append("results.h5 of the killed run says 'complete'")
    cols = {k: len(v) for k, v in timeseries(d).items() if k not in ("pdf_fn", "pdf_ft")}
    if len(set(cols.values())) > 1:
        problems.append(f"results.h5 time-series columns of different lengths: {set(cols.values())}")
    csvp = os.path.join(d, "timeseries.csv")
    if os.path.exists(csvp):
        with open(csvp, newline="") as f:
            rows = list(csv.reader(f))
        width = len(rows[0])
        bad = [k for k, r in enumerate(rows) if len(r) != width]
        if bad:
            problems.append(f"timeseries.csv rows {bad[:5]} are not whole")
        with open(csvp, "rb") as f:
            if not f.read().endswith(b"\n"):
                problems.append("timeseries.csv does not end with a whole line")
    for p in glob.glob(os.path.join(d, "snapshots", "*.h5")):
        try:
            with h5py.File(p, "r") as f:
                f["particles/id"][...]
        except Exception as e:  # noqa: BLE001
            problems.append(f"snapshot {p} is unreadable: {e}")
    for p in final_checkpoints(d):
        try:
            with h5py.File(p, "r") as f:
                if f.attrs["format"] not in (b"dem-triaxial-checkpoint", "dem-triaxial-checkpoint"):
                    problems.append(f"{p}: not a checkpoint")
                f["particles/state"][...]
        except Exception as e:  # noqa: BLE001
            problems.append(f"checkpoint {p} is unreadable: {e}")
    tmps = [os.path.relpath(p, d) for p in glob.glob(os.path.join(d, "**", "*"), recursive=True) if p.endswith(".tmp")]
    log(f"killed run left: status '{s}', {len(final_checkpoints(d))} checkpoint(s), temporaries {tmps}")
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--exe", required=True)
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--config", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--kill-after", type=int, default=5,
                    help="kill once this many checkpoints exist (5: in the isotropic stage of crash_tiny.toml)")
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    ref, crash = os.path.join(a.work, "ref"), os.path.join(a.work, "crash")
    mpi = [a.mpiexec, "-n", "2", "--oversubscribe", a.exe, a.config, "--quiet"]

    t0 = time.time()
    p = subprocess.run(mpi + ["--set", f"output.dir={ref}"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if p.returncode != 0 or not read_status(ref).startswith("complete"):
        fail(f"reference run: exit {p.returncode}\n{p.stdout[-3000:]}")
    log(f"reference run at np 2: complete, {len(final_checkpoints(ref))} checkpoints ({time.time() - t0:.1f} s)")

    # the run to kill
    job = subprocess.Popen(mpi + ["--set", f"output.dir={crash}"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
    while len(final_checkpoints(crash)) < a.kill_after and job.poll() is None:
        time.sleep(0.02)
    if job.poll() is not None:
        fail(f"the run ended (exit {job.returncode}) before its checkpoint {a.kill_after}\n{job.stdout.read()[-3000:]}")
    pids = rank_pids(job.pid)
    if 1 not in pids:
        job.kill()
        fail(f"cannot find rank 1 among the children of mpiexec: {pids}")
    last = os.path.basename(final_checkpoints(crash)[-1])
    os.kill(pids[1], signal.SIGKILL)
    log(f"checkpoint {last} exists: SIGKILL to rank 1 (pid {pids[1]})")
    out, _ = job.communicate()
    if job.returncode == 0:
        fail("the job survived the kill of rank 1 with exit code 0")
    log(f"the job died: mpiexec exit code {job.returncode}")
    left = check_left_files(crash)
    if left:
        fail("; ".join(left))
    newest = os.path.basename(final_checkpoints(crash)[-1])

    # restart from the newest checkpoint at the same rank count
    p = subprocess.run(mpi + ["--restart", "auto", "--set", f"output.dir={crash}"], stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT, text=True)
    if p.returncode != 0 or not read_status(crash).startswith("complete"):
        fail(f"restart: exit {p.returncode}\n{p.stdout[-3000:]}")
    log(f"restart from {newest} at np 2: complete")
    n, diffs = compare(ref, crash)
    if diffs:
        fail("the restarted run differs from the uninterrupted one: " + "; ".join(diffs[:20]))
    log(f"bit-identical to the uninterrupted run: {n} time-series rows, snapshots, final checkpoint")
    log("PASS")


if __name__ == "__main__":
    main()
