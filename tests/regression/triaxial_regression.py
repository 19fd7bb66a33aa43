#!/usr/bin/python3
"""Regression tests of the true triaxial test (issue 4), driven through dem_triaxial.

Run by ctest (tests/CMakeLists.txt) with the Debian python3 (h5py, numpy). One uninterrupted
reduced run (`ref`, np = 2) is shared by every check; it writes a checkpoint every
checkpoint.interval_steps and keeps them all. From its last checkpoint in the isotropic stage
(C1) a second run continues at np 2 and halts in the middle of the shear (`halt-shear`: exit
code 3 + checkpoint); from that checkpoint the restart tests continue at np 2, 1 and 3 and must
reproduce `ref` bit for bit; the b = 0 / b = 1 checks also continue from C1 (the end of the
isotropic compression, then the shear at their b):

  ref          uninterrupted run, np 2, b = 0.5                          (fixture tt_ref)
  halt-shear   C1 of ref, --restart auto at np 2, --halt-after-steps M2
               in the shear: exit 3 + checkpoint at M2                   (fixture tt_halt_shear)
  restart NP   copy of halt-shear, --restart auto at np NP to the end,
               compared with ref bit for bit
  shear-b B    C1 of ref, --restart auto --set shear.b=B at np 2, then check-shear
  check-isotropic / check-shear / check-lw   read the finished ref

Every check prints the numbers it tested. No check depends on wall-clock time.
"""
import argparse
import filecmp
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
from demtools.readers import (as_str, checkpoints, config, read_status, snapshot_names, text_attr,  # noqa: E402
                              timeseries)

# ---------------------------------------------------------------- tolerances (issue 4, docs/physics.md §5)
ISO_STRESS_TOL = 0.005      # docs/physics.md §5.3: every axis within 0.5 % of sigma0 at the end of isotropic compression
ISO_UNBALANCED_TOL = 1e-4   # docs/physics.md §5.3 Decision: mean unbalanced force / mean contact force
SHEAR_SKIP_EPS1 = 0.005     # the servo checks start after the first 0.5 % of axial strain
SIGMA3_TOL = 0.02           # sigma3 within +-2 % of its target
B_TOL = 0.02                # measured b within +-0.02 of the target
# Love-Weber vs wall stress. The Love-Weber tensor here includes the wall contacts (branch =
# contact point - centre), so for the box as a whole
#   sigma_wall_ii - lw_ii = -(1/V) sum_p (x_p - c)_i F_p,i ,
# F_p the net contact force on particle p and c the box centre: the boundary term
# (1/V) sum x_c (x) f_c of the walls, taken about the centre, is exactly the wall stress of
# docs/physics.md §4.2 (mean of the two walls' forces / face area), and the particle-particle
# terms of x_c (x) f_c cancel pairwise. Besides that residual only the contact point on a wall (taken mid-overlap,
# not on the plane) differs, by overlap/L ~ 1e-4. The residual vanishes in static equilibrium and
# is bounded by (L_i/2) sum_p |F_p| / V, i.e. relative to the stress by about
#   3 (L_i/2)/d50 * N/(N_c + N_wall) * unbalanced_ratio ~ 3 * 5 * 0.33 * unbalanced_ratio
# (sigma V ~ sum |f| d / 3). Local damping biases F_p along the particle velocity, and in a
# deforming sample the velocity grows with x - c, so the residual is systematic, not random (it
# has the sign of the strain rate of the axis). At the end of isotropic compression (unbalanced
# ratio < 1e-4) that gives < 0.05 %; during shear at I = 1e-3 the unbalanced ratio stays below
# ~4e-3 (printed from the same rows), i.e. < 2 %. Bounds used (relative, every axis):
LW_TOL_ISO = 0.002          # last isotropic row
LW_TOL_SHEAR = 0.02         # every shear row past 0.5 % axial strain
# The off-diagonal lw_xy, lw_yz, lw_xz are printed, not checked: frictionless rigid walls carry
# no shear force but do carry couples (a non-uniform pressure over a face), so the boundary
# stress has off-diagonal terms the wall stresses (normal only) do not show.


def log(*a):
    print(*a, flush=True)


def fail(msg):
    log("FAIL: " + msg)
    sys.exit(1)


class Ctx:
    def __init__(self, a):
        self.exe, self.mpiexec, self.config, self.root = a.exe, a.mpiexec, a.config, a.out
        os.makedirs(self.root, exist_ok=True)

    def dir(self, name):
        return os.path.join(self.root, name)

    def run(self, np_, name, *args, expect=0):
        cmd = [self.mpiexec, "-n", str(np_), "--oversubscribe", self.exe, self.config,
               "--set", "output.dir=" + self.dir(name), "--quiet", *args]
        log("$ " + " ".join(cmd))
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        sys.stdout.write(p.stdout)
        if p.returncode != expect:
            fail(f"dem_triaxial exited with {p.returncode}, expected {expect}")
        return p.stdout

    def copy(self, src, dst):
        d = self.dir(dst)
        shutil.rmtree(d, ignore_errors=True)
        shutil.copytree(self.dir(src), d)


# ---------------------------------------------------------------- reading a run
class Run:
    def __init__(self, d):
        self.d = d
        path = os.path.join(d, "results.h5")
        if not os.path.exists(path):
            fail(f"{path} does not exist (did the fixture run?)")
        with h5py.File(path, "r") as f:
            self.attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        self.ts = timeseries(path)
        self.cfg = config(self.attrs)

    def col(self, name):
        return self.ts[name]


def last_isotropic_step(run):
    st = run.col("stage")
    iso = np.nonzero(st == 3)[0]
    if len(iso) == 0:
        fail("no isotropic rows (stage 3) in " + run.d)
    return int(run.col("step")[iso[-1]])


# ---------------------------------------------------------------- runs (fixtures)
def cmd_ref(ctx, a):
    ctx.run(2, "ref", "--overwrite")
    r = Run(ctx.dir("ref"))
    if r.attrs["status"] != "complete":
        fail("ref status: " + r.attrs["status"])
    log(f"ref: {len(r.col('step'))} rows, {int(r.col('step')[-1])} steps, "
        f"last isotropic step {last_isotropic_step(r)}, {r.attrs['n_particles']} particles")


def newest_checkpoint(d):
    c = checkpoints(d)
    if not c:
        fail("no checkpoint in " + d)
    return c[-1]


def expect_halted(d, step):
    s = read_status(d)
    if not s.startswith("halted"):
        fail(f"status of {d} is '{s}', expected 'halted ...'")
    ck = newest_checkpoint(d)
    with h5py.File(ck, "r") as f:
        got = int(f.attrs["step"])
    if got != step:
        fail(f"newest checkpoint {ck} is at step {got}, expected the halt step {step}")
    log(f"halted: status '{s}', checkpoint {os.path.basename(ck)}")


def isotropic_checkpoint(ref):
    """C1: the newest checkpoint of ref written in the isotropic stage."""
    best = None
    for p in checkpoints(ref.d):
        if text_attr(p, "stage") == "isotropic":
            best = p
    if best is None:
        fail("ref has no checkpoint in the isotropic stage (checkpoint.interval_steps / checkpoint.keep)")
    return best


def from_checkpoint(ctx, name, ck):
    """A fresh output folder holding one checkpoint of another run (the restart makes the rest)."""
    d = ctx.dir(name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(os.path.join(d, "checkpoints"))
    shutil.copy(ck, os.path.join(d, "checkpoints"))
    log(f"{name}: from {ck}")


def mid_shear_step(ref):
    """The halt step in the middle of the shear: the step whose controller decision flags the
    snapshot at eps1 = 0.75 % for the next step (the snapshot file records the step that wrote
    it, step + 1). The checkpoint then carries a pending snapshot and its label: the hardest
    state to carry over, and any step of the shear would do for the rest."""
    path = os.path.join(ref.d, "snapshots", "eps1_00.75_pct.h5")
    if not os.path.exists(path):
        fail(f"{path} is missing (shear.snapshot_strains_pct of the test config holds 0.75)")
    with h5py.File(path, "r") as f:
        m2 = int(f.attrs["step"])
    if not last_isotropic_step(ref) < m2 < int(ref.col("step")[-1]):
        fail(f"the 0.75 % snapshot step {m2} is not inside the shear")
    return m2


def cmd_halt_shear(ctx, a):
    ref = Run(ctx.dir("ref"))
    m2 = mid_shear_step(ref)
    from_checkpoint(ctx, "halt_shear", isotropic_checkpoint(ref))
    ctx.run(2, "halt_shear", "--restart", "auto", "--halt-after-steps", str(m2), expect=3)
    expect_halted(ctx.dir("halt_shear"), m2)


def cmd_restart(ctx, a):
    name = f"restart_np{a.np}"
    ctx.copy("halt_shear", name)
    ctx.run(a.np, name, "--restart", "auto")
    compare_runs(ctx.dir("ref"), ctx.dir(name))


def cmd_shear_b(ctx, a):
    name = f"shear_b{a.b:g}"
    from_checkpoint(ctx, name, isotropic_checkpoint(Run(ctx.dir("ref"))))
    ctx.run(2, name, "--restart", "auto", "--set", f"shear.b={a.b!r}")
    r = Run(ctx.dir(name))
    if r.attrs["status"] != "complete":
        fail("status: " + r.attrs["status"])
    if r.cfg["shear"]["b"] != a.b:
        fail(f"the run used shear.b = {r.cfg['shear']['b']}, expected {a.b}")
    check_isotropic(r)
    check_shear(r, a.b)


# ---------------------------------------------------------------- checks of one run
def check_isotropic(run):
    sigma0 = run.cfg["isotropic"]["sigma0_kPa"] * 1e3
    st = run.col("stage")
    iso = np.nonzero(st == 3)[0]
    if len(iso) == 0:
        fail("no isotropic rows")
    k = iso[-1]
    if not np.any(st[k + 1:] == 4):
        fail("the isotropic stage was not followed by shearing")
    errs = [run.col(f"sigma{i}")[k] / sigma0 - 1.0 for i in (1, 2, 3)]
    unb = run.col("unbalanced_ratio")[k]
    log(f"last isotropic row (step {int(run.col('step')[k])}): sigma1..3 = "
        + ", ".join(f"{run.col(f'sigma{i}')[k] / 1e3:.3f}" for i in (1, 2, 3))
        + f" kPa (errors " + ", ".join(f"{100 * e:+.3f} %" for e in errs) + f"; bound +-{100 * ISO_STRESS_TOL} %), "
        f"unbalanced ratio {unb:.3e} (bound {ISO_UNBALANCED_TOL:g}), porosity {run.col('porosity')[k]:.4f}, "
        f"void ratio {run.col('void_ratio')[k]:.4f}")
    bad = [f"sigma{i + 1} error {100 * e:+.3f} %" for i, e in enumerate(errs) if not abs(e) < ISO_STRESS_TOL]
    if not unb < ISO_UNBALANCED_TOL:
        bad.append(f"unbalanced ratio {unb:.3e}")
    if not run.col("Nc")[k] > 0:
        bad.append("no contacts")
    if bad:
        fail("isotropic end state: " + "; ".join(bad))
    log("PASS isotropic end state")


def shear_rows(run):
    st, e1 = run.col("stage"), run.col("eps1")
    rows = np.nonzero((st == 4) & (e1 > SHEAR_SKIP_EPS1))[0]
    eps_end = run.cfg["shear"]["eps1_end_pct"] / 100.0
    if len(rows) < 10:
        fail(f"only {len(rows)} shear rows past {100 * SHEAR_SKIP_EPS1} % axial strain")
    if not e1[rows[-1]] >= eps_end:
        fail(f"shearing ended at eps1 = {100 * e1[rows[-1]]:.3f} %, before eps1_end_pct = {100 * eps_end} %")
    return rows


def check_shear(run, b):
    sigma3 = run.cfg["isotropic"]["sigma0_kPa"] * 1e3
    rows = shear_rows(run)
    s3err = run.col("sigma3")[rows] / sigma3 - 1.0
    berr = run.col("b_measured")[rows] - b
    s1, s2, s3 = (run.col(f"sigma{i}")[rows] for i in (1, 2, 3))
    s2err = s2 / (b * s1 + (1 - b) * sigma3) - 1.0
    k3, kb = int(np.argmax(np.abs(s3err))), int(np.argmax(np.abs(berr)))
    e1 = run.col("eps1")[rows]
    log(f"b = {b}: {len(rows)} shear rows, eps1 {100 * e1[0]:.2f} .. {100 * e1[-1]:.2f} %, eta up to "
        f"{run.col('eta')[rows].max():.3f}")
    log(f"  worst sigma3 error {100 * s3err[k3]:+.3f} % at eps1 = {100 * e1[k3]:.2f} % (bound +-{100 * SIGMA3_TOL} %), "
        f"rms {100 * np.sqrt(np.mean(s3err ** 2)):.3f} %")
    log(f"  worst b error {berr[kb]:+.4f} at eps1 = {100 * e1[kb]:.2f} % (bound +-{B_TOL}), "
        f"rms {np.sqrt(np.mean(berr ** 2)):.4f}; worst sigma2 error {100 * np.abs(s2err).max():.3f} %")
    log(f"  inertial number {run.col('inertial_number')[rows].min():.2e} .. {run.col('inertial_number')[rows].max():.2e}")
    bad = []
    if not np.all(np.abs(s3err) <= SIGMA3_TOL):
        n = int(np.sum(~(np.abs(s3err) <= SIGMA3_TOL)))
        bad.append(f"sigma3 outside +-{100 * SIGMA3_TOL} % in {n} of {len(rows)} rows")
    if not np.all(np.abs(berr) <= B_TOL):
        n = int(np.sum(~(np.abs(berr) <= B_TOL)))
        bad.append(f"b outside +-{B_TOL} in {n} of {len(rows)} rows")
    if bad:
        fail("; ".join(bad))
    log(f"PASS shear servo at b = {b}")


def check_lw(run):
    st = run.col("stage")
    iso_k = np.nonzero(st == 3)[0][-1]
    rows = shear_rows(run)
    bad = []
    for label, idx, tol in (("last isotropic row", np.array([iso_k]), LW_TOL_ISO),
                            (f"shear rows past {100 * SHEAR_SKIP_EPS1} %", rows, LW_TOL_SHEAR)):
        worst = []
        for i, c in enumerate(("xx", "yy", "zz")):
            wall = run.col(f"sigma{i + 1}")[idx]
            lw = run.col(f"lw_{c}")[idx]
            rel = lw / wall - 1.0
            k = int(np.argmax(np.abs(rel)))
            worst.append(abs(rel[k]))
            log(f"{label}: lw_{c} vs sigma{i + 1}: worst {100 * rel[k]:+.4f} % (step {int(run.col('step')[idx][k])}), "
                f"mean {100 * rel.mean():+.4f} % (bound +-{100 * tol:g} %)")
            if not np.all(np.abs(rel) <= tol):
                bad.append(f"{label}: lw_{c} differs from sigma{i + 1} by up to {100 * rel[k]:+.4f} %")
        p = run.col("p")[idx]
        log(f"{label}: off-diagonal (not checked) |lw_xy|, |lw_yz|, |lw_xz| / p up to "
            + ", ".join(f"{(np.abs(run.col(f'lw_{c}')[idx]) / p).max():.2e}" for c in ("xy", "yz", "xz")))
        unb = run.col("unbalanced_ratio")[idx]
        log(f"{label}: unbalanced ratio up to {unb.max():.2e}")
    if bad:
        fail("; ".join(bad))
    log("PASS Love-Weber vs wall stress")


# ---------------------------------------------------------------- exact comparison of two runs
def same_bits(a, b):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind == "f":  # bitwise: tells -0.0 from 0.0 and compares NaNs
        return np.array_equal(np.ascontiguousarray(a).reshape(-1).view(np.uint8),
                              np.ascontiguousarray(b).reshape(-1).view(np.uint8))
    return np.array_equal(a, b)


def config_without_dir(text):
    return "\n".join(l for l in text.splitlines() if not l.startswith("dir = "))


class Diff:
    def __init__(self):
        self.errors, self.compared = [], 0

    def eq(self, what, a, b):
        self.compared += 1
        if not same_bits(a, b):
            detail = ""
            a, b = np.asarray(a), np.asarray(b)
            if a.shape == b.shape and a.dtype.kind == "f" and a.size:
                d = np.abs(a - b)
                k = int(np.argmax(d))
                detail = f" (first of {int(np.sum(a != b))} differing values: {a.flat[k]!r} vs {b.flat[k]!r})"
            elif a.shape != b.shape:
                detail = f" (shapes {a.shape} vs {b.shape})"
            self.errors.append(what + " differs" + detail)


def by_order(*keys):
    return np.lexsort(tuple(reversed(keys)))


def compare_snapshot(diff, pa, pb):
    with h5py.File(pa, "r") as a, h5py.File(pb, "r") as b:
        for k in ("step", "time", "eps1", "label"):
            diff.eq(f"{pa}: attribute {k}", np.array(a.attrs[k]), np.array(b.attrs[k]))
        ia, ib = np.argsort(a["particles/id"][()]), np.argsort(b["particles/id"][()])
        for k in a["particles"].keys():
            diff.eq(f"{os.path.basename(pa)}: particles/{k}", a["particles/" + k][()][ia], b["particles/" + k][()][ib])
        if set(a["particles"].keys()) != set(b["particles"].keys()):
            diff.errors.append(f"{pa}: particle datasets differ")
        ca = by_order(a["contacts/lo"][()], a["contacts/hi"][()])
        cb = by_order(b["contacts/lo"][()], b["contacts/hi"][()])
        for k in a["contacts"].keys():
            diff.eq(f"{os.path.basename(pa)}: contacts/{k}", a["contacts/" + k][()][ca], b["contacts/" + k][()][cb])
        if set(a["contacts"].keys()) != set(b["contacts"].keys()):
            diff.errors.append(f"{pa}: contact datasets differ")
        # the walls (the box at that step, for the viewer) and the contacts' rows into the particle
        # arrays (the XDMF line topology): the rows hold the same particles' ids in both files
        for k in sorted(set(a["walls"].keys()) | set(b["walls"].keys())):
            if k not in a["walls"] or k not in b["walls"]:
                diff.errors.append(f"{pa}: walls/{k} is in one file only")
            else:
                diff.eq(f"{os.path.basename(pa)}: walls/{k}", a["walls/" + k][()], b["walls/" + k][()])
        for x, c in ((a, ca), (b, cb)):
            pid, rows = x["particles/id"][()], x["contacts/rows"][()][c]
            if not (np.array_equal(pid[rows[:, 0]], x["contacts/lo"][()][c])
                    and np.array_equal(pid[rows[:, 1]], x["contacts/hi"][()][c])):
                diff.errors.append(f"{x.filename}: contacts/rows do not name the rows of lo and hi")
        return len(ia), len(ca)


def compare_checkpoint(diff, pa, pb):
    with h5py.File(pa, "r") as a, h5py.File(pb, "r") as b:
        for k in ("step", "time", "dt", "growth", "stage", "flags", "format", "format_version", "checksum_lo",
                  "checksum_hi"):
            diff.eq(f"{os.path.basename(pa)}: attribute {k}", np.array(a.attrs[k]), np.array(b.attrs[k]))
        ca, cb = (config_without_dir(as_str(x.attrs["config"])) for x in (a, b))
        if ca != cb:
            diff.errors.append(f"{os.path.basename(pa)}: config differs")
        for k in ("walls", "stage_state", "timeseries_bytes"):
            diff.eq(f"{os.path.basename(pa)}: {k}", a[k][()], b[k][()])
        ia, ib = np.argsort(a["particles/id"][()]), np.argsort(b["particles/id"][()])
        for k in ("id", "material", "state"):
            diff.eq(f"{os.path.basename(pa)}: particles/{k}", a["particles/" + k][()][ia], b["particles/" + k][()][ib])
        out = [len(ia)]
        for kind in ("pair", "wall"):
            ida, idb = a[f"history/{kind}_ids"][()], b[f"history/{kind}_ids"][()]
            oa, ob = by_order(ida[:, 0], ida[:, 1]), by_order(idb[:, 0], idb[:, 1])
            diff.eq(f"{os.path.basename(pa)}: history/{kind}_ids", ida[oa], idb[ob])
            diff.eq(f"{os.path.basename(pa)}: history/{kind}_values", a[f"history/{kind}_values"][()][oa],
                    b[f"history/{kind}_values"][()][ob])
            out.append(len(oa))
        return out


def compare_runs(da, db):
    """Exact (bitwise) equality of everything a finished run leaves that is physics: the whole
    time series (every column and the force PDFs, from results.h5; and timeseries.csv byte for
    byte), every snapshot (particles sorted by id: id, material, radius, x, v, w, f, row; contacts
    sorted by (lo, hi): type, fn, ft, normal, branch, rows; walls: position, velocity, normal force,
    stress, corners, faces; step, time, eps1), and the newest checkpoint,
    which both runs write at the same step (the complete restart state: particles incl. masses,
    spins, all contact histories Fs and Mr, walls, stage state, clock, time-series bytes; the
    order-independent checksum too). Rank count, code version and output.dir may differ."""
    diff = Diff()
    with h5py.File(os.path.join(da, "results.h5"), "r") as a, h5py.File(os.path.join(db, "results.h5"), "r") as b:
        for x, d in ((a, da), (b, db)):
            s = as_str(x.attrs["status"])
            if s != "complete":
                diff.errors.append(f"{d}: status '{s}'")
        for k in ("n_particles", "dt", "stage", "reduced_sample_scale"):
            diff.eq(f"results.h5 attribute {k}", np.array(a.attrs[k]), np.array(b.attrs[k]))
        ca, cb = (config_without_dir(as_str(x.attrs["config"])) for x in (a, b))
        if ca != cb:
            diff.errors.append("results.h5: the configs differ (besides output.dir)")
    ta, tb = timeseries(da), timeseries(db)
    ka, kb = set(ta), set(tb)
    if ka != kb:
        diff.errors.append(f"time-series datasets differ: {sorted(ka ^ kb)}")
    for k in sorted(ka & kb):
        diff.eq(f"timeseries/{k}", ta[k], tb[k])
    nrows = len(ta["step"])
    ncols = len(ka)
    if not filecmp.cmp(os.path.join(da, "timeseries.csv"), os.path.join(db, "timeseries.csv"), shallow=False):
        diff.errors.append("timeseries.csv differs")
    sa, sb = snapshot_names(da), snapshot_names(db)
    if sa != sb or not sa:
        diff.errors.append(f"snapshot files differ: {sa} vs {sb}")
    snap_counts = {}
    for s in sorted(set(sa) & set(sb)):
        snap_counts[s] = compare_snapshot(diff, os.path.join(da, "snapshots", s), os.path.join(db, "snapshots", s))
    ka, kb = newest_checkpoint(da), newest_checkpoint(db)
    if os.path.basename(ka) != os.path.basename(kb):
        diff.errors.append(f"newest checkpoints are at different steps: {os.path.basename(ka)} vs {os.path.basename(kb)}")
        ck = None
    else:
        ck = compare_checkpoint(diff, ka, kb)
    log(f"compared {db} with {da}: {nrows} rows x {ncols} time-series datasets, snapshots "
        + ", ".join(f"{s} ({n} particles, {c} contacts)" for s, (n, c) in snap_counts.items())
        + (f", checkpoint {os.path.basename(ka)} ({ck[0]} particles, {ck[1]} pair and {ck[2]} wall histories)"
           if ck else "") + f": {diff.compared} arrays/attributes compared bit for bit")
    if diff.errors:
        for e in diff.errors[:40]:
            log("  " + e)
        fail(f"{len(diff.errors)} differences between {da} and {db}")
    log("PASS bit-identical")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--exe", required=True)
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--config", required=True)
    ap.add_argument("--out", required=True, help="root folder of the runs")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("ref")
    sub.add_parser("halt-shear")
    p = sub.add_parser("restart")
    p.add_argument("--np", type=int, required=True)
    p = sub.add_parser("shear-b")
    p.add_argument("--b", type=float, required=True)
    p = sub.add_parser("check-isotropic")
    p.add_argument("--run", default="ref")
    p = sub.add_parser("check-shear")
    p.add_argument("--run", default="ref")
    p.add_argument("--b", type=float, required=True)
    p = sub.add_parser("compare", help="compare two finished runs bit for bit")
    p.add_argument("a")
    p.add_argument("b")
    p = sub.add_parser("check-lw")
    p.add_argument("--run", default="ref")
    a = ap.parse_args()
    ctx = Ctx(a)
    if a.cmd == "ref":
        cmd_ref(ctx, a)
    elif a.cmd == "halt-shear":
        cmd_halt_shear(ctx, a)
    elif a.cmd == "restart":
        cmd_restart(ctx, a)
    elif a.cmd == "shear-b":
        cmd_shear_b(ctx, a)
    elif a.cmd == "check-isotropic":
        check_isotropic(Run(ctx.dir(a.run)))
    elif a.cmd == "check-shear":
        check_shear(Run(ctx.dir(a.run)), a.b)
    elif a.cmd == "compare":
        compare_runs(ctx.dir(a.a), ctx.dir(a.b))
    elif a.cmd == "check-lw":
        check_lw(Run(ctx.dir(a.run)))


if __name__ == "__main__":
    main()
