#!/usr/bin/python3
"""Bad input to the batch layer (issue 28): each case must end with a non-zero exit and one clear
message on stderr naming what is wrong, start nothing and write nothing (the folders involved are
compared file by file, sha256, before and after).

  1. A runner pointed at a folder that is not a sweep: job_scripts/run_local.sh, run_one.sh,
     submit_slurm.sh and tools/sweep.py status on an empty folder, on a test folder of a sweep
     and on a folder that does not exist.
  2. A sweep file whose axes give two tests one name: tools/sweep.py expand refuses it, naming the
     name and both tests' axis values, into a new folder (not created) and, with --force, into an
     existing sweep folder (unchanged).
  3. --only naming a test that does not exist (a name, an index past the end) and --redo naming
     one: run_local.sh refuses before starting anything.

usage: test_bad_input.py --repo REPO --work DIR
"""
import hashlib
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import CALLER_VARS, PY, args, check, fresh_dir, summary  # noqa: E402



def digest(root):
    """{relative path: sha256 | 'dir'} of everything below root ({} when it does not exist)."""
    out = {}
    for d, dirs, files in os.walk(root):
        for n in dirs:
            out[os.path.relpath(os.path.join(d, n), root)] = "dir"
        for n in files:
            p = os.path.join(d, n)
            out[os.path.relpath(p, root)] = hashlib.sha256(open(p, "rb").read()).hexdigest()
    return out


def case(what, cmd, env, watch, expect, exists=True):
    """Runs cmd; it must exit non-zero with a message holding every string of `expect`, print no
    progress, and leave `watch` as it was (or not create it)."""
    before = digest(watch)
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    msg = r.stderr.strip()
    after = digest(watch)
    problems = []
    if r.returncode == 0:
        problems.append("exit 0")
    missing = [s for s in expect if s not in msg]
    if missing:
        problems.append(f"message lacks {missing}")
    if "[run_one]" in r.stdout or "[run_local]" in r.stdout or "sbatch" in r.stdout:
        problems.append(f"something started: {r.stdout.strip()[:200]}")
    if not exists and os.path.exists(watch):
        problems.append(f"created {watch}")
    elif after != before:
        problems.append(f"changed: {sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))[:6]}")
    check(not problems, f"{what}: exit {r.returncode}: {msg.splitlines()[:2]}" + (f" -> {problems}" if problems else ""))


def main():
    a = args(dem=False)
    fresh_dir(a.work)
    env = dict(os.environ)
    for k in CALLER_VARS:
        env.pop(k, None)
    env["DEM_BIN"] = "/bin/false"  # nothing may be started: a solver run would fail loudly
    js = os.path.join(a.repo, "job_scripts")
    sweep_py, spec = a.sweep_py, a.spec
    sweep = os.path.join(a.work, "sweep")
    r = subprocess.run([PY, sweep_py, "expand", spec, sweep, "--no-validate"], env=env, capture_output=True, text=True)
    if not check(r.returncode == 0, f"expand the tiny sweep (no validation) ({r.stderr.strip()[-200:]})"):
        return summary()
    names = open(os.path.join(sweep, "tests.txt")).read().split()
    empty = os.path.join(a.work, "empty")
    os.makedirs(empty)
    test_dir = os.path.join(sweep, names[0])
    nowhere = os.path.join(a.work, "nowhere")

    # 1. not a sweep
    for label, folder, exists in (("an empty folder", empty, True), ("a test folder", test_dir, True),
                                  ("a folder that does not exist", nowhere, False)):
        watch = folder if exists else nowhere
        case(f"run_local.sh on {label}", [os.path.join(js, "run_local.sh"), folder], env, watch,
             ["not an expanded sweep" if exists else "not an expanded sweep", "nothing started"], exists)
        case(f"run_one.sh on {label}", [os.path.join(js, "run_one.sh"), folder, "0"], env, watch,
             ["not an expanded sweep" if exists else "no sweep folder"], exists)
        case(f"submit_slurm.sh on {label}", [os.path.join(js, "submit_slurm.sh"), folder, "--dry-run"], env, watch,
             ["not an expanded sweep" if exists else "no sweep folder", "nothing submitted"], exists)
        case(f"tools/sweep.py status on {label}", [PY, sweep_py, "status", folder], env, watch, ["no tests.txt"], exists)
    r = subprocess.run([os.path.join(js, "run_one.sh"), test_dir, "0"], env=env, capture_output=True, text=True)
    check(f"job_scripts/run_one.sh {sweep} {names[0]}" in r.stderr, "run_one.sh on a test folder names the command "
          "that runs it")

    # 2. two tests, one name
    dup = os.path.join(a.work, "dup.toml")
    open(dup, "w").write('[sweep]\nname_template = "{paper}"\n[axes]\n"shear.b" = [0.4]\n"sample.seed" = [1, 2]\n')
    for label, out, exists, more in (("a new folder", os.path.join(a.work, "dup_out"), False, []),
                                     ("an existing sweep, --force", sweep, True, ["--force"])):
        case(f"expand: two tests one name, into {label}", [PY, sweep_py, "expand", dup, out, "--no-validate"] + more,
             env, out, ["CS-100-b0.4", "sample.seed = 1", "sample.seed = 2", "duplicate names", "nothing written"], exists)

    # 3. --only / --redo naming a test that does not exist
    rl = os.path.join(js, "run_local.sh")
    case("run_local.sh --only with an unknown name", [rl, sweep, "--only", f"{names[0]},CS-999-b0.0"], env, sweep,
         ["no test 'CS-999-b0.0'", "nothing started"])
    case("run_local.sh --only with an index past the end", [rl, sweep, "--only", "0,7"], env, sweep,
         ["index 7 is past the last test", "nothing started"])
    case("run_local.sh --redo with an unknown name", [rl, sweep, "--redo", "CS-999-b0.0"], env, sweep,
         ["--redo: no test 'CS-999-b0.0'", "nothing started"])
    case("run_local.sh -j 0", [rl, sweep, "-j", "0"], env, sweep, ["whole number"])
    case("run_one.sh --redo by index", [os.path.join(js, "run_one.sh"), sweep, "0", "--redo"], env, sweep,
         ["--redo", "name it"])
    return summary()


if __name__ == "__main__":
    sys.exit(main())
