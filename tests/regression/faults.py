#!/usr/bin/python3
"""Numerical fault detectors of dem_triaxial (issue 9 item 2): each fault is injected into a tiny
real run (sample.scale 0.15, pure sand, ~150 particles) and must end the run with exit code 4,
a diagnosis on rank 0 naming the particle / contact / wall, the step and the values, results.h5
status 'failed: numerical fault ...', and the checkpoints written before the fault kept and good
(no checkpoint of the bad state: the newest one restarts and runs on). The diagnosis must be the
same at np 1 and np 2.

  faults.py --exe build/bin/dem_triaxial --mpiexec mpiexec --work DIR

Injection: `--inject-fault KIND@STEP` (a test hook of the driver) damages the state before that
step; the detectors run every faults.check_every = 100 steps, so STEP = 300 is a check step.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
from demtools.readers import checkpoints, read_status, text_attr  # noqa: E402

EXIT_FAULT = 4
BASE = ["--set", "sample.scale=0.15", "--set", "checkpoint.interval_steps=100", "--set", "checkpoint.keep=1000",
        "--set", "checkpoint.interval_minutes=0", "--set", "output.progress_seconds=0", "--quiet"]
N_PARTICLES = None  # set from the first run


class Ctx:
    def __init__(self, a):
        self.exe, self.mpiexec, self.work = a.exe, a.mpiexec, a.work
        shutil.rmtree(self.work, ignore_errors=True)
        os.makedirs(self.work)
        self.failures = []
        self.rows = []

    def run(self, np_, args):
        base = [self.exe] if np_ == 1 else [self.mpiexec, "-n", str(np_), "--oversubscribe", self.exe]
        p = subprocess.run(base + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        return p.returncode, p.stdout, p.stderr


def diagnosis(err):
    """The error block printed on rank 0: the 'error:' line and its indented continuation lines
    (not mpiexec's own report that follows)."""
    out = []
    for l in err.splitlines():
        if l.startswith("error:") or (out and l.startswith("  ")):
            out.append(l)
        elif out:
            break
    return "\n".join(out)


def ckpt_step(p):
    return int(re.search(r"ckpt_(\d+)\.h5$", p).group(1))


def case(ctx, name, extra, expect, fault_step=None, np_list=(1, 2), resume=True, resume_args=()):
    """Run one injected fault at each rank count; check exit code, message, status, checkpoints."""
    msgs = {}
    problems = []
    for np_ in np_list:
        d = os.path.join(ctx.work, f"{name}_np{np_}")
        rc, out, err = ctx.run(np_, BASE + ["--set", f"output.dir={d}"] + extra)
        msg = diagnosis(err)
        msgs[np_] = msg.replace(f"{name}_np{np_}", f"{name}_npN")
        print(f"[{name} np {np_}] exit {rc}:\n{msg}", flush=True)
        if rc != EXIT_FAULT:
            problems.append(f"np {np_}: exit code {rc}, expected {EXIT_FAULT}\n{out[-2000:]}\n{err[-2000:]}")
            continue
        for s in expect:
            if not re.search(s, msg):
                problems.append(f"np {np_}: message lacks /{s}/")
        if "numerical fault at step" not in msg:
            problems.append(f"np {np_}: message lacks 'numerical fault at step'")
        status = read_status(d)
        if not status.startswith("failed: numerical fault"):
            problems.append(f"np {np_}: results.h5 status is '{status[:80]}'")
        m = re.search(r"numerical fault at step (\d+)", msg)
        at = int(m.group(1)) if m else None
        if fault_step is not None and at != fault_step:
            problems.append(f"np {np_}: fault reported at step {at}, expected {fault_step}")
        cks = checkpoints(d)
        if not cks:
            problems.append(f"np {np_}: no checkpoint kept")
            continue
        newest = cks[-1]
        if at is not None and ckpt_step(newest) > at:
            problems.append(f"np {np_}: checkpoint {os.path.basename(newest)} written after the fault at step {at}")
        if newest not in msg:
            problems.append(f"np {np_}: the message does not name the last good checkpoint {newest}")
        # the kept checkpoint is good: finite, inside its walls, and the run continues from it
        with h5py.File(newest, "r") as f:
            st = f["particles/state"][...]
            walls = f["walls"][...]
        x = st[:, 3:6]
        if not np.all(np.isfinite(st)) or not np.all(np.isfinite(walls)):
            problems.append(f"np {np_}: {newest} holds a non-finite state")
        elif not (np.all(x >= walls[[0, 2, 4]]) and np.all(x <= walls[[1, 3, 5]])):
            problems.append(f"np {np_}: {newest} holds particles outside its walls")
        if np_ == np_list[-1] and resume:
            # without the injection the run goes on from the kept checkpoint
            go = os.path.join(ctx.work, f"{name}_resume")
            os.makedirs(os.path.join(go, "checkpoints"))
            shutil.copy(newest, os.path.join(go, "checkpoints"))
            s = ckpt_step(newest)
            rc2, out2, err2 = ctx.run(np_, ["--restart", "auto", "--set", f"output.dir={go}", "--quiet",
                                            "--halt-after-steps", str(s + 5)] + list(resume_args))
            if rc2 != 3:
                problems.append(f"resume from the kept checkpoint {newest}: exit {rc2} (expected 3 = halted)\n"
                                f"{err2[-2000:]}")
            else:
                print(f"    resumed from {os.path.basename(newest)} and ran 5 steps: ok", flush=True)
    if len(set(msgs.values())) > 1:
        problems.append("the diagnosis differs between np " + " and np ".join(str(n) for n in np_list) + ":\n" +
                        "\n".join(msgs.values()))
    status = "ok" if not problems else "FAIL: " + "; ".join(problems)
    print(f"    -> {status}", flush=True)
    ctx.rows.append((name, " ".join(extra), msgs.get(np_list[-1], ""), status))
    if problems:
        ctx.failures.append(name)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--exe", required=True)
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--work", required=True)
    ap.add_argument("--shear-config", required=True,
                    help="a tiny config that reaches the shearing by step 12000 (tests/regression/crash_tiny.toml)")
    ap.add_argument("--only", help="run only this case")
    a = ap.parse_args()
    ctx = Ctx(a)
    # the particle the hook damages: id N/2
    probe = os.path.join(ctx.work, "probe")
    rc, out, err = ctx.run(1, BASE + ["--set", f"output.dir={probe}", "--halt-after-steps", "1"])
    if rc != 3:
        sys.exit(f"setup: probe run exited {rc}\n{err}")
    with h5py.File(checkpoints(probe)[-1], "r") as f:
        n = len(f["particles/id"])
    pid = n // 2
    print(f"sample: {n} particles; the hook damages particle {pid}", flush=True)

    cases = [
        ("nan_velocity", ["--inject-fault", "nan_velocity@300"],
         [rf"particle {pid} has a non-finite velocity v = \(nan, 0, 0\) m/s", r"1 particle\(s\) with a non-finite"],
         300),
        ("kinetic_energy", ["--inject-fault", "kick@300"],
         [r"kinetic energy [0-9.e+-]+ J is [0-9.e+-]+ x its running reference", rf"the largest is particle {pid} ",
          r"v = \(1000, 0, 0\) m/s", "faults.ke_growth = 100"], 300),
        ("wall_through", ["--inject-fault", "wall_through@300"],
         [r"particle\(s\) outside the walls", r"is beyond wall x\+ \(at [0-9.e+-]+ m\) by [0-9.e+-]+ m"], 300),
        ("nan_wall", ["--inject-fault", "nan_wall@300"], [r"wall z\+ has position nan m"], 300),
        # NaN between two checks: held by the kernels (exact sums meet it on one rank) and diagnosed
        # collectively at the end of the step, or stopped before the next neighbour rebuild
        ("nan_between_checks", ["--inject-fault", "nan_velocity@250"],
         [r"particle\(s\) with a non-finite \(NaN/Inf\) state; first: particle \d+ has a non-finite"], None),
        ("overlap", ["--set", "faults.max_overlap_frac=0.001", "--set", "checkpoint.interval_steps=50"],
         [r"contact\(s\) overlapping more than faults.max_overlap_frac",
          r"contact \d+-(\d+|wall [xyz][+-]) \(?\w*\)? ?overlaps by [0-9.e+-]+ m = [0-9.e+-]+ of the (smaller )?radius",
          r"limit faults.max_overlap_frac = 0.001"], None),
        ("absurd_dt", ["--set", "integration.dt_fixed=2e-5", "--set", "checkpoint.interval_steps=10"],
         [r"numerical fault at step \d+ \(time [0-9.e+-]+ s, dt 2e-05 s\)"], None),
        ("isotropic_servo", ["--set", "rearrange.growth_steps=200", "--set", "rearrange.relax_steps=100",
                             "--set", "isotropic.max_steps=300"],
         [r"isotropic servo did not reach sigma0 = 100.0+ kPa within 300 steps \(isotropic.max_steps\)"], None),
    ]
    # the shearing servo: from a checkpoint in the shear, with walls too slow to follow
    if not a.only or a.only == "shear_servo":
        sh = os.path.join(ctx.work, "shear_setup")
        # the whole tiny test with a checkpoint every 500 steps; the first checkpoint in the shear
        # stage is the start (found by its stage attribute, so the stage lengths do not matter)
        rc, out, err = ctx.run(1, [a.shear_config, "--set", f"output.dir={sh}", "--quiet",
                                   "--set", "checkpoint.interval_steps=500"])
        if rc != 0:
            sys.exit(f"setup: the shear set-up run failed (exit {rc}): {err[-500:]}")

        in_shear = [c for c in checkpoints(sh) if text_attr(c, "stage") == "shear"]
        if not in_shear:
            sys.exit(f"setup: no checkpoint of {sh} is in the shear stage")
        ck = in_shear[0]
        cases.append(("shear_servo", ["--restart", ck, "--set", "servo.v_max=1e-6", "--set", "servo.v_max_platen_factor=1e-6",
                                      "--set", "faults.servo_max_steps=300"],
                      [r"servo of the [yz] walls \(sigma[23]\) did not reach its target [0-9.]+ kPa within "
                       r"faults.servo_max_steps = 300 steps: measured [0-9.]+ kPa \(error [0-9.e+-]+ %, tolerance "
                       r"faults.servo_tol = 10 %\) since step \d+"], None))
    for name, extra, expect, step in cases:
        if a.only and name != a.only:
            continue
        # absurd_dt: the time step is in the checkpoint, the resumed run blows up again
        case(ctx, name, extra, expect, step, resume=name != "absurd_dt",
             resume_args=["--set", "faults.servo_max_steps=0"] if name == "shear_servo" else [])
    print(f"{len(ctx.rows)} cases, {len(ctx.failures)} failed" + (": " + ", ".join(ctx.failures) if ctx.failures else ""))
    sys.exit(1 if ctx.failures else 0)


if __name__ == "__main__":
    main()
