"""tools/sweep.py summarize: one row per test of an expanded sweep (summary.csv, summary.h5) and the
paper's figures (tools/figures.py). See docs/sweeps.md for the columns."""
import csv
import math
import os
import re
import subprocess
import sys

from demtools.readers import (SHEAR_STAGE, as_str, config, flatten, folder_status, read_preparations, read_runs,
                              sweep_tests, timeseries)

TOOLS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # tools/, where figures.py is


SUMMARY_COLUMNS = [
    ("index", "position in tests.txt"), ("test", "test name"), ("status", "results.h5 status"),
    ("sigma3_kPa", "isotropic.sigma0_kPa"), ("RC_pct", "sample.rubber_content_pct"), ("b", "shear.b (nominal)"),
    ("seed", "sample.seed"), ("scale", "sample.scale (1 = full size)"),
    ("n_particles", "particles"), ("n_sand", "sand particles"), ("n_rubber", "rubber particles"),
    ("n_ranks", "MPI ranks of the last run"),
    ("code_version", "results.h5 attribute code_version of the last run (version and git commit of the binary)"),
    ("porosity_0", "porosity at the start of shearing"), ("void_ratio_0", "void ratio at the start of shearing"),
    ("Zm_0", "Zm at the start of shearing"),
    ("eps1_end_pct", "eps1 of the last shearing row [%]"), ("short", "1 if the test ended before eps1 = 15 %"),
    ("phi_p_deg", "peak friction angle = max phi_m_deg over the shearing rows [deg]"),
    ("eps1_peak_pct", "eps1 at the peak of phi_m [%]"), ("peak_at_end", "1 if the peak is the last row (no peak reached)"),
    ("eta_peak", "eta = q/p at the peak of phi_m"), ("eta_max", "max eta over the shearing rows"),
    ("eta_end", "eta at the last row"), ("softening_pct", "100 (phi_p - phi_m(end)) / phi_p: > 0 softening"),
    ("epsv_15_pct", "eps_v at eps1 = 15 % (interpolated), or at the end if shorter (see 'short') [%]"),
    ("epsv_min_pct", "min eps_v (max compaction) [%]"),
    ("Zm_peak", "Zm at the peak"), ("Zm_end", "Zm at the end"), ("Zm_max", "max Zm"),
    ("Zss_end", "Zss at the end"), ("Zrs_end", "Zrs at the end"), ("Zrr_end", "Zrr at the end"),
    ("strong_ratio_end", "strong-contact ratio, all contacts, at the end"),
    ("strong_ratio_ss_end", "sand-sand strong ratio at the end"),
    ("strong_ratio_rs_end", "rubber-sand strong ratio at the end"),
    ("strong_ratio_rr_end", "rubber-rubber strong ratio at the end"),
    ("strong_ratio_rs_mean", "rubber-sand strong ratio, mean over the shearing rows"),
    ("strong_ratio_rr_mean", "rubber-rubber strong ratio, mean over the shearing rows"),
    ("strong_ratio_rr_min", "rubber-rubber strong ratio, min over the shearing rows"),
    ("fabric_strong_dev_peak", "max strong deviatoric fabric over the shearing rows"),
    ("fabric_strong_dev_end", "strong deviatoric fabric at the end"),
    ("fabric_strong_1_end", "phi1 of the strong fabric (xx) at the end"),
    ("fabric_strong_2_end", "phi2 of the strong fabric (yy) at the end"),
    ("fabric_strong_3_end", "phi3 of the strong fabric (zz) at the end"),
    ("mean_fn_peak_N", "<fn> at the peak [N]"), ("mean_fn_end_N", "<fn> at the end (eps1 = 15 %) [N]"),
    ("b_measured", "median measured b over the last 90 % of the shearing rows"),
    ("inertial_number_max", "max inertial number while shearing"),
    ("max_overlap_frac_max", "max overlap / smaller radius while shearing"),
    ("big_overlaps_rr_end", "rubber-rubber contacts overlapping > faults.overlap_report_frac at the end"),
    ("sigma3_dev_peak_pct", "stress-path check: sigma3 / target - 1 at the phi_p peak [%] (target isotropic.sigma0_kPa)"),
    ("sigma3_dev_max_pct", "stress-path check: the largest |sigma3 / target - 1| while shearing, with its sign [%]"),
    ("sigma3_dev_mean_pct", "stress-path check: mean |sigma3 / target - 1| while shearing [%]"),
    ("sigma2_dev_max_pct", "stress-path check: the largest |sigma2 / (b sigma1 + (1 - b) sigma3) - 1| while shearing, "
                           "with its sign [%] (eq 6 with the measured sigma1, sigma3)"),
    ("steps_total", "time steps of the whole test"), ("steps_shear", "time steps of shearing"),
    ("wall_seconds", "wall time of all runs of this test (runs.csv) [s]"), ("runs", "number of runs (attempts)"),
    ("steps_per_second", "steps_total / wall_seconds; steps_shear / wall_seconds for a test sheared from a shared "
                         "preparation (its runs did the shearing only)"),
    ("preparation", "key of the shared preparation the test sheared from (_prep/<key>; blank: its own)"),
    ("prep_wall_seconds", "wall time of all runs of that preparation (runs.csv), shared by its tests [s]"),
]


def summarize_test(index, name, d):
    import numpy as np
    import h5py
    row = {c: "" for c, _ in SUMMARY_COLUMNS}
    row.update(index=index, test=name, status=folder_status(d))
    runs = read_runs(d)
    wall = sum(float(r["wall_seconds"]) for r in runs if r.get("wall_seconds"))
    row.update(runs=len(runs), wall_seconds=round(wall, 1) if runs else "")
    p = os.path.join(d, "results.h5")
    if not os.path.exists(p):
        return row
    with h5py.File(p, "r") as f:
        cfg = flatten(config(f.attrs))
        row.update(sigma3_kPa=cfg.get("isotropic.sigma0_kPa"), RC_pct=cfg.get("sample.rubber_content_pct"),
                   b=cfg.get("shear.b"), seed=cfg.get("sample.seed"), scale=cfg.get("sample.scale"),
                   n_particles=int(f.attrs.get("n_particles", 0)), n_ranks=int(f.attrs.get("n_ranks", 0)))
        row["code_version"] = as_str(f.attrs.get("code_version", ""))
    ts = {k: np.asarray(v, dtype=float) for k, v in timeseries(p, ndim=1).items()}
    if "stage" not in ts or len(ts["stage"]) == 0:
        return row
    st = ts["stage"]
    row["steps_total"] = int(ts["step"][-1])
    sh = st == SHEAR_STAGE
    if not sh.any():
        return row
    c = {k: v[sh] for k, v in ts.items()}
    row["steps_shear"] = int(c["step"][-1] - c["step"][0])
    if wall > 0 and row["status"] == "complete":
        row["steps_per_second"] = round(row["steps_total"] / wall, 1)
    row["n_sand"], row["n_rubber"] = count_materials(d)
    e1 = 100 * c["eps1"]
    ev = 100 * c["epsv"]
    k = int(np.argmax(c["phi_m_deg"]))
    last = len(e1) - 1

    def at(col, i):
        return float(c[col][i]) if col in c else ""

    def nanmean(col, mask_col):
        if col not in c or mask_col not in c:
            return ""
        m = c[mask_col] > 0
        return float(c[col][m].mean()) if m.any() else ""

    def nanmin(col, mask_col):
        if col not in c or mask_col not in c:
            return ""
        m = c[mask_col] > 0
        return float(c[col][m].min()) if m.any() else ""

    def defined(col, i, mask_col):
        return at(col, i) if (mask_col in c and c[mask_col][i] > 0) else ""

    short = e1[-1] < 15.0 - 1e-9
    if short:
        epsv15 = float(ev[-1])
    else:
        epsv15 = float(np.interp(15.0, e1, ev))
    tail = slice(len(e1) // 10, None)
    row.update(
        porosity_0=at("porosity", 0), void_ratio_0=at("void_ratio", 0), Zm_0=at("Zm", 0),
        eps1_end_pct=float(e1[-1]), short=int(short),
        phi_p_deg=float(c["phi_m_deg"][k]), eps1_peak_pct=float(e1[k]), peak_at_end=int(k == last),
        eta_peak=at("eta", k), eta_max=float(c["eta"].max()), eta_end=at("eta", last),
        softening_pct=100 * (float(c["phi_m_deg"][k]) - float(c["phi_m_deg"][-1])) / float(c["phi_m_deg"][k]),
        epsv_15_pct=epsv15, epsv_min_pct=float(ev.min()),
        Zm_peak=at("Zm", k), Zm_end=at("Zm", last), Zm_max=float(c["Zm"].max()),
        Zss_end=at("Zss", last), Zrs_end=at("Zrs", last),
        Zrr_end=at("Zrr", last) if row["RC_pct"] else "",
        strong_ratio_end=at("strong_ratio", last),
        strong_ratio_ss_end=defined("strong_ratio_ss", last, "Nc_ss"),
        strong_ratio_rs_end=defined("strong_ratio_rs", last, "Nc_rs"),
        strong_ratio_rr_end=defined("strong_ratio_rr", last, "Nc_rr"),
        strong_ratio_rs_mean=nanmean("strong_ratio_rs", "Nc_rs"),
        strong_ratio_rr_mean=nanmean("strong_ratio_rr", "Nc_rr"),
        strong_ratio_rr_min=nanmin("strong_ratio_rr", "Nc_rr"),
        fabric_strong_dev_peak=float(c["fabric_strong_dev"].max()), fabric_strong_dev_end=at("fabric_strong_dev", last),
        fabric_strong_1_end=at("fabric_strong_1", last), fabric_strong_2_end=at("fabric_strong_2", last),
        fabric_strong_3_end=at("fabric_strong_3", last),
        mean_fn_peak_N=at("mean_fn", k), mean_fn_end_N=at("mean_fn", last),
        b_measured=float(np.median(c["b_measured"][tail])),
        inertial_number_max=float(c["inertial_number"].max()),
        max_overlap_frac_max=float(c["max_overlap_frac"].max()),
        big_overlaps_rr_end=at("big_overlaps_rr", last),
    )
    s3t = float(row["sigma3_kPa"]) * 1e3 if row["sigma3_kPa"] not in ("", None) else float("nan")
    if all(k in c for k in ("sigma1", "sigma2", "sigma3")) and s3t > 0:
        d3 = c["sigma3"] / s3t - 1
        bb = float(row["b"] or 0.0)
        d2 = c["sigma2"] / (bb * c["sigma1"] + (1 - bb) * c["sigma3"]) - 1
        row.update(sigma3_dev_peak_pct=100 * float(d3[k]), sigma3_dev_max_pct=100 * float(d3[np.argmax(np.abs(d3))]),
                   sigma3_dev_mean_pct=100 * float(np.mean(np.abs(d3))),
                   sigma2_dev_max_pct=100 * float(d2[np.argmax(np.abs(d2))]))
    return row


def count_materials(d):
    """(sand, rubber) particle counts: from the first snapshot's material ids when there is one, else from
    the run log's sample line."""
    import h5py
    snaps = os.path.join(d, "snapshots")
    if os.path.isdir(snaps):
        for fn in sorted(os.listdir(snaps)):
            if fn.endswith(".h5"):
                try:
                    with h5py.File(os.path.join(snaps, fn), "r") as f:
                        m = f["particles/material"][()]
                    nr = int((m != 0).sum())
                    return len(m) - nr, nr
                except (OSError, KeyError):
                    pass
    log = os.path.join(d, "run.log")
    if os.path.exists(log):
        for line in open(log, errors="replace"):
            m = re.search(r"(\d+) sand \+ (\d+) rubber", line)
            if m:
                return int(m.group(1)), int(m.group(2))
    return "", ""


def write_summary_h5(rows, path):
    import numpy as np
    import h5py
    with h5py.File(path, "w") as f:
        f.attrs["description"] = "one row per test of the sweep (tools/sweep.py summarize); see the attribute 'doc' of each column"
        for col, doc in SUMMARY_COLUMNS:
            vals = [r[col] for r in rows]
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) or v == "" for v in vals) and \
                    any(v != "" for v in vals):
                data = np.array([float(v) if v != "" else np.nan for v in vals])
            else:
                data = np.array([str(v).encode() for v in vals])
            ds = f.create_dataset(col, data=data)
            ds.attrs["doc"] = doc


def cmd_summarize(a):
    out = os.path.abspath(a.outdir)
    names = sweep_tests(out)
    dest = os.path.abspath(a.out or os.path.join(out, "summary"))
    os.makedirs(dest, exist_ok=True)
    rows = [summarize_test(i, n, os.path.join(out, n)) for i, n in enumerate(names)]
    preps = read_preparations(out)
    for r in rows:
        k = preps.get(r["test"])
        if k:
            runs = read_runs(os.path.join(out, "_prep", k))
            r["preparation"] = k
            r["prep_wall_seconds"] = round(sum(float(x["wall_seconds"]) for x in runs if x.get("wall_seconds")), 1)
            if r["steps_per_second"] != "" and r["steps_shear"] != "" and r["wall_seconds"]:
                r["steps_per_second"] = round(r["steps_shear"] / r["wall_seconds"], 1)

    def fmt(v):
        if isinstance(v, float):
            return "nan" if math.isnan(v) else f"{v:.6g}"
        return str(v)

    with open(os.path.join(dest, "summary.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([c for c, _ in SUMMARY_COLUMNS])
        for r in rows:
            w.writerow([fmt(r[c]) for c, _ in SUMMARY_COLUMNS])
    with open(os.path.join(dest, "summary_columns.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["column", "meaning"])
        w.writerows(SUMMARY_COLUMNS)
    write_summary_h5(rows, os.path.join(dest, "summary.h5"))
    done = sum(1 for r in rows if r["status"] == "complete")
    print(f"summary of {len(rows)} tests ({done} complete) in {dest}/summary.csv and summary.h5")
    rc = 0
    if not a.no_figures:
        figdir = os.path.join(dest, "figures")
        cmd = [sys.executable, os.path.join(TOOLS, "figures.py"), out, figdir]
        print("$ " + " ".join(cmd), flush=True)
        rc = subprocess.run(cmd).returncode
        if rc != 0:
            print(f"tools/figures.py exited {rc} (see {figdir}/figures.log)")
    return rc
