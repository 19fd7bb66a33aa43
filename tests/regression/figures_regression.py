#!/usr/bin/python3
"""Regression test of tools/figures.py on a real (tiny) sweep (issue 5, task 5).

Runs three tiny true triaxial tests (tests/regression/figures_tiny.toml: pure sand, ~1,150
particles, 1 % axial strain) with b = 0, 0.5 (on 2 ranks) and 1, adds two decoys to the sweep
folder (a duplicate of the b = 0 test and a copy without shearing rows), runs tools/figures.py on
the sweep and checks the DATA behind the figures against the time series in each results.h5:
  - tests.csv: every test listed, the three real ones plotted, the decoys skipped with a note;
  - fig05/06a: phi_p = max(phi_m_deg) over the shearing rows of each test; fig06b = phi_p/phi_p(b=0);
  - fig04/07a/11/13a: one series per b, as many points as shearing rows, values equal to the h5;
  - fig07b/13b/16: only the b = 0 and b = 1 tests; fig08/10 note that there is no rubber;
  - fig14: max(fabric_strong_dev); fig17: mean_fn of the last shearing row;
  - fig15: the last row's fn PDF per test, sum(pdf dx) + overflow = 1, the Python refit of eq 17
    equal to the C++ fit in the time series;
  - every PNG written (a PNG signature, not empty).
Exit status 0 when all checks pass; every failed check is printed.

usage: figures_regression.py --dem BIN --mpiexec MPIEXEC --config TOML --figures FIGURES_PY --work DIR
                             [--reuse-runs]
"""
import argparse
import csv
import math
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
from demtools.readers import timeseries  # noqa: E402

B_VALUES = (0.0, 0.5, 1.0)
FAILURES = []


def check(cond, msg):
    if not cond:
        FAILURES.append(msg)
        print("FAIL: " + msg)
    return cond


def close(a, b, rel=1e-12):
    return abs(a - b) <= rel * max(abs(a), abs(b), 1e-300)


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def fl(s):
    return float(s) if s not in ("", "nan") else float("nan")


def shear_rows(h5):
    sh = timeseries(h5, stage=4)
    return {k: v for k, v in sh.items() if v.ndim == 1}, sh["pdf_fn"]


def run_tests(a, sweep):
    os.makedirs(sweep, exist_ok=True)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    for b in B_VALUES:
        out = os.path.join(sweep, f"b{b:g}")
        cmd = [a.dem, a.config, "--overwrite", "--set", f"shear.b={b}", "--set", f"output.dir={out}"]
        if b == 0.5:
            cmd = [a.mpiexec, "--oversubscribe", "-n", "2"] + cmd  # one test through the MPI output path
        print("$ " + " ".join(cmd), flush=True)
        r = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        print("\n".join(r.stdout.strip().splitlines()[-3:]))
        if r.returncode != 0:
            print(r.stdout)
            sys.exit(f"dem_triaxial failed for b = {b} (exit {r.returncode})")
    # decoys: a duplicate (same RC, b, sigma3) and a test without shearing rows
    dup = os.path.join(sweep, "zz_duplicate_b0")
    os.makedirs(dup, exist_ok=True)
    shutil.copy(os.path.join(sweep, "b0", "results.h5"), os.path.join(dup, "results.h5"))
    iso = os.path.join(sweep, "isotropic_only")
    os.makedirs(iso, exist_ok=True)
    shutil.copy(os.path.join(sweep, "b0", "results.h5"), os.path.join(iso, "results.h5"))
    with h5py.File(os.path.join(iso, "results.h5"), "r+") as f:
        st = f["timeseries/stage"]
        st[...] = np.minimum(st[()], 3.0)
        f.attrs["status"] = "halted"
    os.makedirs(os.path.join(sweep, "not_a_test"), exist_ok=True)  # a folder without results.h5


def main(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("--dem", required=True)
    ap.add_argument("--mpiexec", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--figures", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--reuse-runs", action="store_true", help="keep the sweep of a previous call (developers)")
    a = ap.parse_args(argv[1:])
    sweep = os.path.join(a.work, "sweep")
    figs = os.path.join(a.work, "figures")
    if not (a.reuse_runs and os.path.isdir(sweep)):
        shutil.rmtree(a.work, ignore_errors=True)
        run_tests(a, sweep)
    shutil.rmtree(figs, ignore_errors=True)

    r = subprocess.run([sys.executable, a.figures, sweep, figs], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True)
    print(r.stdout)
    check(r.returncode == 0, f"figures.py exit status {r.returncode}")

    data = {b: shear_rows(os.path.join(sweep, f"b{b:g}", "results.h5")) for b in B_VALUES}
    for b, (cols, _) in data.items():
        check(len(cols["eps1"]) >= 10, f"b = {b}: {len(cols['eps1'])} shearing rows, expected >= 10")

    # ---- tests.csv
    tests = {row["test"]: row for row in read_csv(os.path.join(figs, "tests.csv"))}
    check(set(tests) == {"b0", "b0.5", "b1", "zz_duplicate_b0", "isotropic_only"}, f"tests.csv lists {sorted(tests)}")
    for b in B_VALUES:
        t = tests.get(f"b{b:g}", {})
        check(t.get("plotted") == "1", f"b{b:g} not plotted")
        check(fl(t.get("b", "nan")) == b and fl(t.get("RC_pct", "nan")) == 0.0 and fl(t.get("sigma3_kPa", "nan")) == 100.0,
              f"b{b:g}: parameters from the config {t.get('RC_pct')}, {t.get('b')}, {t.get('sigma3_kPa')}")
        check(int(t.get("shear_rows", -1)) == len(data[b][0]["eps1"]), f"b{b:g}: shear_rows")
        check(abs(fl(t.get("b_measured_median", "nan")) - b) < 0.05, f"b{b:g}: measured b {t.get('b_measured_median')}")
    check(tests.get("zz_duplicate_b0", {}).get("plotted") == "0" and "duplicate" in tests.get("zz_duplicate_b0", {}).get("notes", ""),
          "the duplicate test must be skipped with a note")
    check(tests.get("isotropic_only", {}).get("plotted") == "0" and "no shearing rows" in tests.get("isotropic_only", {}).get("notes", ""),
          "the test without shearing rows must be skipped with a note")

    # ---- index.csv and the PNGs
    expected = ["fig04_eta_s100", "fig05_phip_vs_RC", "fig06a_phip_vs_b_s100", "fig06b_phip_norm_vs_b_s100",
                "fig07a_Zm_by_b_s100", "fig07b_Zm_by_RC_s100", "fig08_Zss_Zrs_Zrr_by_b_s100",
                "fig09_Zss_Zrs_Zrr_by_RC_s100", "fig10_strong_ratio_by_b_s100", "fig11_fabric_strong_by_b_s100",
                "fig12_fabric_strong_by_RC_s100", "fig13a_fabric_strong_dev_by_b_s100",
                "fig13b_fabric_strong_dev_by_RC_s100", "fig14_peak_fabric_strong_dev_vs_b_s100",
                "fig15_pdf_fn_by_b_s100", "fig16_pdf_fn_by_RC_s100", "fig17_mean_fn_vs_b_s100"]
    index = {row["figure"]: row for row in read_csv(os.path.join(figs, "index.csv"))}
    check(sorted(index) == sorted(expected), f"figures {sorted(index)}")
    for name in expected:
        png = os.path.join(figs, name + ".png")
        ok = os.path.isfile(png) and os.path.getsize(png) > 5000
        if ok:
            with open(png, "rb") as fh:
                ok = fh.read(8) == b"\x89PNG\r\n\x1a\n"
        check(ok, f"{png}: not a PNG")
        check(os.path.isfile(os.path.join(figs, name + ".csv")), f"{name}.csv missing")
    n_series = {"fig04_eta_s100": 3, "fig07a_Zm_by_b_s100": 3, "fig07b_Zm_by_RC_s100": 2, "fig11_fabric_strong_by_b_s100": 3,
                "fig13b_fabric_strong_dev_by_RC_s100": 2, "fig15_pdf_fn_by_b_s100": 3, "fig16_pdf_fn_by_RC_s100": 2,
                "fig05_phip_vs_RC": 1, "fig06a_phip_vs_b_s100": 1, "fig14_peak_fabric_strong_dev_vs_b_s100": 1,
                "fig17_mean_fn_vs_b_s100": 1}
    for name, n in n_series.items():
        check(int(index.get(name, {}).get("series", -1)) == n, f"{name}: {index.get(name, {}).get('series')} series, expected {n}")
    check("no rubber" in index.get("fig08_Zss_Zrs_Zrr_by_b_s100", {}).get("notes", ""), "fig08 must note the missing rubber")
    check("one rubber content only" in index.get("fig16_pdf_fn_by_RC_s100", {}).get("notes", ""),
          "fig16 must note the single RC")

    def rows_of(name):
        return read_csv(os.path.join(figs, name + ".csv"))

    # ---- peak friction angle, eq 9: phi_p = max phi_m over the shearing rows
    phip = {b: float(np.max(data[b][0]["phi_m_deg"])) for b in B_VALUES}
    r6 = {fl(r["b"]): r for r in rows_of("fig06a_phip_vs_b_s100")}
    check(sorted(r6) == list(B_VALUES), f"fig06a b values {sorted(r6)}")
    for b in B_VALUES:
        if b in r6:
            check(fl(r6[b]["phi_p_deg"]) == phip[b], f"fig06a b = {b}: {r6[b]['phi_p_deg']} != max(phi_m_deg) {phip[b]}")
            k = int(np.argmax(data[b][0]["phi_m_deg"]))
            check(close(fl(r6[b]["eps1_at_peak_pct"]), 100 * data[b][0]["eps1"][k]), f"fig06a b = {b}: eps1 at peak")
    r5 = rows_of("fig05_phip_vs_RC")
    check(len(r5) == 1 and fl(r5[0]["b"]) == 0.0 and fl(r5[0]["RC_pct"]) == 0.0 and fl(r5[0]["phi_p_deg"]) == phip[0.0],
          f"fig05: {r5}")
    for r in rows_of("fig06b_phip_norm_vs_b_s100"):
        b = fl(r["b"])
        check(close(fl(r["phi_p_ratio"]), phip[b] / phip[0.0]), f"fig06b b = {b}: ratio {r['phi_p_ratio']}")

    # ---- time-series figures: one series per b, every shearing row, values from the h5
    for name, cols in (("fig04_eta_s100", ["eta"]), ("fig07a_Zm_by_b_s100", ["Zm"]),
                       ("fig11_fabric_strong_by_b_s100", ["fabric_strong_1", "fabric_strong_2", "fabric_strong_3"]),
                       ("fig13a_fabric_strong_dev_by_b_s100", ["fabric_strong_dev"]),
                       ("fig10_strong_ratio_by_b_s100", ["strong_ratio", "strong_ratio_ss"])):
        rows = rows_of(name)
        for b in B_VALUES:
            sub = [r for r in rows if fl(r["b"]) == b]
            ref = data[b][0]
            if not check(len(sub) == len(ref["eps1"]), f"{name} b = {b}: {len(sub)} points, expected {len(ref['eps1'])}"):
                continue
            check(all(fl(r["eps1_pct"]) == 100 * e for r, e in zip(sub, ref["eps1"])), f"{name} b = {b}: eps1_pct")
            for c in cols:
                check(all(fl(r[c]) == v for r, v in zip(sub, ref[c])), f"{name} b = {b}: column {c} differs from the h5")
    check(all(math.isnan(fl(r["strong_ratio_rs"])) for r in rows_of("fig10_strong_ratio_by_b_s100")),
          "fig10: strong_ratio_rs must be blank without r-s contacts")
    for name in ("fig07b_Zm_by_RC_s100", "fig13b_fabric_strong_dev_by_RC_s100"):
        check({fl(r["b"]) for r in rows_of(name)} == {0.0, 1.0}, f"{name}: only b = 0 and b = 1")

    # ---- peak strong deviatoric fabric, mean normal force at the end
    for r in rows_of("fig14_peak_fabric_strong_dev_vs_b_s100"):
        b = fl(r["b"])
        check(fl(r["peak_fabric_strong_dev"]) == float(np.max(data[b][0]["fabric_strong_dev"])), f"fig14 b = {b}")
    for r in rows_of("fig17_mean_fn_vs_b_s100"):
        b = fl(r["b"])
        check(fl(r["mean_fn_N"]) == float(data[b][0]["mean_fn"][-1]), f"fig17 b = {b}")
        check(close(fl(r["eps1_end_pct"]), 100 * data[b][0]["eps1"][-1]), f"fig17 b = {b}: eps1 at the end")

    # ---- fn PDFs (paper Fig 15): last shearing row, normalised, eq 17 refit = C++ fit
    rows = rows_of("fig15_pdf_fn_by_b_s100")
    for b in B_VALUES:
        sub = [r for r in rows if fl(r["b"]) == b]
        cols, pdf = data[b]
        if not check(len(sub) == pdf.shape[1] == 60, f"fig15 b = {b}: {len(sub)} bins"):
            continue
        dx = fl(sub[0]["dx"])
        check(close(dx, 0.1), f"fig15 b = {b}: dx {dx}")
        check(all(close(fl(r["x"]), (k + 0.5) * dx) for k, r in enumerate(sub)), f"fig15 b = {b}: bin centres")
        check(all(fl(r["pdf"]) == v for r, v in zip(sub, pdf[-1])), f"fig15 b = {b}: pdf differs from the last row")
        total = sum(fl(r["pdf"]) * dx for r in sub) + fl(sub[0]["overflow"])
        check(abs(total - 1.0) < 1e-9, f"fig15 b = {b}: sum(pdf dx) + overflow = {total!r}")
        check(fl(sub[0]["overflow"]) == float(cols["pdf_fn_overflow"][-1]), f"fig15 b = {b}: overflow")
        for p in ("A", "B", "kA", "kB"):
            cpp, py = fl(sub[0]["fit_" + p]), fl(sub[0][f"fit_{p}_py"])
            check(cpp == float(cols["pdf_fit_" + p][-1]), f"fig15 b = {b}: fit_{p} differs from the time series")
            check(close(cpp, py, 1e-9), f"fig15 b = {b}: eq 17 {p}: C++ {cpp} vs Python {py}")
        check(fl(sub[0]["fit_A"]) > 0, f"fig15 b = {b}: A = {sub[0]['fit_A']} (the strong tail must decay)")
        check(close(fl(sub[0]["mean_fn_N"]), float(cols["mean_fn"][-1])), f"fig15 b = {b}: mean_fn")
    check({fl(r["b"]) for r in rows_of("fig16_pdf_fn_by_RC_s100")} == {0.0, 1.0}, "fig16: only b = 0 and b = 1")

    print(f"{len(FAILURES)} failed check(s)" if FAILURES else "all checks passed")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
