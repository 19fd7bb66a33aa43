#!/usr/bin/python3
"""Coordination numbers of prepared samples under the definitions in use (the paper's Zm of
eq 10, with and without wall contacts, rattlers removed, contacts above an overlap threshold), and
Zm in the first steps of shearing, to trace a difference in the coordination number at the start of
shearing to its definition or to the state.

usage: /usr/bin/python3 tools/coordination.py SWEEPDIR [--out FILE.md]

Reads SWEEPDIR/_prep/*/sample.h5 (the prepared samples: particles and the contact histories, i.e. the
contacts with overlap at the end of the isotropic compression) and, for the shearing, the time
series of the b = 0 test of each preparation (SWEEPDIR/<test>/timeseries.csv, column Zm).
"""
import argparse
import glob
import os
import sys

import h5py
import numpy as np

from demtools.readers import SHEAR_STAGE, config, read_preparations, timeseries_csv
from demtools.report import emit


def zm_of(a, b, n, mask):
    """Zm of eq 10, (2 Nc - N1) / (Nb - N1 - N0), over the contacts in mask; and 2 Nc / Nb, N0, N1."""
    c = np.bincount(a[mask], minlength=n) + np.bincount(b[mask], minlength=n)
    nc, n0, n1 = int(mask.sum()), int((c == 0).sum()), int((c == 1).sum())
    return (2 * nc - n1) / (n - n0 - n1), 2 * nc / n, n0, n1, c


def without_rattlers(a, b, n, k_min=4):
    """Mean contacts per particle once the particles with fewer than k_min contacts are removed,
    repeatedly (a removed particle's contacts go with it); and the fraction removed."""
    keep = np.ones(n, bool)
    m = np.ones(len(a), bool)
    while True:
        c = np.bincount(a[m], minlength=n) + np.bincount(b[m], minlength=n)
        k = keep & (c >= k_min)
        if (k == keep).all():
            break
        keep = k
        m = keep[a] & keep[b]
    return 2 * m.sum() / max(keep.sum(), 1), 1 - keep.mean()


def sample_row(path):
    with h5py.File(path, "r") as f:
        cfg = config(f.attrs)
        ids = f["particles/id"][:]
        st = f["particles/state"][:]  # radius0, mass, inertia, x, v, w
        pairs = f["history/pair_ids"][:]
        walls = f["history/wall_ids"][:]
    n = len(ids)
    pos = {int(i): k for k, i in enumerate(ids)}
    a = np.array([pos[int(i)] for i in pairs[:, 0]], dtype=np.int64)
    b = np.array([pos[int(i)] for i in pairs[:, 1]], dtype=np.int64)
    R, x = st[:, 0], st[:, 3:6]
    overlap = (R[a] + R[b] - np.linalg.norm(x[b] - x[a], axis=1)) / np.minimum(R[a], R[b])
    allc = np.ones(len(a), bool)
    zm, z, n0, n1, c = zm_of(a, b, n, allc)
    cw = c + np.bincount(np.array([pos[int(i)] for i in walls[:, 0]], dtype=np.int64), minlength=n)
    zr, fr = without_rattlers(a, b, n)
    return {
        "RC_pct": float(cfg["sample"]["rubber_content_pct"]),
        "sigma3_kPa": float(cfg["isotropic"]["sigma0_kPa"]),
        "mu_ss_isotropic": float(cfg["isotropic"]["mu_ss"]),
        "particles": n, "pp_contacts": len(a), "wall_contacts": len(walls),
        "Zm_eq10": zm, "Z_2Nc_over_Nb": z, "N0_frac": n0 / n, "N1_frac": n1 / n,
        "Z_with_walls": float(np.mean(cw)), "Z_without_rattlers": zr, "rattler_frac": fr,
        "Zm_overlap_gt_1e-3": zm_of(a, b, n, overlap > 1e-3)[0],
        "Zm_overlap_gt_1e-2": zm_of(a, b, n, overlap > 1e-2)[0],
    }


def shearing_zm(sweep, prep_key, preps):
    """Zm at eps1 = 0, 0.1, 0.5, 1, 5 % from the time series of the preparation's b = 0 test (or its first)."""
    tests = sorted(t for t, k in preps.items() if k == prep_key)
    pick = [t for t in tests if t.endswith("-b0.0")] or tests
    if not pick:
        return {}
    p = os.path.join(sweep, pick[0], "timeseries.csv")
    if not os.path.exists(p):
        return {}
    c = timeseries_csv(p)
    sh = c["stage"] == SHEAR_STAGE
    if not sh.any():  # not sheared yet
        return {}
    eps1, zm = 100 * c["eps1_frac"][sh], c["Zm"][sh]
    out = {"test": pick[0]}
    for e in (0.0, 0.1, 0.5, 1.0, 5.0):
        out[f"Zm_at_{e:g}"] = float(zm[np.argmin(np.abs(eps1 - e))])
    return out


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep")
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    preps = read_preparations(a.sweep)
    rows = []
    for s in sorted(glob.glob(os.path.join(a.sweep, "_prep", "*", "sample.h5"))):
        r = sample_row(s)
        r.update(shearing_zm(a.sweep, os.path.basename(os.path.dirname(s)), preps))
        rows.append(r)
    if not rows:
        sys.exit(f"{a.sweep}: no _prep/*/sample.h5")
    rows.sort(key=lambda r: (r["sigma3_kPa"], r["RC_pct"], r["mu_ss_isotropic"]))
    L = ["| RC [%] | σ3 [kPa] | μss in the isotropic stage | particles | Zm (eq 10) | 2Nc/Nb | N0 / Nb | N1 / Nb | with wall contacts | "
         "rattlers (< 4 contacts) removed | Zm, overlap > 1e-3 R | Zm, overlap > 1e-2 R | Zm while shearing at ε1 = 0 / 0.1 / 0.5 / 1 / 5 % |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        sh = " / ".join(f"{r[k]:.2f}" for k in ("Zm_at_0", "Zm_at_0.1", "Zm_at_0.5", "Zm_at_1", "Zm_at_5") if k in r)
        L.append(f"| {r['RC_pct']:g} | {r['sigma3_kPa']:g} | {r['mu_ss_isotropic']:g} | {r['particles']} | {r['Zm_eq10']:.2f} | "
                 f"{r['Z_2Nc_over_Nb']:.2f} | {r['N0_frac']:.3f} | {r['N1_frac']:.4f} | {r['Z_with_walls']:.2f} | "
                 f"{r['Z_without_rattlers']:.2f} ({100 * r['rattler_frac']:.1f} % removed) | "
                 f"{r['Zm_overlap_gt_1e-3']:.2f} | {r['Zm_overlap_gt_1e-2']:.2f} | {sh} |")
    return emit(L, a.out)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
