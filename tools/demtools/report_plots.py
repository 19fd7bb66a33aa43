"""Figures of a dem_calibrate report folder (issue 7): measured vs simulated curves before and after,
residual structure, ranking of the candidate effects. Called by dem_calibrate after the report is
written; can be re-run by hand:  /usr/bin/python3 tools/calib_report.py REPORT_DIR

Reads REPORT_DIR/curves.csv, residuals.csv, report.json; writes curves_base.png, curves_final.png,
residuals.png, candidates.png (the files report.md links). Exit code 2 when REPORT_DIR is not a
report folder (a file missing or unreadable), with a message naming it."""
import argparse
import json
import math
import os
import re
import subprocess
from collections import defaultdict

from demtools.readers import read_csv

REPORT_FILES = ("report.json", "curves.csv", "residuals.csv")


def code_version():
    """'<project version> (<git describe>)', as the solver's code_version: the project() VERSION of
    the CMakeLists.txt next to tools/, and git describe of that checkout."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # the repository
    version = "unknown"
    try:
        with open(os.path.join(root, "CMakeLists.txt")) as f:
            m = re.search(r"project\(\s*\w+\s+VERSION\s+([0-9.]+)", f.read())
            if m:
                version = m.group(1)
    except OSError:
        pass
    try:
        git = subprocess.run(["git", "describe", "--always", "--dirty", "--tags"], cwd=root, stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, text=True, check=True).stdout.strip() or "unknown"
    except (OSError, subprocess.CalledProcessError):
        git = "unknown"
    return f"{version} ({git})"


def curves_figure(rows, model, out, title):
    tests = []
    for r in rows:
        if r["model"] == model and r["test_id"] not in tests:
            tests.append(r["test_id"])
    if not tests:
        return False
    data = defaultdict(lambda: defaultdict(lambda: ([], [], [])))
    sets = {}
    for r in rows:
        if r["model"] != model:
            continue
        d = data[r["test_id"]][r["quantity"]]
        d[0].append(float(r["x"]))
        # run.report_measured = false: curves.csv has no measured column (unlicensed data): DEM curves only
        d[1].append(float(r["measured"]) if "measured" in r else math.nan)
        d[2].append(float(r["simulated"]) if r["simulated"] not in ("", "nan") else math.nan)
        sets[r["test_id"]] = r["set"]
    quantities = []
    for t in tests:
        for q in data[t]:
            if q not in quantities:
                quantities.append(q)
    fig, axes = plt.subplots(1, len(quantities), figsize=(max(8.0, 5.5 * len(quantities)), 4.6), squeeze=False)
    cmap = plt.get_cmap("tab20")
    for qi, q in enumerate(quantities):
        ax = axes[0][qi]
        for k, t in enumerate(tests):
            if q not in data[t]:
                continue
            x, m, s = data[t][q]
            c = cmap(k % 20)
            ls = "-" if sets[t] == "calibration" else "--"  # validation and prediction dashed
            ax.plot(x, m, "o", ms=2.5, color=c, alpha=0.6)
            ax.plot(x, s, ls, color=c, lw=1.3, label=f"{t} ({sets[t][:3]})")
        xl = {"q_over_sigma3": "axial strain [%]", "epsv_pct": "axial strain [%]", "iso_epsv_pct": "p [kPa]"}[q]
        yl = {"q_over_sigma3": "q / sigma3", "epsv_pct": "volumetric strain [%] (compression +)",
              "iso_epsv_pct": "volumetric strain [%] from the first point"}[q]
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        if q == "iso_epsv_pct":
            ax.set_xscale("log")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=6, ncol=2)
    withheld = all("measured" not in r for r in rows)
    fig.suptitle(title + ("\n(DEM only: measured data not redistributed; " if withheld else "\n(dots: measured; ")
                 + "lines: DEM, solid = calibration, dashed = validation)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return True


def residual_figure(rows, out):
    models = []
    for r in rows:
        if r["model"] not in models:
            models.append(r["model"])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    marker = {"calibration": "o", "validation": "s", "prediction": "^"}
    for mi, m in enumerate(models):
        sub = [r for r in rows if r["model"] == m]
        for ax, key, lab in ((axes[0], "sigma3_kPa", "sigma3 [kPa]"), (axes[1], "Dr_pct", "Dr (lab) [%]"),
                             (axes[2], "rubber_pct", "rubber content [% by mass]")):
            for st in ("calibration", "validation", "prediction"):
                xs = [float(r[key]) for r in sub if r["set"] == st]
                ys = [float(r["err"]) for r in sub if r["set"] == st]
                if xs:
                    ax.scatter([x + 0.6 * mi for x in xs], ys, marker=marker[st], color=f"C{mi}",
                               label=f"{m} ({st})", s=22)
            ax.set_xlabel(lab)
            ax.set_ylabel("normalised RMSE E_t")
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Residual per test against sigma3, density and rubber content", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def candidates_figure(rep, out):
    c = rep.get("diagnosis", {}).get("candidates", [])
    if not c:
        return
    names = [x["effect"] for x in c]
    screen = [x["screen_penalised"] for x in c]
    conf = [x.get("confirm_penalised", math.nan) if x.get("confirmed") else math.nan for x in c]
    fig, ax = plt.subplots(figsize=(7, 3.8))
    xs = range(len(names))
    ax.bar([x - 0.2 for x in xs], screen, 0.4, label="screen (linearised): d chi2 - penalty")
    ax.bar([x + 0.2 for x in xs], conf, 0.4, label="confirmed with the solver: d chi2 - penalty")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(list(xs))
    ax.set_xticklabels(names)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylabel("score [noise units]")
    w = rep["diagnosis"].get("winner")
    ax.set_title(f"Candidate effects (winner: {w if w else 'none'})", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="calib_report.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("report_dir", metavar="REPORT_DIR", help="a dem_calibrate --out folder")
    ap.add_argument("--version", action="version", version="calib_report.py " + code_version())
    a = ap.parse_args(argv)
    d = a.report_dir
    if not os.path.isdir(d):
        ap.exit(2, f"error: '{d}' is not a folder (give the --out folder of a dem_calibrate run)\n")
    missing = [f for f in REPORT_FILES if not os.path.isfile(os.path.join(d, f))]
    if missing:
        ap.exit(2, f"error: '{d}' is not a dem_calibrate report folder: no {', '.join(missing)}\n")
    try:
        with open(os.path.join(d, "report.json")) as f:
            rep = json.load(f)
    except ValueError as e:
        ap.exit(2, f"error: {os.path.join(d, 'report.json')} is not valid JSON: {e}\n")
    global plt
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: E402

    curves = read_csv(os.path.join(d, "curves.csv"))
    if rep.get("tool") == "dem_calibrate --predict":
        src = rep.get("calibration_report", {})
        curves_figure(curves, "final", os.path.join(d, "curves_final.png"),
                      f"Prediction with the {src.get('model', 'final')} model of {src.get('report', '?')}")
    else:
        curves_figure(curves, "base", os.path.join(d, "curves_base.png"), "Calibrated base model")
        # the final model is the calibrated base when no effect is added
        if not curves_figure(curves, "final", os.path.join(d, "curves_final.png"),
                             f"Final model: with {rep.get('diagnosis', {}).get('winner')}, recalibrated"):
            curves_figure(curves, "base", os.path.join(d, "curves_final.png"),
                          "Final model = the calibrated base model (no effect added)")
    residual_figure(read_csv(os.path.join(d, "residuals.csv")), os.path.join(d, "residuals.png"))
    candidates_figure(rep, os.path.join(d, "candidates.png"))
    print("figures written to", d)


if __name__ == "__main__":
    main()
