#!/usr/bin/python3
"""Cross-check of our rolling-resistance linear law against LAMMPS (tests/peer/CROSSCHECK.md).

Generates one packing (make_packing.py), runs it through LAMMPS (crosscheck.lmp) and through our
solver (dem_crosscheck, and dem_crosscheck_surface_lever: ours with LAMMPS's lever arm for the spin
part of the sliding velocity), compares every particle's position, velocity, spin, force and torque,
and fails when an agreement is outside its tolerance. Exit code 77 (ctest SKIP) when `lmp` is not
installed.

  tests/peer/run_crosscheck.py --driver build/bin/dem_crosscheck \\
      --driver-lever build/bin/dem_crosscheck_surface_lever --work /tmp/crosscheck

--lammps-set KEY=VALUE / --ours-set OPTION=VALUE change one parameter on one side only (e.g.
--lammps-set mu=0.34): the test must then fail, which is how its power was checked.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.dont_write_bytecode = True  # keep the source tree clean
import make_packing  # noqa: E402

SKIP = 77

# ---- tolerances (CROSSCHECK.md "Tolerances" derives each one) ---------------------------------
TOL_STEP1 = 1e-10        # per-particle relative |dF|/|F|, |dT|/|T| at the first force evaluation
TOL_LEVER_X = 1e-7       # trajectories, ours with LAMMPS's lever arm, full law: max |dx| / R
TOL_LEVER_REL = 1e-5     #   ... max |dv|, |dw|, |dF|, |dT| over the run's largest |v|, |w|, |F|, |T|
TOL_NOROLL_X = 1e-10     # same without rolling resistance (only round-off left): max |dx| / R
TOL_NOROLL_REL = 1e-9    #   ... velocities, spins, forces, torques as above
LEVER_SHARE = 1e-2       # ours vs LAMMPS: the lever arm must explain >= 99 % of the final difference
MIN_LEVER_STEP1 = 1e-9   # random spins: ours vs LAMMPS must show the lever arm at step 1 (> round-off)
COVERAGE_MIN = 10        # contacts that slid / reached the rolling limit / were made / broken


def run(cmd, cwd, log):
    t = time.time()
    r = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    with open(os.path.join(cwd, log), "w") as f:
        f.write(" ".join(cmd) + "\n" + r.stdout)
    if r.returncode != 0:
        sys.stderr.write(r.stdout[-3000:])
        raise RuntimeError(f"command failed ({r.returncode}): {' '.join(cmd)}")
    return time.time() - t


def read_lammps_dump(path):
    """{step: array (n, 16) sorted by id: id x y z vx vy vz wx wy wz fx fy fz tx ty tz}"""
    out = {}
    with open(path) as f:
        lines = f.read().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            n = int(lines[k + 3])
            assert lines[k + 8].split()[2:] == ["id", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay",
                                                "omegaz", "fx", "fy", "fz", "tqx", "tqy", "tqz"], lines[k + 8]
            a = np.array([[float(x) for x in row.split()] for row in lines[k + 9:k + 9 + n]])
            out[step] = a[np.argsort(a[:, 0])]
            k += 9 + n
        else:
            k += 1
    return out


def read_ours(path):
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    out = {}
    for s in np.unique(a[:, 0]).astype(int):
        b = a[a[:, 0] == s][:, 1:17]
        out[int(s)] = b[np.argsort(b[:, 0])]
    return out


def compare(A, B, R):
    """Per common step: max |dx|/R and max |dv|, |dw|, |dF|, |dT| relative to the largest |v|, |w|,
    |F|, |T| of B (the LAMMPS run) over all compared steps; per-particle relative force and torque
    differences at step 1."""
    steps = sorted(set(A) & set(B))
    for s in steps:
        if not np.array_equal(A[s][:, 0], B[s][:, 0]):
            raise RuntimeError(f"step {s}: particle ids differ")
    ref = {}
    for name, c in (("v", 4), ("w", 7), ("F", 10), ("T", 13)):
        ref[name] = max(np.linalg.norm(B[s][:, c:c + 3], axis=1).max() for s in steps)
    rows = []
    for s in steps:
        a, b = A[s], B[s]
        d = lambda c: np.linalg.norm(a[:, c:c + 3] - b[:, c:c + 3], axis=1)  # noqa: E731
        rows.append({"step": s, "x": d(1).max() / R, "v": d(4).max() / ref["v"], "w": d(7).max() / ref["w"],
                     "F": d(10).max() / ref["F"], "T": d(13).max() / ref["T"]})
    step1 = {}
    if 1 in steps:
        a, b = A[1], B[1]
        for name, c in (("F", 10), ("T", 13)):
            mag = np.linalg.norm(b[:, c:c + 3], axis=1)
            den = np.maximum(mag, 1e-9 * mag.max())
            rel = np.linalg.norm(a[:, c:c + 3] - b[:, c:c + 3], axis=1) / den
            step1[name] = float(rel.max())
            step1[name + "_particle"] = int(b[np.argmax(rel), 0])
    return rows, step1, ref


def worst(rows, keys=("x", "v", "w", "F", "T")):
    return {k: max(r[k] for r in rows) for k in keys}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--driver", required=True, help="dem_crosscheck")
    ap.add_argument("--driver-lever", required=True, help="dem_crosscheck_surface_lever")
    ap.add_argument("--work", required=True, help="scratch folder (emptied)")
    ap.add_argument("--lmp", default="lmp", help="LAMMPS binary")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--every", type=int, default=10, help="compare every N-th step (and steps 1, 2)")
    ap.add_argument("--lammps-set", action="append", default=[], metavar="VAR=VALUE",
                    help="override a LAMMPS input variable (kn kt mu kroll muroll knw dt ...) in every run")
    ap.add_argument("--ours-set", action="append", default=[], metavar="OPTION=VALUE",
                    help="override a dem_crosscheck option (mu, kappa, E-star, mu-r ...) in every run")
    args = ap.parse_args()

    lmp = shutil.which(args.lmp)
    if lmp is None:
        print(f"SKIP: LAMMPS ('{args.lmp}') is not installed (apt-get install lammps, or tools/install_deps.sh --lammps)")
        return SKIP
    t_start = time.time()
    work = os.path.abspath(args.work)
    args.driver, args.driver_lever = os.path.abspath(args.driver), os.path.abspath(args.driver_lever)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    gen = make_packing.parser().parse_args([work])
    p = make_packing.generate(gen)
    R = float(p["radius"])
    N, every = args.steps, args.every
    lset = dict(kv.split("=", 1) for kv in args.lammps_set)
    oset = dict(kv.split("=", 1) for kv in args.ours_set)
    times = {}

    def lammps(tag, data, nsteps, **over):
        v = {"data": data, "dump": tag + ".dump", "kn": p["lmp_kn"], "kt": p["lmp_kt"], "mu": p["lmp_mu"],
             "kroll": p["lmp_kroll"], "muroll": p["lmp_muroll"], "knw": p["lmp_kn_wall"], "L": p["box"],
             "dt": p["dt"], "skin": p["skin"], "nsteps": str(nsteps), "every": str(every)}
        v.update(over)
        v.update(lset)
        cmd = [lmp, "-log", "none", "-screen", tag + ".screen", "-in", os.path.join(HERE, "crosscheck.lmp")]
        for k, val in v.items():
            cmd += ["-var", k, val]
        times[tag] = run(cmd, work, tag + ".cmd")
        return read_lammps_dump(os.path.join(work, tag + ".dump"))

    def ours(tag, driver, data, nsteps, velocities=None, **over):
        o = {"E-star": p["E_star"], "kappa": p["kappa"], "mu": p["mu"], "mu-r": p["mu_r"],
             "E-star-wall": p["E_star_wall"], "dt": p["dt"], "skin": p["skin"], "steps": str(nsteps),
             "out-every": str(every), "out-steps": "1,2", "local-damping": "0"}
        o.update(over)
        o.update(oset)
        cmd = [driver, "--data", data, "--walls", "walls.txt", "--velocities", velocities or data, "--pre-drift",
               "--out", tag + ".csv", "--summary", tag + ".json", "--quiet"]
        for k, val in o.items():
            cmd += ["--" + k, val]
        times[tag] = run(cmd, work, tag + ".cmd")
        with open(os.path.join(work, tag + ".json")) as f:
            census = json.load(f)
        return read_ours(os.path.join(work, tag + ".csv")), census

    # ---- runs
    L_full = lammps("lammps_full", "packing.data", N)
    O_full, census = ours("ours_full", args.driver, "packing.data", N)
    V_full, _ = ours("lever_full", args.driver_lever, "packing.data", N)
    L_noroll = lammps("lammps_noroll", "packing.data", N, muroll="0.0")
    V_noroll, _ = ours("lever_noroll", args.driver_lever, "packing.data", N, **{"mu-r": "0.0"})
    L_rand = lammps("lammps_randspin", "packing_random_spins.data", 2)
    O_rand, _ = ours("ours_randspin", args.driver, "packing_random_spins.data", 2)
    V_rand, _ = ours("lever_randspin", args.driver_lever, "packing_random_spins.data", 2)
    # twin run: the same law from velocities perturbed by 1e-12 (relative), to show how the dynamics
    # amplifies a seed difference (reported, justifies the trajectory tolerances)
    rng = np.random.default_rng(1)
    vel = np.loadtxt(os.path.join(work, "packing.data"), skiprows=_velocities_line(work) + 1, ndmin=2)
    vel[:, 1:] *= 1.0 + 1e-12 * rng.standard_normal(vel[:, 1:].shape)
    np.savetxt(os.path.join(work, "perturbed_velocities.txt"), vel, fmt=["%d"] + ["%.17g"] * 6)
    T_full, _ = ours("lever_twin", args.driver_lever, "packing.data", N, velocities="perturbed_velocities.txt")

    # ---- comparisons
    res = {"params": p, "census_ours_full": census, "steps": N, "checks": []}
    ok = True

    def check(name, value, limit, sense="<="):
        nonlocal ok
        passed = value <= limit if sense == "<=" else value >= limit
        ok &= passed
        res["checks"].append({"check": name, "value": value, "limit": limit, "sense": sense, "pass": bool(passed)})
        print(f"  [{'PASS' if passed else 'FAIL'}] {name}: {value:.3e} (must be {sense} {limit:.0e})")

    rows_full, s1_full, ref = compare(O_full, L_full, R)
    rows_lever, s1_lever, _ = compare(V_full, L_full, R)
    rows_noroll, s1_noroll, _ = compare(V_noroll, L_noroll, R)
    rows_r, s1_r, _ = compare(O_rand, L_rand, R)
    rows_rl, s1_rl, _ = compare(V_rand, L_rand, R)
    rows_twin, _, _ = compare(T_full, V_full, R)
    res.update({"ours_vs_lammps": rows_full, "lever_vs_lammps": rows_lever, "lever_vs_lammps_noroll": rows_noroll,
                "twin_vs_lever": rows_twin, "step1": {"ours_nullspace": s1_full, "lever_nullspace": s1_lever,
                                                      "ours_random_spins": s1_r, "lever_random_spins": s1_rl},
                "scales": ref, "seconds": times})

    print(f"peer cross-check: {p['n']} spheres R = {R} m, {N} steps of dt = {p['dt']} s; "
          f"t0: {p['pair_contacts_t0']} pair + {p['wall_contacts_t0']} wall contacts")
    print(f"  ours (full law) exercised: {census['contacts_slid']} contacts slid, "
          f"{census['contacts_at_rolling_limit']} reached the rolling limit, {census['contacts_made']} made, "
          f"{census['contacts_broken']} broken, up to {census['wall_contacts_max']} wall contacts")
    print("(a) first force evaluation, every particle, per-particle relative difference:")
    check("step 1, null-space spins, ours vs LAMMPS, force", s1_full["F"], TOL_STEP1)
    check("step 1, null-space spins, ours vs LAMMPS, torque", s1_full["T"], TOL_STEP1)
    check("step 1, random spins, ours+LAMMPS lever arm vs LAMMPS, force", s1_rl["F"], TOL_STEP1)
    check("step 1, random spins, ours+LAMMPS lever arm vs LAMMPS, torque", s1_rl["T"], TOL_STEP1)
    check("step 1, random spins, ours vs LAMMPS shows the lever arm (torque)", s1_r["T"], MIN_LEVER_STEP1, ">=")
    print(f"(b) trajectories over {N} steps (worst over steps 1, 2, {every}, {2 * every}, ...):")
    wl, wn, wf, wt = worst(rows_lever), worst(rows_noroll), worst(rows_full), worst(rows_twin)
    check("ours+LAMMPS lever arm vs LAMMPS, |dx|/R", wl["x"], TOL_LEVER_X)
    for k in ("v", "w", "F", "T"):
        check(f"ours+LAMMPS lever arm vs LAMMPS, |d{k}|/max|{k}|", wl[k], TOL_LEVER_REL)
    check("no rolling, ours+LAMMPS lever arm vs LAMMPS, |dx|/R", wn["x"], TOL_NOROLL_X)
    for k in ("v", "w", "F", "T"):
        check(f"no rolling, ours+LAMMPS lever arm vs LAMMPS, |d{k}|/max|{k}|", wn[k], TOL_NOROLL_REL)
    last_f, last_l = rows_full[-1], rows_lever[-1]
    for k in ("x", "v", "w"):
        check(f"ours vs LAMMPS at step {N}: share of |d{k}| not explained by the lever arm",
              last_l[k] / max(last_f[k], 1e-300), LEVER_SHARE)
    print("  coverage of the law's branches (ours, full law):")
    for key in ("contacts_slid", "contacts_at_rolling_limit", "contacts_made", "contacts_broken",
                "wall_contacts_max"):
        check(f"  {key}", float(census[key]), COVERAGE_MIN, ">=")

    print("  reported (no limit):")
    print(f"    ours vs LAMMPS (lever arm R - g/2 vs R), worst: dx/R {wf['x']:.2e}, dv {wf['v']:.2e}, "
          f"dw {wf['w']:.2e}, dF {wf['F']:.2e}, dT {wf['T']:.2e}")
    print(f"    ours vs LAMMPS at step 2: dF {rows_full[1]['F']:.2e}, dT {rows_full[1]['T']:.2e}; "
          f"random spins, step 1: force {s1_r['F']:.2e}, torque {s1_r['T']:.2e}")
    print(f"    twin run (velocities x (1 + 1e-12 xi)) at step {N}: dx/R {rows_twin[-1]['x']:.2e}, "
          f"dv {rows_twin[-1]['v']:.2e}, dw {rows_twin[-1]['w']:.2e} (worst dv {wt['v']:.2e})")
    print(f"    growth, ours+LAMMPS lever arm vs LAMMPS (step: dx/R dv dw):")
    for r in rows_lever:
        if r["step"] in (1, 2) or r["step"] % (5 * every) == 0:
            n = next(q for q in rows_noroll if q["step"] == r["step"])
            print(f"      {r['step']:5d}: {r['x']:.1e} {r['v']:.1e} {r['w']:.1e}   "
                  f"(no rolling: {n['x']:.1e} {n['v']:.1e} {n['w']:.1e})")
    res["pass"] = bool(ok)
    res["wall_seconds"] = time.time() - t_start
    with open(os.path.join(work, "crosscheck_results.json"), "w") as f:
        json.dump(res, f, indent=1)
    print(f"peer cross-check {'PASSED' if ok else 'FAILED'} in {res['wall_seconds']:.1f} s "
          f"(details: {os.path.join(work, 'crosscheck_results.json')})")
    return 0 if ok else 1


def _velocities_line(work):
    with open(os.path.join(work, "packing.data")) as f:
        for k, line in enumerate(f):
            if line.startswith("Velocities"):
                return k + 1  # the blank line after the header is skipped by loadtxt
    raise RuntimeError("packing.data has no Velocities section")


if __name__ == "__main__":
    sys.exit(main())
