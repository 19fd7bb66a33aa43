"""The paper's figures (Figs 4-17 of the seed paper, docs/physics.md §7) from dem_triaxial outputs.

usage: /usr/bin/python3 tools/figures.py INPUT OUTDIR [--dpi N]

INPUT is ONE test output folder (holding results.h5), a results.h5 file, or a SWEEP: a folder
whose subfolders (at any depth) are test outputs. Each test's parameters come from the 'config'
attribute of its results.h5 (the full TOML): RC = sample.rubber_content_pct, b = shear.b,
sigma3 = isotropic.sigma0_kPa. Only shearing rows (stage == 4) are used.

OUTDIR receives one PNG and one CSV (the numbers behind it) per figure, plus
  tests.csv     one row per test found: parameters, status, rows, peak values, notes
  index.csv     one row per figure: png, csv, number of series and points, notes
  figures.log   what was done and every note (missing series, skipped tests)
Missing series give a figure with what exists and a note, not an error. The exit status is 0
when every figure was written, 1 when a figure failed (traceback in figures.log), 2 when no test
output was found. docs/figures.md lists the figures and how each is computed.
"""
import argparse
import csv
import os
import sys
import traceback

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


RC_COLOURS = {0.0: "k", 10.0: "tab:blue", 30.0: "tab:red"}
OTHER_COLOURS = ["tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:olive", "tab:cyan"]
B_EXTREMES = (0.0, 1.0)  # triaxial compression / extension (paper Figs 7b, 9, 12, 13b, 16)


from demtools.figures_data import Test, eq17_curve, fit_eq17, peak  # noqa: E402
from demtools.readers import find_results  # noqa: E402


# ----------------------------------------------------------------------------- output helpers

class Figure:
    """Collects the CSV rows, series count and notes of one figure."""

    def __init__(self, out, name, title, header):
        self.out, self.name, self.title, self.header = out, name, title, header
        self.rows = []
        self.series = 0
        self.notes = []

    def add_rows(self, rows):
        self.rows.extend(rows)

    def note(self, msg):
        if msg not in self.notes:
            self.notes.append(msg)

    def write(self, fig):
        png = os.path.join(self.out, self.name + ".png")
        csvp = os.path.join(self.out, self.name + ".csv")
        if self.notes:
            fig.text(0.01, 0.005, "note: " + "; ".join(self.notes)[:220], fontsize=6, color="0.35")
        fig.savefig(png, dpi=DPI)
        plt.close(fig)
        with open(csvp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(self.header)
            for r in self.rows:
                w.writerow([fmt(v) for v in r])
        return png, csvp


def fmt(v):
    if isinstance(v, (float, np.floating)):
        return repr(float(v)) if np.isfinite(v) else "nan"
    return v


def empty_axes(ax, msg):
    ax.text(0.5, 0.5, msg, ha="center", va="center", transform=ax.transAxes, fontsize=9, color="0.4")


def rc_colour(rc, seen={}):  # noqa: B006 (stable colours for unexpected RC values)
    if rc in RC_COLOURS:
        return RC_COLOURS[rc]
    if rc not in seen:
        seen[rc] = OTHER_COLOURS[len(seen) % len(OTHER_COLOURS)]
    return seen[rc]


def b_colour(b):
    return plt.cm.plasma(0.85 * min(max(b, 0.0), 1.0))


def b_style(b):
    return "-" if b == 0.0 else ("--" if b == 1.0 else ":")


def grid(nrows, ncols, w=4.2, h=3.3):
    fig, axes = plt.subplots(nrows, ncols, figsize=(w * ncols, h * nrows + 0.4), squeeze=False)
    return fig, axes


EPS1_LABEL = r"major principal strain $\varepsilon_1$ [%]"


# ----------------------------------------------------------------------------- figure builders

def curves(ax, F, tests, col, ylabel, title, style):
    """One curve of column col against eps1 per test on ax (style(t): its plot keywords); a note for
    each test without the column, 'no data' on an empty panel."""
    drawn = 0
    for t in tests:
        if not t.has(col):
            F.note(f"{t.name}: no column '{col}'")
            continue
        ax.plot(t.eps1_pct(), t.cols[col], **style(t))
        drawn += 1
    if drawn == 0:
        empty_axes(ax, "no data")
    else:
        ax.legend(fontsize=7)
    ax.set_xlabel(EPS1_LABEL)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)


def curve_rows(F, tests, cols, sigma3):
    """The CSV rows behind the curves: one per shearing row of each test (NaN for a missing column)."""
    for t in tests:
        n = t.n_rows
        vals = [t.cols[c] if t.has(c) else np.full(n, np.nan) for c in cols]
        F.add_rows([[sigma3, t.RC, t.b, t.name, t.eps1_pct()[k]] + [v[k] for v in vals] for k in range(n)])
        F.series += 1


def evolution_by_b(out, name, title, tests, quantities, sigma3):
    """Rows of panels per RC, one column per quantity; one curve per b (paper Figs 4, 7a, 8, 10, 11, 13a)."""
    cols = [q[0] for q in quantities]
    F = Figure(out, name, title, ["sigma3_kPa", "RC_pct", "b", "test", "eps1_pct"] + cols)
    rcs = sorted({t.RC for t in tests})
    fig, axes = grid(max(len(rcs), 1), len(quantities))
    if not rcs:
        F.note(f"no tests at sigma3 = {sigma3:g} kPa")
        for ax in axes[0]:
            empty_axes(ax, "no data")
    for i, rc in enumerate(rcs):
        sub = sorted((t for t in tests if t.RC == rc), key=lambda t: t.b)
        for j, (col, ylabel) in enumerate(quantities):
            curves(axes[i][j], F, sub, col, ylabel, f"RC = {rc:g} %, $\\sigma_3$ = {sigma3:g} kPa",
                   lambda t: dict(color=b_colour(t.b), label=t.label_b()))
        curve_rows(F, sub, cols, sigma3)
        if len(sub) < 2:
            F.note(f"RC = {rc:g} %: {len(sub)} b value(s) only")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return F, fig


def extremes_or_all(tests, F):
    ex = [t for t in tests if t.b in B_EXTREMES]
    if ex:
        missing = [b for b in B_EXTREMES if not any(t.b == b for t in ex)]
        if missing:
            F.note("no tests at b = " + ", ".join(f"{b:g}" for b in missing))
        return ex
    F.note("no tests at b = 0 or b = 1: all b values shown")
    return list(tests)


def evolution_by_rc(out, name, title, tests, quantities, sigma3):
    """One panel per quantity; one curve per (RC, b) with b in {0, 1} (paper Figs 7b, 9, 12, 13b)."""
    cols = [q[0] for q in quantities]
    F = Figure(out, name, title, ["sigma3_kPa", "RC_pct", "b", "test", "eps1_pct"] + cols)
    sel = sorted(extremes_or_all(tests, F), key=lambda t: (t.RC, t.b))
    fig, axes = grid(1, len(quantities))
    for j, (col, ylabel) in enumerate(quantities):
        curves(axes[0][j], F, sel, col, ylabel, f"$\\sigma_3$ = {sigma3:g} kPa",
               lambda t: dict(color=rc_colour(t.RC), ls=b_style(t.b), label=f"{t.label_rc()}, {t.label_b()}"))
    curve_rows(F, sel, cols, sigma3)
    if len({t.RC for t in sel}) < 2:
        F.note("one rubber content only")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return F, fig


def vs_b(out, name, title, tests, sigma3, value, ylabel, value_name, extra_header=(), extra=None, normalise=False):
    """One curve per RC of a per-test scalar against b (paper Figs 6a, 6b, 14, 17). With normalise,
    the value divided by that of the b = 0 test of the same RC (columns value_name + '_raw', '_b0')."""
    header = ["sigma3_kPa", "RC_pct", "b", "test", value_name]
    if normalise:
        header += [value_name + "_raw", value_name + "_b0"]
    header += list(extra_header)
    F = Figure(out, name, title, header)
    fig, axes = grid(1, 1, 5.2, 4.0)
    ax = axes[0][0]
    drawn = 0
    for rc in sorted({t.RC for t in tests}):
        sub = sorted((t for t in tests if t.RC == rc), key=lambda t: t.b)
        pts = []
        for t in sub:
            v = value(t, F)
            if v is None:
                continue
            pts.append((t, v))
        ref = None
        if normalise:
            refs = [v for t, v in pts if t.b == 0.0]
            if not refs:
                F.note(f"RC = {rc:g} %: no b = 0 test to normalise by")
                continue
            ref = refs[0]
        if not pts:
            continue
        bs = [t.b for t, _ in pts]
        vs = [v / ref if normalise else v for _, v in pts]
        ax.plot(bs, vs, "o-", color=rc_colour(rc), label=f"RC = {rc:g} %")
        drawn += 1
        for (t, v), y in zip(pts, vs):
            F.add_rows([[sigma3, rc, t.b, t.name, y] + ([v, ref] if normalise else []) +
                        (list(extra(t)) if extra else [])])
        F.series += 1
        if len(pts) < 2:
            F.note(f"RC = {rc:g} %: one b value only")
    if drawn == 0:
        empty_axes(ax, "no data")
    else:
        ax.legend(fontsize=8)
    ax.set_xlabel("intermediate principal stress ratio b [-]")
    ax.set_ylabel(ylabel)
    ax.set_xlim(-0.05, 1.05)
    ax.set_title(f"{title}, $\\sigma_3$ = {sigma3:g} kPa", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return F, fig


def col_peak(col):
    def value(t, F):
        if not t.has(col):
            F.note(f"{t.name}: no column '{col}'")
            return None
        v, e, at_end = peak(t, col)
        if at_end:
            F.note(f"{t.name}: maximum of {col} at the last row (peak not reached?)")
        return v
    return value


def col_peak_extra(col):
    def extra(t):
        v, e, at_end = peak(t, col)
        return [e, int(at_end), t.n_rows]
    return extra


def end_value(col):
    def value(t, F):
        if not t.has(col):
            F.note(f"{t.name}: no column '{col}'")
            return None
        return float(t.cols[col][-1])
    return value


def fig05(out, tests):
    """phi_p against RC at b = 0, one curve per sigma3 (paper Fig 5, DEM part)."""
    F = Figure(out, "fig05_phip_vs_RC", "peak friction angle vs rubber content, b = 0",
               ["sigma3_kPa", "RC_pct", "b", "test", "phi_p_deg", "eps1_at_peak_pct", "peak_at_last_row"])
    F.note("the paper's experimental points are not included (no data)")
    fig, axes = grid(1, 1, 5.2, 4.0)
    ax = axes[0][0]
    b0 = [t for t in tests if t.b == 0.0]
    if not b0:
        F.note("no tests at b = 0")
        empty_axes(ax, "no b = 0 tests")
    for s3 in sorted({t.sigma3 for t in b0}):
        sub = sorted((t for t in b0 if t.sigma3 == s3 and t.has("phi_m_deg")), key=lambda t: t.RC)
        if not sub:
            continue
        pk = [peak(t, "phi_m_deg") for t in sub]
        ax.plot([t.RC for t in sub], [p[0] for p in pk], "o-", label=f"DEM, $\\sigma_3$ = {s3:g} kPa")
        F.add_rows([[s3, t.RC, t.b, t.name, p[0], p[1], int(p[2])] for t, p in zip(sub, pk)])
        F.series += 1
        if len(sub) < 2:
            F.note(f"sigma3 = {s3:g} kPa: one rubber content only")
        for t, p in zip(sub, pk):
            if p[2]:
                F.note(f"{t.name}: maximum of phi_m at the last row (peak not reached?)")
    if F.series:
        ax.legend(fontsize=8)
    ax.set_xlabel("rubber content RC [% by mass]")
    ax.set_ylabel(r"peak friction angle $\phi_p$ [deg]")
    ax.set_title(r"$\phi_p$ = max $\phi_m$ (eq 9) at b = 0", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return F, fig


def pdf_rows(t, F):
    """(x, dx, pdf, overflow, fit) of the last shearing row of a test, or None."""
    if t.pdf_fn is None:
        F.note(f"{t.name}: no pdf_fn rows")
        return None
    pdf = t.pdf_fn[-1]
    A, B, kA, kB = fit_eq17(t.pdf_x, pdf)
    cpp = [float(t.cols[c][-1]) if t.has(c) else float("nan")
           for c in ("pdf_fit_A", "pdf_fit_B", "pdf_fit_kA", "pdf_fit_kB")]
    have_cpp = all(np.isfinite(cpp))
    if not have_cpp:
        F.note(f"{t.name}: eq 17 prefactors not in the time series; curve from the Python refit")
    fit = cpp if have_cpp else [A, B, kA, kB]
    ovf = float(t.cols["pdf_fn_overflow"][-1]) if t.has("pdf_fn_overflow") else float("nan")
    return pdf, ovf, fit, (A, B, kA, kB), cpp


PDF_HEADER = ["sigma3_kPa", "RC_pct", "b", "test", "eps1_pct", "mean_fn_N", "x", "dx", "pdf", "overflow",
              "fit_A", "fit_B", "fit_kA", "fit_kB", "fit_A_py", "fit_B_py", "fit_kA_py", "fit_kB_py", "pdf_fit"]


def pdf_panel(ax, F, t, sigma3, colour, label, ls="-"):
    r = pdf_rows(t, F)
    if r is None:
        return False
    pdf, ovf, fit, py, cpp = r
    x = t.pdf_x
    nz = pdf > 0
    ax.semilogy(x[nz], pdf[nz], "o", ms=3, color=colour, label=f"{label} (A = {fit[0]:.2f}, B = {fit[1]:.2f})")
    xx = np.linspace(x[0], t.pdf_max, 300)
    ax.semilogy(xx, eq17_curve(xx, *fit), ls=ls, lw=1, color=colour)
    e1 = float(t.eps1_pct()[-1])
    mfn = float(t.cols["mean_fn"][-1]) if t.has("mean_fn") else float("nan")
    curve = eq17_curve(x, *fit)
    F.add_rows([[sigma3, t.RC, t.b, t.name, e1, mfn, x[k], t.dx, pdf[k], ovf] + list(cpp) + list(py) + [curve[k]]
                for k in range(len(x))])
    F.series += 1
    return True


def pdf_axes(ax, title):
    ax.set_xlabel(r"normalised normal force $f_n / \langle f_n \rangle$ [-]")
    ax.set_ylabel("probability density [-]")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, which="both")


def pdf_figure(F, groups, sigma3, style, title):
    """One panel of end-of-shearing PDFs per (key, tests) of groups: style(t) is a test's (colour,
    label), title(key) the panel's title."""
    fig, axes = grid(1, max(len(groups), 1), 4.6, 3.8)
    for i, (key, sub) in enumerate(groups):
        ax = axes[0][i]
        drawn = sum(pdf_panel(ax, F, t, sigma3, *style(t)) for t in sub)
        if drawn:
            ax.legend(fontsize=6)
        else:
            empty_axes(ax, "no data")
        pdf_axes(ax, title(key))
    if not groups:
        empty_axes(axes[0][0], "no data")
    fig.suptitle("PDF of fn/<fn> at the end of shearing\n(markers: histogram; lines: eq 17 fit)", fontsize=9)
    return fig


def fig15(out, tests, sigma3):
    name = f"fig15_pdf_fn_by_b_s{sigma3:g}"
    F = Figure(out, name, "PDF of fn at the end of shearing", PDF_HEADER)
    groups = [(rc, sorted((t for t in tests if t.RC == rc), key=lambda t: t.b)) for rc in sorted({t.RC for t in tests})]

    def title(rc):
        e1 = max(float(t.eps1_pct()[-1]) for t in tests if t.RC == rc)
        return f"RC = {rc:g} %, $\\sigma_3$ = {sigma3:g} kPa, end of shearing ($\\varepsilon_1$ = {e1:.3g} %)"
    fig = pdf_figure(F, groups, sigma3, lambda t: (b_colour(t.b), t.label_b()), title)
    fig.tight_layout()
    return F, fig


def fig16(out, tests, sigma3):
    name = f"fig16_pdf_fn_by_RC_s{sigma3:g}"
    F = Figure(out, name, "PDF of fn at the end of shearing, b = 0 and b = 1", PDF_HEADER)
    sel = extremes_or_all(tests, F)
    groups = [(b, sorted((t for t in sel if t.b == b), key=lambda t: t.RC)) for b in sorted({t.b for t in sel})]
    fig = pdf_figure(F, groups, sigma3, lambda t: (rc_colour(t.RC), t.label_rc()),
                     lambda b: f"b = {b:g}, $\\sigma_3$ = {sigma3:g} kPa, end of shearing")
    if len({t.RC for t in sel}) < 2:
        F.note("one rubber content only")
    fig.tight_layout()
    return F, fig


# ----------------------------------------------------------------------------- driver

ZM = [("Zm", r"mechanical coordination number $Z_m$ (eq 10) [-]")]
ZTYPES = [("Zss", r"$Z_{s-s}$ (eq 11) [-]"), ("Zrs", r"$Z_{r-s}$ (eq 12) [-]"), ("Zrr", r"$Z_{r-r}$ (eq 13) [-]")]
STRONG = [("strong_ratio", "strong-contact ratio, all contacts [-]"), ("strong_ratio_ss", "strong ratio s-s [-]"),
          ("strong_ratio_rs", "strong ratio r-s [-]"), ("strong_ratio_rr", "strong ratio r-r [-]")]
FABS = [("fabric_strong_1", r"$\phi^s_1$ (eq 15, xx) [-]"), ("fabric_strong_2", r"$\phi^s_2$ (eq 15, yy) [-]"),
        ("fabric_strong_3", r"$\phi^s_3$ (eq 15, zz) [-]")]
FDEV = [("fabric_strong_dev", r"strong deviatoric fabric $\phi^s_d$ [-]")]


def with_note(builder, cond, msg):
    """Run a figure builder and add a note when cond holds."""
    def run():
        F, fig = builder()
        if cond:
            F.note(msg)
        return F, fig
    return run


def figure_builders(out, tests, s3):
    """The figures of one confining stress, each as a callable returning (Figure, matplotlib figure)."""
    s = f"_s{s3:g}"
    rub = [t for t in tests if t.RC > 0]
    no_rub = "no rubber (RC > 0) tests: Zrs = 0, Zrr undefined"
    peak_hdr = ["eps1_at_peak_pct", "peak_at_last_row", "rows"]
    return [
        lambda: evolution_by_b(out, "fig04_eta" + s, r"stress ratio $\eta = q/p$ vs $\varepsilon_1$", tests,
                               [("eta", r"stress ratio $\eta = q/p$ (eqs 7, 8) [-]")], s3),
        lambda: vs_b(out, "fig06a_phip_vs_b" + s, "peak friction angle", tests, s3, col_peak("phi_m_deg"),
                     r"peak friction angle $\phi_p$ [deg]", "phi_p_deg", peak_hdr, col_peak_extra("phi_m_deg")),
        lambda: vs_b(out, "fig06b_phip_norm_vs_b" + s, "normalised peak friction angle", tests, s3,
                     col_peak("phi_m_deg"), r"$\phi_p / \phi_p(b = 0)$ [-]", "phi_p_ratio", peak_hdr,
                     col_peak_extra("phi_m_deg"), normalise=True),
        lambda: evolution_by_b(out, "fig07a_Zm_by_b" + s, "mechanical coordination number", tests, ZM, s3),
        lambda: evolution_by_rc(out, "fig07b_Zm_by_RC" + s, "mechanical coordination number", tests, ZM, s3),
        with_note(lambda: evolution_by_b(out, "fig08_Zss_Zrs_Zrr_by_b" + s, "coordination number per contact type",
                                         rub or tests, ZTYPES, s3), not rub, no_rub),
        with_note(lambda: evolution_by_rc(out, "fig09_Zss_Zrs_Zrr_by_RC" + s, "coordination number per contact type",
                                          rub or tests, ZTYPES, s3), not rub, no_rub),
        with_note(lambda: evolution_by_b(out, "fig10_strong_ratio_by_b" + s,
                                         "strong-contact ratio per contact type (fn > <fn>)", rub or tests, STRONG, s3),
                  not rub, "no rubber (RC > 0) tests: no r-s or r-r contacts"),
        lambda: evolution_by_b(out, "fig11_fabric_strong_by_b" + s, "fabric of strong contacts (diagonal, stress axes)",
                               tests, FABS, s3),
        lambda: evolution_by_rc(out, "fig12_fabric_strong_by_RC" + s,
                                "fabric of strong contacts (diagonal, stress axes)", tests, FABS, s3),
        lambda: evolution_by_b(out, "fig13a_fabric_strong_dev_by_b" + s, "strong deviatoric fabric", tests, FDEV, s3),
        lambda: evolution_by_rc(out, "fig13b_fabric_strong_dev_by_RC" + s, "strong deviatoric fabric", tests, FDEV,
                                s3),
        lambda: vs_b(out, "fig14_peak_fabric_strong_dev_vs_b" + s, "peak strong deviatoric fabric", tests, s3,
                     col_peak("fabric_strong_dev"), r"peak strong deviatoric fabric max $\phi^s_d$ [-]",
                     "peak_fabric_strong_dev", peak_hdr, col_peak_extra("fabric_strong_dev")),
        lambda: fig15(out, tests, s3),
        lambda: fig16(out, tests, s3),
        lambda: vs_b(out, "fig17_mean_fn_vs_b" + s, "mean normal contact force at the end of shearing", tests, s3,
                     end_value("mean_fn"), r"mean normal contact force $\langle f_n \rangle$ [N]", "mean_fn_N",
                     ["eps1_end_pct"], lambda t: [float(t.eps1_pct()[-1])]),
    ]


DPI = 120


def main(argv):
    global DPI
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("input", help="a test output folder, a results.h5, or a sweep folder")
    ap.add_argument("outdir", help="folder for the PNG and CSV files")
    ap.add_argument("--dpi", type=int, default=120)
    a = ap.parse_args(argv[1:])
    DPI = a.dpi
    os.makedirs(a.outdir, exist_ok=True)
    log_lines = []

    def log(msg):
        print(msg)
        log_lines.append(msg)

    paths, root = find_results(a.input)
    if not paths:
        sys.stderr.write(f"{a.input}: no results.h5 found\n")
        with open(os.path.join(a.outdir, "figures.log"), "w") as fh:
            fh.write(f"{a.input}: no results.h5 found\n")
        return 2
    tests = []
    for p in paths:
        try:
            tests.append(Test(p, root))
        except Exception as e:  # unreadable file: note it, go on
            log(f"skip {p}: cannot read ({e})")
    # one test per (RC, b, sigma3): the first in path order
    seen = {}
    usable = []
    for t in tests:
        for n in t.notes:
            log(f"test {t.name}: {n}")
        if not t.usable:
            continue
        if not (np.isfinite(t.b) and np.isfinite(t.sigma3)):
            t.notes.append("no shear.b / isotropic.sigma0_kPa in the config: skipped")
            log(f"test {t.name}: skipped (parameters missing)")
            continue
        key = (t.RC, t.b, t.sigma3)
        if key in seen:
            t.notes.append(f"duplicate of {seen[key].name} (same RC, b, sigma3): not plotted")
            log(f"test {t.name}: duplicate of {seen[key].name}, not plotted")
            continue
        seen[key] = t
        usable.append(t)
    log(f"{len(tests)} test output(s) found under {a.input}, {len(usable)} with shearing rows plotted")

    with open(os.path.join(a.outdir, "tests.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["test", "path", "status", "RC_pct", "b", "sigma3_kPa", "shear_rows", "plotted", "eps1_end_pct",
                    "phi_p_deg", "eps1_at_peak_pct", "b_measured_median", "peak_fabric_strong_dev", "mean_fn_end_N",
                    "notes"])
        for t in tests:
            ok = t in usable
            row = [t.name, t.h5path, t.status, t.RC, t.b, t.sigma3, t.n_rows, int(ok)]
            if t.usable and t.has("phi_m_deg"):
                pk = peak(t, "phi_m_deg")
                bm = t.cols.get("b_measured", np.array([np.nan]))
                row += [float(t.eps1_pct()[-1]), pk[0], pk[1], float(np.median(bm[len(bm) // 10:])),
                        peak(t, "fabric_strong_dev")[0] if t.has("fabric_strong_dev") else float("nan"),
                        float(t.cols["mean_fn"][-1]) if t.has("mean_fn") else float("nan")]
            else:
                row += [float("nan")] * 6
            row.append("; ".join(t.notes))
            w.writerow([fmt(v) for v in row])

    index = []
    failed = 0
    s3s = sorted({t.sigma3 for t in usable})
    if not s3s:
        log("no test with shearing rows: only empty figures")
        s3s = [float("nan")]
    builders = [lambda: fig05(a.outdir, usable)]
    for s3 in s3s:
        builders += figure_builders(a.outdir, [t for t in usable if t.sigma3 == s3], s3)
    for build in builders:  # each figure on its own: one failure does not stop the others
        try:
            F, fig = build()
            png, csvp = F.write(fig)
            index.append([F.name, os.path.basename(png), os.path.basename(csvp), F.series, len(F.rows),
                          "; ".join(F.notes)])
            log(f"wrote {png}: {F.series} series, {len(F.rows)} rows" + (f" [{'; '.join(F.notes)}]" if F.notes else ""))
        except Exception:
            failed += 1
            log("FIGURE FAILED:\n" + traceback.format_exc())
            plt.close("all")
    index.sort(key=lambda r: r[0])
    with open(os.path.join(a.outdir, "index.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["figure", "png", "csv", "series", "rows", "notes"])
        w.writerows(index)
    with open(os.path.join(a.outdir, "figures.log"), "w") as fh:
        fh.write("\n".join(log_lines) + "\n")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
