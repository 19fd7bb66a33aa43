"""What the sweep tests share: their arguments and work folder, the environment of the job scripts, a
check that records its failure, and the readers of a test folder (results.h5 status and time series,
runs.csv: tools/demtools/readers.py)."""
import argparse
import os
import shutil
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
from demtools.readers import differing, folder_status, read_runs as runs, text_attr, timeseries  # noqa: E402

__all__ = ["CALLER_VARS", "FAILURES", "PY", "args", "check", "differing", "fresh_dir", "job_env", "runs", "status",
           "summary", "text_attr", "timeseries"]

FAILURES = []
PY = "/usr/bin/python3"
# what the job scripts take from the caller's environment; a test sets what it needs of them itself
CALLER_VARS = ("SLURM_JOB_ID", "PBS_JOBID", "DEM_RANKS", "DEM_LAUNCH", "DEM_EXTRA_ARGS", "DEM_PYTHON")


def args(*options, dem=True):
    """The parsed arguments of a sweep test: --repo, --dem (unless dem=False), --work and `options`
    ((flag, argparse keywords) pairs), and the paths the tests use:
    sweep_py (tools/sweep.py), run_one and run_local (job_scripts/), spec (tests/sweep/sweep_tiny.toml)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--repo", required=True)
    if dem:
        ap.add_argument("--dem", required=True)
    ap.add_argument("--work", required=True)
    for flag, kw in options:
        ap.add_argument(flag, **kw)
    a = ap.parse_args()
    a.sweep_py = os.path.join(a.repo, "tools", "sweep.py")
    a.run_one = os.path.join(a.repo, "job_scripts", "run_one.sh")
    a.run_local = os.path.join(a.repo, "job_scripts", "run_local.sh")
    a.spec = os.path.join(a.repo, "tests", "sweep", "sweep_tiny.toml")
    return a


def fresh_dir(d):
    """d made an empty folder."""
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d


def job_env(dem):
    """The environment to run the job scripts in: DEM_BIN = dem, MPI allowed as root and
    oversubscribed, and none of CALLER_VARS."""
    env = dict(os.environ, DEM_BIN=dem, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    for k in CALLER_VARS:
        env.pop(k, None)
    return env


def check(cond, msg):
    """Prints ok/FAIL with `msg`; a failure is kept in FAILURES. Returns cond."""
    print(("ok:   " if cond else "FAIL: ") + msg, flush=True)
    if not cond:
        FAILURES.append(msg)
    return cond


def summary():
    """The closing line and the exit code: 0 only when every check passed."""
    print(f"\n{len(FAILURES)} check(s) failed" if FAILURES else "\nall checks passed")
    return 1 if FAILURES else 0


def status(d):
    """The status of the test folder d (readers.folder_status): 'none' without results.h5,
    'unreadable (being written)' when HDF5 cannot open it (a run is writing it)."""
    return folder_status(d, unreadable="unreadable (being written)")
