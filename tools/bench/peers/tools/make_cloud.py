#!/usr/bin/env python3
"""Loose random cloud of non-overlapping spheres in a box (random sequential
addition on a cell grid), written as a LAMMPS/LIGGGHTS 'sphere' data file.

Pure Python, deterministic (seeded). Written from scratch for the peer
benchmarks; no third-party code.

usage: make_cloud.py OUT.data [N] [seed]
       make_cloud.py OUT.data mix [seed]
Box, PSD and density are the benchmark constants below. "mix" is the 30 % rubber
mixture workload of the performance issue: Table 1's RC 30 % counts (18,995 sand +
631 rubber) with the sand at the paper's 1.02-1.90 mm and the rubber at 4-5 mm, both
divided by the growth factor of the standard workload (1.52), so the size ratio after
the radius growth is the paper's (~3). Rubber is placed first (largest first).
"""
import math
import random
import sys

LX, LY, LZ = 0.080, 0.0391, 0.0391     # m, specimen box
DMIN, DMAX = 0.8e-3, 1.2e-3            # m, initial (pre-growth) diameters
GROWTH = 1.52                          # ~ final / initial diameter of the standard workload
MIX_SAND = (18995, 1.02e-3 / GROWTH, 1.90e-3 / GROWTH)   # count, d_min, d_max (pre-growth)
MIX_RUBBER = (631, 4.0e-3 / GROWTH, 5.0e-3 / GROWTH)
RHO = 2620.0                           # kg/m^3


def main():
    out = sys.argv[1]
    mix = len(sys.argv) > 2 and sys.argv[2] == "mix"
    n = (MIX_SAND[0] + MIX_RUBBER[0]) if mix else (int(sys.argv[2]) if len(sys.argv) > 2 else 40000)
    seed = int(sys.argv[3]) if len(sys.argv) > 3 else 20240613
    rng = random.Random(seed)
    # diameters drawn up front, largest first (rubber, then sand) for the mixture
    if mix:
        ds = [rng.uniform(MIX_RUBBER[1], MIX_RUBBER[2]) for _ in range(MIX_RUBBER[0])]
        ds += [rng.uniform(MIX_SAND[1], MIX_SAND[2]) for _ in range(MIX_SAND[0])]
    else:
        ds = [rng.uniform(DMIN, DMAX) for _ in range(n)]
    cell = max(ds)
    nx, ny, nz = (int(LX / cell), int(LY / cell), int(LZ / cell))
    cx, cy, cz = LX / nx, LY / ny, LZ / nz
    grid = {}
    pts = []
    tries = 0
    while len(pts) < n:
        d = ds[len(pts)]
        r = 0.5 * d
        for _ in range(10000):
            tries += 1
            x = rng.uniform(r, LX - r)
            y = rng.uniform(r, LY - r)
            z = rng.uniform(r, LZ - r)
            i, j, k = int(x / cx), int(y / cy), int(z / cz)
            ok = True
            for a in range(i - 1, i + 2):
                for b in range(j - 1, j + 2):
                    for c in range(k - 1, k + 2):
                        for q in grid.get((a, b, c), ()):
                            px, py, pz, pr = pts[q]
                            s = pr + r
                            if (px - x) ** 2 + (py - y) ** 2 + (pz - z) ** 2 < s * s:
                                ok = False
                                break
                        if not ok:
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                grid.setdefault((i, j, k), []).append(len(pts))
                pts.append((x, y, z, r))
                break
        else:
            sys.exit("could not place particle %d" % len(pts))
    vs = sum(4.0 / 3.0 * math.pi * p[3] ** 3 for p in pts)
    sys.stderr.write("placed %d spheres in %d tries, solid fraction %.4f\n"
                     % (n, tries, vs / (LX * LY * LZ)))
    with open(out, "w") as f:
        f.write("loose cloud, seed %d\n\n%d atoms\n1 atom types\n\n" % (seed, n))
        # simulation box 2 mm larger than the walled specimen on every side;
        # the walls (defined in the input scripts) sit at 0..L
        m = 0.002
        f.write("%.6g %.6g xlo xhi\n%.6g %.6g ylo yhi\n%.6g %.6g zlo zhi\n\n"
                % (-m, LX + m, -m, LY + m, -m, LZ + m))
        f.write("Atoms\n\n")
        for m, (x, y, z, r) in enumerate(pts, 1):
            f.write("%d 1 %.9e %.1f %.9e %.9e %.9e\n" % (m, 2 * r, RHO, x, y, z))


if __name__ == "__main__":
    main()
