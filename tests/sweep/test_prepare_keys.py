#!/usr/bin/python3
"""Prepared samples in dem_triaxial itself, and the job scripts' rough edges (issues 24, 27).

  1. Shear-only keys: the keys that `dem_triaxial --print-preparation` leaves out (every schema key
     of --print-config but those) are changed all at once to other valid values (a test value is
     required for each, so a key declared shear-only later is tested too), and the sample is
     prepared with and without the change, on 1 and on 2 ranks: the same preparation key, and the
     prepared samples equal bit for bit (particles by id, walls, contact histories, the time
     series). contact.ss.mu_r is shear-only only where isotropic.mu_r_ss replaces it.
  2. --stop-after (issue 27 item 9): rearrange -> a checkpoint marked as a finished stage,
     sample.h5, status 'stopped after rearrange' (not complete); --restart auto --stop-after
     isotropic continues it (and again: nothing to do); --restart auto finishes it. The result and
     a shear run --from-sample the isotropic sample of test 1 equal an uninterrupted run bit for bit.
  3. run_one.sh with a python whose status query fails or answers nonsense (issue 27 item 10):
     exit 5, nothing run, the complete test untouched.
  4. --help and --version of the job scripts and dem_triaxial (issue 27 item 11).
  5. rearrange.unbalanced_tol > 0 (issue 24 item 2): the rearrangement ends one step after the first
     measurement below it, with the rows of the fixed-count run up to there bit for bit; a criterion
     not met within rearrange.relax_steps stops the run naming both keys. (Its default, 0, is the
     fixed count that every other test runs.)

usage: test_prepare_keys.py --repo REPO --dem BIN --work DIR
"""
import hashlib
import os
import shutil
import stat
import subprocess
import sys
import tomllib

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import args, check, differing, fresh_dir, job_env, status, summary, text_attr, timeseries  # noqa: E402


def flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else k
        out.update(flatten(v, key) if isinstance(v, dict) else {key: v})
    return out


# another valid value for every key that may be shear-only
CHANGES = {
    "shear.b": "0.3", "shear.inertial_number": "0.002", "shear.eps1_end_pct": "2.0",
    "shear.output_interval_pct": "0.2", "shear.snapshot_strains_pct": "[1.0]",
    "servo.v_max_platen_factor": "3.0", "faults.servo_tol": "0.2", "faults.servo_max_steps": "5000",
    "contact.ss.mu": "0.5", "contact.rs.mu": "0.6", "contact.rr.mu": "1.0", "contact.ss.mu_r": "0.1",
    "output.progress_seconds": "0.5", "output.csv": "false",
    "checkpoint.interval_steps": "700", "checkpoint.interval_minutes": "5.0", "checkpoint.keep": "3",
    "decomposition.method": "cartesian", "decomposition.imbalance_threshold": "1.5", "decomposition.check_every": "3",
}


def sample_state(p):
    """Particles sorted by id, walls and contact histories sorted by ids: independent of the rank count."""
    with h5py.File(p, "r") as f:
        ids = f["particles/id"][()]
        o = np.argsort(ids)
        pid = f["history/pair_ids"][()].reshape(-1, 2)
        po = np.lexsort((pid[:, 1], pid[:, 0]))
        wid = f["history/wall_ids"][()].reshape(-1, 2)
        wo = np.lexsort((wid[:, 1], wid[:, 0]))
        return {"id": ids[o], "state": f["particles/state"][()].reshape(-1, 12)[o],
                "material": f["particles/material"][()][o], "walls": f["walls"][()],
                "pairs": pid[po], "pair_values": f["history/pair_values"][()].reshape(-1, 6)[po],
                "wall_ids": wid[wo], "wall_values": f["history/wall_values"][()].reshape(-1, 6)[wo],
                "stage": f.attrs["stage"], "flags": int(f.attrs["flags"]), "step": int(f.attrs["step"])}


def sha(p):
    return hashlib.sha256(open(p, "rb").read()).hexdigest()


def main():
    a = args(("--mpiexec", {"default": "mpiexec"}))
    fresh_dir(a.work)
    env = job_env(a.dem)
    tiny = os.path.join(a.repo, "tests", "regression", "figures_tiny.toml")
    base = os.path.join(a.work, "base.toml")
    with open(base, "w") as fh:  # the tiny test, with the isotropic stage's own rolling friction for ss
        fh.write(open(tiny).read().replace("[isotropic]\n", "[isotropic]\nmu_r_ss = 0.35\n"))

    def dem(np_, *args, **kw):
        cmd = ([a.dem] if np_ == 1 else [a.mpiexec, "-n", str(np_), "--oversubscribe", a.dem]) + list(args)
        return subprocess.run(cmd, env=kw.get("env", env), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def prep_keys(*args):
        r = dem(1, *args, "--print-preparation")
        return r.returncode, dict(l.split(" = ", 1) for l in r.stdout.splitlines() if " = " in l)

    # 1. shear-only keys
    schema = flatten(tomllib.loads(dem(1, "--print-config").stdout))
    rc, default_prep = prep_keys()
    rc2, kb = prep_keys(base)
    check(rc == 0 and rc2 == 0 and "code_version" in kb and "preparation_key" in kb, "--print-preparation works")
    shear_only = sorted(k for k in schema if k not in kb)
    check("contact.ss.mu_r" in default_prep and "contact.ss.mu_r" in shear_only,
          "contact.ss.mu_r is a preparation key by default, shear-only where isotropic.mu_r_ss >= 0")
    missing = [k for k in shear_only if k not in CHANGES and k != "output.dir"]  # (each run has its own)
    check(not missing, f"every shear-only key has a test value ({len(shear_only)} keys; missing {missing})")
    for must in ("sample.seed", "sample.sand_psd", "sample.rubber_content_pct", "sample.box_mm", "isotropic.sigma0_kPa",
                 "rearrange.growth_steps", "contact.ss.E_star", "contact.wall.mu", "effects.platen.mu",
                 "integration.dt_safety", "output.interval_steps", "stats.pdf_bins", "neighbor.skin_rel"):
        check(must in kb, f"{must} is a preparation key")
    sets = [x for k in shear_only if k in CHANGES for x in ("--set", f"{k}={CHANGES[k]}")]
    _, kc = prep_keys(base, *sets)
    check(kc.get("preparation_key") == kb.get("preparation_key"),
          "changing every shear-only key keeps the preparation key")
    pa, pb = os.path.join(a.work, "prepA"), os.path.join(a.work, "prepB")
    r = dem(1, base, "--set", f"output.dir={pa}", "--stop-after", "isotropic", "--quiet")
    check(r.returncode == 0 and status(pa).startswith("stopped after isotropic"), f"prepare A on 1 rank "
          f"(exit {r.returncode} {r.stderr.strip()[-200:]})")
    r = dem(2, base, *sets, "--set", f"output.dir={pb}", "--stop-after", "isotropic", "--quiet")
    check(r.returncode == 0 and status(pb).startswith("stopped after isotropic"), f"prepare B (every shear-only key "
          f"changed) on 2 ranks (exit {r.returncode} {r.stderr.strip()[-200:]})")
    sa = sample_state(os.path.join(pa, "sample.h5")) if os.path.exists(os.path.join(pa, "sample.h5")) else {}
    sb = sample_state(os.path.join(pb, "sample.h5")) if os.path.exists(os.path.join(pb, "sample.h5")) else {}
    if check(bool(sa) and bool(sb), "both wrote sample.h5"):
        check(sa["stage"] in (b"isotropic", "isotropic") and sa["flags"] & (1 << 16),
              f"sample.h5 is a checkpoint marked as the end of the isotropic stage (flags {sa['flags']})")
        diff = [k for k in sa if not np.array_equal(np.asarray(sa[k]), np.asarray(sb[k]))]
        check(not diff, f"the two samples are the same bits (particles, walls, histories; {len(sa['id'])} particles, "
              f"{len(sa['pairs'])} contacts)" + (f"; differ: {diff}" if diff else ""))
        d = differing(timeseries(pa), timeseries(pb))
        check(not d, "and the same preparation time series bit for bit" + (f" (differ: {d[:6]})" if d else ""))

    # 2. --stop-after and --restart auto, --from-sample, against an uninterrupted run
    ref, chain, frm = (os.path.join(a.work, x) for x in ("ref", "chain", "from"))
    r = dem(1, base, "--set", f"output.dir={ref}", "--quiet")
    check(r.returncode == 0 and status(ref) == "complete", f"uninterrupted run (exit {r.returncode})")
    r = dem(1, base, "--set", f"output.dir={chain}", "--stop-after", "rearrange", "--quiet")
    st = status(chain)
    ck = sorted(os.listdir(os.path.join(chain, "checkpoints"))) if os.path.isdir(os.path.join(chain, "checkpoints")) else []
    check(r.returncode == 0 and st.startswith("stopped after rearrange") and ck and
          os.path.exists(os.path.join(chain, "sample.h5")), f"--stop-after rearrange: checkpoint {ck}, sample.h5, "
          f"status '{st[:60]}'")
    ts = subprocess.run(["/usr/bin/python3", os.path.join(a.repo, "tools", "sweep.py"), "test-status", chain],
                        stdout=subprocess.PIPE, text=True).stdout.strip()
    check(not ts.startswith("complete"), f"the sweep tools do not count it as complete ({ts[:40]})")
    r = dem(1, base, "--set", f"output.dir={frm}", "--from-sample", os.path.join(chain, "sample.h5"), "--quiet")
    check(r.returncode == 2 and "isotropic" in r.stderr and "rearrange" in r.stderr and not os.path.exists(frm),
          f"--from-sample refuses a rearranged sample ({r.stderr.strip()[-200:]})")
    r = dem(2, base, "--set", f"output.dir={chain}", "--restart", "auto", "--stop-after", "isotropic", "--quiet")
    check(r.returncode == 0 and status(chain).startswith("stopped after isotropic"),
          f"--restart auto --stop-after isotropic continues it on 2 ranks (exit {r.returncode} {r.stderr.strip()[-200:]})")
    n_rows = len(timeseries(chain)["step"])
    r = dem(1, base, "--set", f"output.dir={chain}", "--restart", "auto", "--stop-after", "isotropic", "--quiet")
    check(r.returncode == 0 and status(chain).startswith("stopped after isotropic") and
          len(timeseries(chain)["step"]) == n_rows, "the same command again has nothing to do")
    r = dem(1, base, "--set", f"output.dir={chain}", "--restart", "auto", "--quiet")
    check(r.returncode == 0 and status(chain) == "complete", f"--restart auto finishes it (exit {r.returncode})")
    d = differing(timeseries(ref), timeseries(chain))
    check(not d, "stop after rearrange + after isotropic + restarts == uninterrupted, bit for bit" +
          (f" (differ: {d[:6]})" if d else ""))
    r = dem(2, base, "--set", f"output.dir={frm}", "--from-sample", os.path.join(pa, "sample.h5"), "--quiet")
    check(r.returncode == 0 and status(frm) == "complete", f"--from-sample (2 ranks) of the 1-rank sample "
          f"(exit {r.returncode} {r.stderr.strip()[-200:]})")
    d = differing(timeseries(ref), timeseries(frm)) if status(frm) == "complete" else ["(none)"]
    check(not d, "--from-sample == uninterrupted, bit for bit, with the preparation rows" +
          (f" (differ: {d[:6]})" if d else ""))

    # 3. a status query that fails must stop run_one.sh, never rerun a complete test
    sweep = os.path.join(a.work, "sw")
    os.makedirs(os.path.join(sweep, "t0"))
    open(os.path.join(sweep, "tests.txt"), "w").write("t0\n")
    shutil.copy(base, os.path.join(sweep, "t0", "config.toml"))
    shutil.copy(os.path.join(ref, "results.h5"), os.path.join(sweep, "t0", "results.h5"))
    before = sha(os.path.join(sweep, "t0", "results.h5"))
    run_one = os.path.join(a.repo, "job_scripts", "run_one.sh")
    for label, body in (("fails", "echo \"ModuleNotFoundError: No module named 'tomllib'\" >&2; exit 1"),
                        ("answers nonsense", "echo 'Traceback (most recent call last):'; exit 0")):
        fake = os.path.join(a.work, f"python_{label.replace(' ', '_')}")
        open(fake, "w").write("#!/bin/sh\n" + body + "\n")
        os.chmod(fake, os.stat(fake).st_mode | stat.S_IXUSR)
        r = subprocess.run([run_one, sweep, "t0"], env=dict(env, DEM_PYTHON=fake), stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
        check(r.returncode == 5 and "cannot read the status" in r.stderr and
              sha(os.path.join(sweep, "t0", "results.h5")) == before and
              not os.path.exists(os.path.join(sweep, "t0", "runs.csv")),
              f"a python whose status query {label}: exit {r.returncode}, nothing run, results untouched")
    r = subprocess.run([run_one, sweep, "t0"], env=env, stdout=subprocess.PIPE, text=True)
    check(r.returncode == 0 and "complete, skipped" in r.stdout, "with a working python the complete test is skipped")

    # 4. --help and --version
    r = dem(1, "--version")
    cv = text_attr(ref, "code_version")
    check(r.returncode == 0 and r.stdout.strip() == f"dem_triaxial {cv}", f"dem_triaxial --version: {r.stdout.strip()}")
    js = os.path.join(a.repo, "job_scripts")
    for s in ("run_local.sh", "run_one.sh", "submit_slurm.sh", "submit_pbs.sh", "slurm_task.sh", "pbs_task.sh"):
        r = subprocess.run([os.path.join(js, s), "--help"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
        check(r.returncode == 0 and s in r.stdout and "missing" not in r.stderr and not r.stderr.strip(),
              f"{s} --help: usage, exit 0 ({r.stdout.strip().splitlines()[:1]})")
        r = subprocess.run([os.path.join(js, s), "--version"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
        check(r.returncode == 0 and f"dem_triaxial {cv}" in r.stdout, f"{s} --version names the solver's version")
    r = subprocess.run([os.path.join(js, "run_local.sh"), "-j", "2"], env=env, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    check(r.returncode == 2 and "sweep folder" in r.stderr, "run_local.sh with an option first: exit 2, says so")

    # 5. rearrange.unbalanced_tol (issue 24 item 2): the rearrangement ends on its criterion
    fixed, crit, never = (os.path.join(a.work, x) for x in ("rearr_fixed", "rearr_crit", "rearr_never"))
    rows = ["--set", "output.interval_steps=100"]  # a row at every measurement
    r = dem(1, tiny, *rows, "--set", f"output.dir={fixed}", "--stop-after", "rearrange", "--quiet")
    tf = timeseries(fixed) if r.returncode == 0 else {}
    grown = 2000  # tiny: rearrange.growth_steps
    relax = [i for i in range(len(tf.get("step", []))) if tf["step"][i] > grown]
    if check(len(relax) >= 4, f"fixed-count rearrangement with rows every 100 steps ({len(relax)} after the growth)"):
        tol = float(tf["unbalanced_ratio"][relax[len(relax) // 2]])
        j = next(i for i in relax if tf["unbalanced_ratio"][i] < tol)
        r = dem(1, tiny, *rows, "--set", f"rearrange.unbalanced_tol={tol!r}", "--set", f"output.dir={crit}",
                "--stop-after", "rearrange", "--quiet")
        tc = timeseries(crit) if r.returncode == 0 else {"step": []}
        n = j + 1
        same = len(tc["step"]) == n + 1 and all(tc[k][:n].tobytes() == tf[k][:n].tobytes() for k in tf)
        check(same and tc["step"][-1] == tf["step"][j] + 1 and tc["unbalanced_ratio"][-2] < tol and
              f"at step {int(tf['step'][j]) + 1}" in status(crit),
              f"rearrange.unbalanced_tol = {tol:.4g}: the stage ends one step after the first measurement below it "
              f"(step {int(tf['step'][j])}), its rows those of the fixed-count run up to there, bit for bit, plus the "
              f"final state")
        r = dem(1, tiny, *rows, "--set", f"rearrange.unbalanced_tol={float(tf['unbalanced_ratio'][relax].min()) / 2!r}",
                "--set", f"output.dir={never}", "--stop-after", "rearrange", "--quiet")
        check(r.returncode not in (0, 3) and "rearrange.unbalanced_tol" in r.stderr and "rearrange.relax_steps" in
              r.stderr, f"a criterion not met within relax_steps stops the run naming both keys (exit {r.returncode})")

    return summary()


if __name__ == "__main__":
    sys.exit(main())
