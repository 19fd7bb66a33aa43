#!/usr/bin/python3
"""The generator's lab protocol reaches the simulations (issue 7 item 6, "what can my data
identify"): `dem_calibrate --synthesize` with a strain-rate column, a second slenderness and an
isotropic test. Checks the manifest it writes (columns, blank cells, ISO rows), that the dataset
reads back (--check), and, from the cached simulation results, that the fast test sheared at a
higher inertial number than the slow one at the same stress and that the H/D 1 specimen holds
about half the particles of the H/D 2 one. Then `synthesize.specimens = 3` without noise: the
truth file lists three sample seeds, three specimens of the one test ran, and the written curve is
their mean on the first specimen's strain grid. Fails on any of these.

  synth_protocol.py --exe build/bin/dem_calibrate --config tests/calibration/undeclared_tiny.toml --work DIR
"""
import argparse
import csv
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from undeclared_effect import set_keys  # noqa: E402  (the study's own SECTION.KEY=VALUE setter)
from calib_cache import cached_results  # noqa: E402

ROWS = "[[50.0,70.0,0.1,2.0],[50.0,70.0,0.4,0.0],[50.0,70.0,0.1,1.0]]"
ISO = "[[70.0,25.0,50.0,100.0]]"


def fail(msg):
    sys.exit("FAIL: " + msg)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--exe", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    cfg = os.path.join(a.work, "synth.toml")
    with open(cfg, "w") as f:
        f.write(set_keys(open(a.config).read(), [f"synthesize.tests={ROWS}", f"synthesize.iso_tests={ISO}"]))
    cache, data = os.path.join(a.work, "cache"), os.path.join(a.work, "data")
    env = dict(os.environ, DEM_CALIB_CACHE=cache)
    r = subprocess.run([a.exe, "--synthesize", "--config", cfg, "--out", data,
                        "--truth", os.path.join(a.work, "truth.json"), "--quiet"], env=env, text=True,
                       capture_output=True)
    if r.returncode != 0:
        fail(f"--synthesize exit {r.returncode}: {r.stderr[-2000:]}")
    rows = list(csv.DictReader(open(os.path.join(data, "tests.csv"))))
    print("manifest:", rows)
    if len(rows) != 4:
        fail(f"{len(rows)} manifest rows, want 3 TC + 1 ISO")
    for col in ("strain_rate_pct_per_min", "H_over_D", "test_type"):
        if col not in rows[0]:
            fail(f"manifest has no column {col}")
    want = [("TC", "0.1", "2"), ("TC", "0.4", ""), ("TC", "0.1", "1"), ("ISO", "", "")]
    got = [(x["test_type"], x["strain_rate_pct_per_min"], x["H_over_D"]) for x in rows]
    if got != want:
        fail(f"manifest rows (type, rate, H/D) {got}, want {want}")
    iso = open(os.path.join(data, rows[3]["file"])).readline().strip()
    if iso != "p_kPa,void_ratio":
        fail(f"isotropic test file header {iso!r}")
    r = subprocess.run([a.exe, "--check", "--data", data], text=True, capture_output=True)
    print(r.stdout)
    if r.returncode != 0 or "rate 0.4" not in r.stdout or "H/D 1" not in r.stdout or " ISO " not in r.stdout:
        fail(f"--check of the synthetic folder: exit {r.returncode}\n{r.stdout}{r.stderr}")
    shear = [h for _, h, _ in cached_results(cache) if h.get("kind") == "shear"]
    if len(shear) != 3:
        fail(f"{len(shear)} shear results in the cache, want 3")
    by_n = sorted(shear, key=lambda h: int(h["n_particles"]))
    small, big = int(by_n[0]["n_particles"]), int(by_n[-1]["n_particles"])
    print("shear runs (n_particles, mean inertial number):",
          [(h["n_particles"], h["inertial_number"]) for h in by_n])
    if not 0.35 < small / big < 0.65:
        fail(f"H/D 1 specimen has {small} particles against {big} at H/D 2: want about half")
    full = [h for h in by_n if int(h["n_particles"]) > 0.8 * big]
    inertial = sorted(float(h["inertial_number"]) for h in full)
    if len(inertial) != 2 or not inertial[1] > 2.0 * inertial[0]:
        fail(f"mean inertial numbers of the two H/D 2 tests {inertial}: the 4x faster one must shear faster")
    specimens(a)
    print("PASS")


def interp(x, y, xq):
    if xq <= x[0]:
        return y[0]
    if xq >= x[-1]:
        return y[-1]
    for i in range(1, len(x)):
        if x[i] >= xq:
            t = (xq - x[i - 1]) / (x[i] - x[i - 1]) if x[i] > x[i - 1] else 1.0
            return y[i - 1] + t * (y[i] - y[i - 1])
    return y[-1]


def specimens(a):
    """Each synthetic test the mean of three specimens (no measurement noise)."""
    cfg = os.path.join(a.work, "synth3.toml")
    with open(cfg, "w") as f:
        f.write(set_keys(open(a.config).read(), ["synthesize.tests=[[50.0,70.0]]", "synthesize.specimens=3",
                                                 "synthesize.noise_q=0.0", "synthesize.noise_v_pct=0.0"]))
    cache, data = os.path.join(a.work, "cache3"), os.path.join(a.work, "data3")
    truth = os.path.join(a.work, "truth3.json")
    r = subprocess.run([a.exe, "--synthesize", "--config", cfg, "--out", data, "--truth", truth, "--quiet"],
                       env=dict(os.environ, DEM_CALIB_CACHE=cache), text=True, capture_output=True)
    if r.returncode != 0:
        fail(f"--synthesize with 3 specimens: exit {r.returncode}: {r.stderr[-2000:]}")
    seeds = json.load(open(truth)).get("sample_seeds")
    print("sample seeds:", seeds)
    if seeds is None or len(seeds) != 3 or len(set(seeds)) != 3 or min(seeds) < 1000:
        fail(f"truth file sample_seeds {seeds}: want three distinct seeds, none a loop seed")
    runs = [rows for _, h, rows in cached_results(cache) if h.get("kind") == "shear"]
    if len(runs) != 3:
        fail(f"{len(runs)} shear results in the cache, want the 3 specimens")
    lab = [[float(c) for c in line.split(",")] for line in open(os.path.join(data, "S01.csv")).readlines()[1:]]
    x = [row[0] for row in lab]
    first = [rr for rr in runs if len(rr) == len(x) and all(abs(p[0] - q) <= 1e-6 * max(1.0, abs(q)) for p, q in zip(rr, x))]
    if not first:
        fail("the written strain grid is none of the specimens' grids")
    curves = [([p[0] for p in rr], [p[1] for p in rr], [p[2] for p in rr]) for rr in runs]
    spread = max(abs(interp(c[0], c[1], x[-1]) - interp(curves[0][0], curves[0][1], x[-1])) for c in curves)
    if not spread > 1e-3:
        fail(f"the three specimens end at the same q/sigma3 (spread {spread}): the seeds did not differ")
    worst = 0.0
    for xi, v, q in ((row[0], row[1], row[2]) for row in lab):
        mq = sum(interp(c[0], c[1], xi) for c in curves) / 3 * 50.0
        mv = sum(interp(c[0], c[2], xi) for c in curves) / 3
        worst = max(worst, abs(q - mq) / max(1.0, abs(mq)), abs(v - mv) / max(1.0, abs(mv)))
    print(f"specimen spread of q/sigma3 at the last strain {spread:.4f}; written curve against the mean: {worst:.2e}")
    if worst > 1e-6:
        fail(f"the written curve is not the mean of the three specimens (worst relative difference {worst:.3e})")


if __name__ == "__main__":
    main()
