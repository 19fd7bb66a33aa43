"""The reproduction scorecard (results/SCORECARD.md): each of the paper's claims (docs/physics.md §7, §3,
conclusions 1-5) measured on a sweep's outputs (tools/sweep.py summarize must have run:
SWEEPDIR/summary/summary.csv).

usage: /usr/bin/python3 tools/scorecard.py SWEEPDIR [MORE_SWEEPDIRS (replicate seeds) ...] [--out FILE.md]
           [--sigma3 100 200] [--notes NOTES.md] [--title TEXT] [--replace VARIANT_SWEEP ...]
           [--scatter-sigma3 S] [--b B ...]

--replace: a variant's tests (e.g. another rubber modulus) stand in for every test of the same
(RC, sigma3) series of the other sweeps; the series the variant does not hold keep theirs. The
seed scatter still comes from the replicates of the other sweeps (the variant has none).

The output: a summary table (claim, verdict per sigma3, the measured numbers in short), then the
discussion from NOTES.md (one '## CLAIM' section each: how far off and the likely cause; written
by a person from the numbers, printed verbatim), then the numbers and rules of every claim per sigma3.

For each claim it prints the measured values (per RC, per b) and a mechanical verdict:
  yes      the trend holds in every series it is claimed for
  partly   it holds in some series / for some of the points
  no       it does not hold
The verdict rules are simple and stated with each claim (e.g. "rises with b" = Spearman rank
correlation with b > 0.5); a human reads the numbers, not just the word. Replicate seeds of the
same (RC, b, sigma3), when present, give the seed scatter of one sample (the pooled standard
deviation, 'sd'): a comparison whose margin lies within 2 sd of that margin is 'not resolved', and a
claim that rests on one is 'not resolved' rather than yes or no (tools/demtools/scorecard_stats.py). With
--scatter-sigma3 S every card uses the replicates at S kPa.
"""
import argparse
import math
import os
import re
import sys

import numpy as np

from demtools.readers import SHEAR_STAGE as SHEAR, number as fl, summary_rows, timeseries
from demtools.report import emit
from demtools.scorecard_stats import (NOT_RESOLVED, Z, all3, argmax_at, greater, in_sd, pooled_sd, spearman, trend,
                                      verdict, within)


class Data:
    def __init__(self, sweeps, sigma3, scatter_sigma3=None, replace=(), bs=None):
        self.sweep = sweeps[0]
        rows = []
        for sw in sweeps:
            rows += summary_rows(sw)

        def series(r):
            return fl(r["RC_pct"]), fl(r["sigma3_kPa"])

        measured = [r for r in rows if r["status"] == "complete"]
        for sw in replace:
            new = summary_rows(sw)
            held = {series(r) for r in new if r["status"] == "complete"}
            rows = [r for r in rows if series(r) not in held] + new
        self.all = [r for r in rows if r["status"] == "complete" and (bs is None or any(abs(fl(r["b"]) - b) < 1e-9 for b in bs))]
        self.rows = [r for r in self.all if fl(r["sigma3_kPa"]) == sigma3]
        self.sigma3 = sigma3
        self.rcs = sorted({fl(r["RC_pct"]) for r in self.rows})
        self.bs = sorted({fl(r["b"]) for r in self.rows})
        self.seed0 = fl(next((r["seed"] for r in self.rows if r["_dir"].startswith(self.sweep + os.sep)), 1))
        s3 = sigma3 if scatter_sigma3 is None else scatter_sigma3
        # the replicates of the other sweeps give the scatter, also of a series a variant replaces
        self.scatter_rows = [r for r in measured if fl(r["sigma3_kPa"]) == s3]
        self.scatter_sigma3 = s3
        self._sd = {}

    def sel(self, rc=None, b=None, seed="first"):
        out = [r for r in self.rows if (rc is None or fl(r["RC_pct"]) == rc) and (b is None or fl(r["b"]) == b)]
        if seed == "first":
            out = [r for r in out if fl(r["seed"]) == self.seed0]
        return out

    def series(self, rc, col):
        """(b values, values) of the first seed at this RC."""
        rs = sorted(self.sel(rc=rc), key=lambda r: fl(r["b"]))
        return [fl(r["b"]) for r in rs], [fl(r[col]) for r in rs]

    def value(self, rc, b, col):
        rs = self.sel(rc=rc, b=b)
        return fl(rs[0][col]) if rs else float("nan")

    def spread(self, rc, b, col):
        vals = [fl(r[col]) for r in self.sel(rc=rc, b=b, seed=None)]
        return (max(vals) - min(vals), len(vals)) if len(vals) > 1 else (float("nan"), len(vals))

    def sd(self, rc, f):
        """Seed scatter of one sample of f (a column name or a function of a row) at this RC (None: every
        RC): the pooled standard deviation over the (RC, b) cells with two seeds or more; NaN without."""
        key = (rc, f if isinstance(f, str) else f.__name__)
        if key not in self._sd:
            get = (lambda r: fl(r[f])) if isinstance(f, str) else f
            cells = {}
            for r in self.scatter_rows:
                if rc is None or fl(r["RC_pct"]) == rc:
                    cells.setdefault((fl(r["RC_pct"]), fl(r["b"])), []).append(r)
            self._sd[key] = pooled_sd([[get(r) for r in g] for g in cells.values() if len(g) > 1])
        return self._sd[key]

    def ts(self, r):
        return timeseries(r["_dir"], stage=SHEAR, ndim=1)

    def at_eps(self, r, col, eps_pct):
        c = self.ts(r)
        return float(np.interp(eps_pct, 100 * c["eps1"], c[col]))


def fmt(v, d=3):
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return f"{v:.{d}g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"


def table_by_rc_b(D, col, d=3):
    lines = ["| RC \\ b | " + " | ".join(f"{b:g}" for b in D.bs) + " |", "|---|" + "---|" * len(D.bs)]
    for rc in D.rcs:
        lines.append(f"| {rc:g} % | " + " | ".join(fmt(D.value(rc, b, col), d) for b in D.bs) + " |")
    return "\n".join(lines)


CLAIMS = {  # the paper's claims (docs/physics.md §7; §3.1-3.2; conclusions 1-5), keyed like the sections below
    "M1": "eta(eps1) independent of b at first, then lower for higher b (Fig 4)",
    "M2": "pure sand softens, the mixtures harden (Fig 4)",
    "M3a": "phi_p(b) rises to a maximum at b = 0.6 (sand) / 0.8 (mixtures), then falls (Fig 6a, concl. 2)",
    "M3b": "phi_p(b = 1) > phi_p(b = 0) (Fig 6a)",
    "M4": "b = 0: phi_p falls from RC 0 to 10 %, rises from 10 to 30 %, mixtures below sand (Fig 5, concl. 1)",
    "M4all": "the same RC trend of phi_p at each b (concl. 1)",
    "Z1a": "Zm starts near 4.0 (Fig 7)",
    "Z1b": "Zm rises with b (Fig 7)",
    "Z1c": "Zm(RC 30 %) > Zm(RC 10 %) (Fig 7)",
    "Z2a": "initially Zss > Zrr > Zrs (Figs 8, 9)",
    "Z2b": "Zss and Zrs rise with b (Figs 8, 9)",
    "Z2c": "from RC 10 to 30 %: Zss falls, Zrs and Zrr rise (Figs 8, 9)",
    "S1ss": "strong ratio of ss contacts ~ the overall one (Fig 10)",
    "S1rr": "nearly all rr contacts are strong: rr strong ratio >= 0.8 (Fig 10, concl. 3)",
    "S1rs10": "RC 10 %: rs strong ratio above the overall one (concl. 3)",
    "S1rs30": "RC 30 %: rs strong ratio ~ the overall one (concl. 3)",
    "S2": "the rs strong ratio falls with b while Zrs rises with b (concl. 4)",
    "F1a": "strong fabric: phi1s, phi3s fall with b, phi2s rises with b (Fig 11)",
    "F1b": "peak deviatoric strong fabric falls with b (Figs 13, 14, concl. 5)",
    "F1c": "peak deviatoric strong fabric: sand above both mixtures (Figs 13, 14, concl. 5)",
    "N1b": "<fn> at 15 % rises with b (Fig 17)",
    "N1rc": "<fn> at 15 % rises with RC (Fig 17)",
}


def read_notes(path):
    """'## KEY' sections of a markdown file -> {KEY: text} (the human discussion of each claim)."""
    notes, key = {}, None
    for line in open(path):
        m = re.match(r"^##\s+(\S+)", line)
        if m:
            key = m.group(1)
            notes[key] = ""
        elif key:
            notes[key] += line
    return {k: v.strip() for k, v in notes.items()}


def tables(P, D, title, *parts):
    """The section's title and, for each (text, column) of parts, the text and the RC x b table of the column."""
    P(title)
    for text, col in parts:
        P(text)
        P(table_by_rc_b(D, col))


def card(D, P, S):
    """The numbers and mechanical verdicts of every claim for one sigma3 (P prints a line, S gets a short
    measured summary per claim); returns {claim: verdict}."""
    V = {}
    # ---- macro
    P("### M1 eta(eps1): independent of b at first, then lower for higher b (Fig 4)")
    flags, m1s = [], []
    lines = ["| RC | rho_s(eta, b) at eps1 = 0.25 % | 1 % | 5 % | 10 % | 15 % | rel. spread of eta at 0.25 % |", "|---|---|---|---|---|---|---|"]
    for rc in D.rcs:
        rs = sorted(D.sel(rc=rc), key=lambda r: fl(r["b"]))
        bs = [fl(r["b"]) for r in rs]
        cells = []
        for e in (0.25, 1.0, 5.0, 10.0, 15.0):
            cells.append(spearman(bs, [D.at_eps(r, "eta", e) for r in rs]))
        e0 = [D.at_eps(r, "eta", 0.25) for r in rs]
        rel = (max(e0) - min(e0)) / np.mean(e0) if e0 else float("nan")
        lines.append(f"| {rc:g} % | " + " | ".join(fmt(c, 2) for c in cells) + f" | {fmt(rel, 2)} |")
        e10 = [D.at_eps(r, "eta", 10.0) for r in rs]
        e15 = [D.at_eps(r, "eta", 15.0) for r in rs]
        sd10 = D.sd(rc, lambda r, D=D: D.at_eps(r, "eta", 10.0))
        sd15 = D.sd(rc, lambda r, D=D: D.at_eps(r, "eta", 15.0))
        flags.append(all3(trend(bs, e10, -1, sd10), trend(bs, e15, -1, sd15)))
        m1s.append(f"RC {rc:g}: {fmt(cells[3], 2)} / {fmt(cells[4], 2)}")
    P("\n".join(lines))
    P("\nrho_s = Spearman rank correlation with b. Rule: yes when rho_s < -0.5 at 10 % and 15 % for every RC "
      "(not resolved: the slope of eta against b within 2 standard errors of 0 for the seed scatter of eta).")
    V["M1"] = verdict(flags)
    S["M1"] = "rho_s(eta, b) at 10 % / 15 %: " + "; ".join(m1s)
    P(f"\n**verdict: {V['M1']}**\n")

    tables(P, D, "### M2 pure sand softens, the mixtures harden (Fig 4)",
           ("softening = 100 (phi_p - phi_m(15 %)) / phi_p [%]; peak strain eps1_peak [%]\n", "softening_pct"),
           ("\neps1 at the peak [%]:\n", "eps1_peak_pct"))
    flags, m2s = [], []
    for rc in D.rcs:
        _, s = D.series(rc, "softening_pct")
        sd = D.sd(rc, "softening_pct")
        if rc == 0:
            flags.append(greater(float(np.nanmean(s)), 5.0, sd / math.sqrt(max(1, np.isfinite(s).sum()))))
        else:
            flags.append(all3(*[greater(2.0, x, float("nan"), sd) for x in s]))
        m2s.append(f"RC {rc:g}: {fmt(float(np.nanmean(s)), 2)} ({fmt(float(np.nanmin(s)), 2)}-{fmt(float(np.nanmax(s)), 2)})")
    V["M2"] = verdict(flags)
    S["M2"] = "softening % mean (min-max) over b: " + "; ".join(m2s)
    P(f"\nRule: sand softening > 5 % (mean over b), every mixture test < 2 % (hardening: no drop after the peak); "
      f"not resolved when a value lies within 2 sd of its threshold. "
      f"**verdict: {V['M2']}**\n")

    P("### M3 phi_p(b): rises to a maximum at b = 0.6 (sand) / 0.8 (mixtures), phi_p(1) > phi_p(0) (Fig 6a)")
    P(table_by_rc_b(D, "phi_p_deg"))
    flags3, flags3b = [], []
    lines, m3a, m3b = [], [], []
    for rc in D.rcs:
        bs, v = D.series(rc, "phi_p_deg")
        if not bs:
            continue
        bmax = bs[int(np.nanargmax(v))]
        target = 0.6 if rc == 0 else 0.8
        interior = 0 < bmax < 1
        sd = D.sd(rc, "phi_p_deg")
        flags3.append(argmax_at(bs, v, target, sd))
        b0, b1 = D.value(rc, 0.0, "phi_p_deg"), D.value(rc, 1.0, "phi_p_deg")
        flags3b.append(greater(b1, b0, sd, sd))
        m3a.append(f"RC {rc:g}: b = {bmax:g}")
        m3b.append(f"RC {rc:g}: {fmt(b1 - b0, 2)}{in_sd(b1 - b0, math.sqrt(2) * sd)}")
        sp0 = D.spread(rc, 0.0, "phi_p_deg")
        lines.append(f"- RC {rc:g} %: max at b = {bmax:g} (paper {target:g}; interior maximum: {interior}); "
                     f"phi_p(1) - phi_p(0) = {fmt(b1 - b0)} deg" +
                     (f"; seed sd of phi_p {fmt(sd)} deg (seed spread at b = 0: {fmt(sp0[0])} deg over {sp0[1]} seeds)"
                      if sp0[1] > 1 else ""))
    P("\n" + "\n".join(lines))
    V["M3a"] = verdict(flags3)
    V["M3b"] = verdict(flags3b)
    S["M3a"] = "max of phi_p at " + "; ".join(m3a) + (f"; seed sd of phi_p: " + ", ".join(
        f"RC {rc:g}: {fmt(D.sd(rc, 'phi_p_deg'), 2)}" for rc in D.rcs) + " deg" if math.isfinite(D.sd(None, "phi_p_deg")) else "")
    S["M3b"] = "phi_p(1) - phi_p(0) [deg]: " + "; ".join(m3b)
    P(f"\n**verdict: position of the maximum {V['M3a']}; phi_p(1) > phi_p(0) {V['M3b']}**\n")

    P("### M4 phi_p(RC): falls 0 -> 10 %, rises 10 -> 30 %, mixtures below sand; at b = 0 and at each b (Fig 5, concl. 1)")
    lines = ["| b | phi_p 0 % | 10 % | 30 % | falls 0->10 | rises 10->30 | both below sand |", "|---|---|---|---|---|---|---|"]
    f_all, f_b0 = [], None
    for b in D.bs:
        v = [D.value(rc, b, "phi_p_deg") for rc in (0.0, 10.0, 30.0)]
        if any(math.isnan(x) for x in v):
            continue
        sd = [D.sd(rc, "phi_p_deg") for rc in (0.0, 10.0, 30.0)]
        c = (greater(v[0], v[1], sd[0], sd[1]), greater(v[2], v[1], sd[2], sd[1]),
             all3(greater(v[0], v[1], sd[0], sd[1]), greater(v[0], v[2], sd[0], sd[2])))
        f_all.append(all3(*c))
        if b == 0.0:
            f_b0 = all3(*c)
        lines.append(f"| {b:g} | " + " | ".join(fmt(x) for x in v) + " | " +
                     " | ".join(NOT_RESOLVED if x is None else ("yes" if x else "no") for x in c) + " |")
    P("\n".join(lines))
    for rc in D.rcs:
        sp = D.spread(rc, 0.0, "phi_p_deg")
        if sp[1] > 1:
            vals = [fl(r["phi_p_deg"]) for r in D.sel(rc=rc, b=0.0, seed=None)]
            P(f"- seeds at RC {rc:g} %, b = 0: phi_p = {', '.join(fmt(x) for x in vals)} (spread {fmt(sp[0])} deg)")
    V["M4"] = verdict([f_b0]) if any(fl(r["b"]) == 0.0 for r in D.sel()) else "n/a"
    V["M4all"] = verdict(f_all)
    S["M4"] = "phi_p at b = 0 [deg]: " + ", ".join(f"RC {rc:g}: {fmt(D.value(rc, 0.0, 'phi_p_deg'))}" for rc in D.rcs)
    S["M4all"] = (f"all three parts hold at {sum(1 for f in f_all if f)} of {len(f_all)} b values"
                  + (f", not resolved at {sum(1 for f in f_all if f is None)}" if None in f_all else ""))
    if math.isfinite(D.sd(None, "phi_p_deg")) and all(rc in D.rcs for rc in (0.0, 10.0, 30.0)):
        v = [D.value(rc, 0.0, "phi_p_deg") for rc in (0.0, 10.0, 30.0)]
        sd = [D.sd(rc, "phi_p_deg") for rc in (0.0, 10.0, 30.0)]
        S["M4"] += (f"; 0 -> 10 %: {fmt(v[1] - v[0], 2)}{in_sd(v[1] - v[0], math.hypot(sd[0], sd[1]))}, "
                    f"10 -> 30 %: {fmt(v[2] - v[1], 2)}{in_sd(v[2] - v[1], math.hypot(sd[1], sd[2]))}")
    P(f"\n**verdict: at b = 0 {V['M4']}; at each b {V['M4all']}**\n")

    # ---- micro
    tables(P, D, "### Z1 Zm starts near 4.0, rises with b (b = 0 lowest, b = 1 highest); Zm(30 %) > Zm(10 %) (Fig 7)",
           ("Zm at the start of shearing:\n", "Zm_0"), ("\nZm at 15 %:\n", "Zm_end"))
    fl_b = []
    for rc in D.rcs:
        bs, v = D.series(rc, "Zm_end")
        fl_b.append(trend(bs, v, +1, D.sd(rc, "Zm_end")))
    z0 = [D.value(rc, 0.0, "Zm_0") for rc in D.rcs]
    z30 = np.nanmean(D.series(30.0, "Zm_end")[1]) if 30.0 in D.rcs else float("nan")
    z10 = np.nanmean(D.series(10.0, "Zm_end")[1]) if 10.0 in D.rcs else float("nan")
    n_b = max(1, len(D.bs))
    V["Z1a"] = verdict([within(z, 4.0, 0.3, D.sd(rc, "Zm_0")) for rc, z in zip(D.rcs, z0) if not math.isnan(z)])
    V["Z1b"] = verdict(fl_b)
    V["Z1c"] = verdict([greater(z30, z10, D.sd(30.0, "Zm_end") / math.sqrt(n_b), D.sd(10.0, "Zm_end") / math.sqrt(n_b))])
    S["Z1a"] = "Zm at the start of shearing: " + ", ".join(f"RC {rc:g}: {fmt(z)}" for rc, z in zip(D.rcs, z0))
    S["Z1b"] = "rho_s(Zm(15 %), b): " + "; ".join(f"RC {rc:g}: {fmt(spearman(*D.series(rc, 'Zm_end')), 2)}" for rc in D.rcs)
    S["Z1c"] = (f"mean Zm(15 %): RC 30: {fmt(z30)}, RC 10: {fmt(z10)}"
                + in_sd(z30 - z10, math.hypot(D.sd(30.0, "Zm_end"), D.sd(10.0, "Zm_end")) / math.sqrt(n_b)))
    P(f"\nRules: initial |Zm - 4| < 0.3; rho_s(Zm(15 %), b) > 0.5 per RC; mean Zm(15 %) at 30 % > at 10 %. "
      f"**verdict: start near 4.0 {V['Z1a']} (measured {', '.join(fmt(z) for z in z0)}); rises with b {V['Z1b']}; "
      f"30 % > 10 % {V['Z1c']} ({fmt(z30)} vs {fmt(z10)})**\n")

    P("### Z2 per-type coordination: initially Zss > Zrr > Zrs; Zss, Zrs rise with b; Zss falls and Zrs, Zrr rise from 10 to 30 % (Figs 8, 9)")
    for col in ("Zss_end", "Zrs_end", "Zrr_end"):
        P(f"\n{col}:\n")
        P(table_by_rc_b(D, col))
    lines, z2a, z2b, z2c = [], [], [], []
    f_order, f_b, f_rc = [], [], []
    for rc in [r for r in D.rcs if r > 0]:
        rs = D.sel(rc=rc, b=0.0)
        if rs:
            c = D.ts(rs[0])
            zss, zrs, zrr = c["Zss"][0], c["Zrs"][0], c["Zrr"][0]
            sd = {k: D.sd(rc, lambda r, k=k, D=D: float(D.ts(r)[k][0])) for k in ("Zss", "Zrs", "Zrr")}
            f_order.append(all3(greater(zss, zrr, sd["Zss"], sd["Zrr"]), greater(zrr, zrs, sd["Zrr"], sd["Zrs"])))
            z2a.append(f"RC {rc:g}: Zss {fmt(zss)}, Zrr {fmt(zrr)}, Zrs {fmt(zrs)}")
            lines.append(f"- RC {rc:g} %, start of shearing (b = 0): Zss {fmt(zss)}, Zrr {fmt(zrr)}, Zrs {fmt(zrs)}")
        for col in ("Zss_end", "Zrs_end"):
            bs, v = D.series(rc, col)
            f_b.append(trend(bs, v, +1, D.sd(rc, col)))
            lines.append(f"- RC {rc:g} %: rho_s({col}, b) = {fmt(spearman(bs, v), 2)}")
            z2b.append(f"RC {rc:g} {col[:3]}: {fmt(spearman(bs, v), 2)}")
    if 10.0 in D.rcs and 30.0 in D.rcs:
        for col, sign in (("Zss_end", -1), ("Zrs_end", 1), ("Zrr_end", 1)):
            m10 = np.nanmean(D.series(10.0, col)[1])
            m30 = np.nanmean(D.series(30.0, col)[1])
            s10, s30 = D.sd(10.0, col) / math.sqrt(n_b), D.sd(30.0, col) / math.sqrt(n_b)
            f_rc.append(greater(m30, m10, s30, s10) if sign > 0 else greater(m10, m30, s10, s30))
            z2c.append(f"{col[:3]} {fmt(m10)} -> {fmt(m30)}")
            lines.append(f"- {col} mean over b: 10 % {fmt(m10)}, 30 % {fmt(m30)} (paper: {'falls' if sign < 0 else 'rises'})")
    P("\n" + "\n".join(lines))
    V["Z2a"], V["Z2b"], V["Z2c"] = verdict(f_order), verdict(f_b), verdict(f_rc)
    S["Z2a"] = "start of shearing, b = 0: " + "; ".join(z2a)
    S["Z2b"] = "rho_s(Z(15 %), b): " + "; ".join(z2b)
    S["Z2c"] = "mean over b, RC 10 -> 30: " + "; ".join(z2c)
    P(f"\n**verdict: initial order {V['Z2a']}; Zss, Zrs rise with b {V['Z2b']}; RC trends {V['Z2c']}**\n")

    P("### S1 strong-contact ratios: ss ~ overall; rr >= 0.8 (starts ~1.0); rs > overall at 10 %, ~ overall at 30 % (Fig 10, concl. 3)")
    for col in ("strong_ratio_end", "strong_ratio_ss_end", "strong_ratio_rs_end", "strong_ratio_rr_mean", "strong_ratio_rr_min"):
        P(f"\n{col}:\n")
        P(table_by_rc_b(D, col))
    f_ss, f_rr, f_rs10, f_rs30 = [], [], [], []
    d_ss, v_rr, d_rs = [], [], {10.0: [], 30.0: []}
    def ss_minus_all(r):
        return fl(r["strong_ratio_ss_end"]) - fl(r["strong_ratio_end"])

    def rs_minus_all(r):
        return fl(r["strong_ratio_rs_end"]) - fl(r["strong_ratio_end"])

    for r in D.sel():
        rc = fl(r["RC_pct"])
        if rc > 0:
            f_ss.append(within(ss_minus_all(r), 0.0, 0.03, D.sd(rc, ss_minus_all)))
            d_ss.append(ss_minus_all(r))
            rr = fl(r["strong_ratio_rr_min"])
            f_rr.append(greater(rr, 0.8, D.sd(rc, "strong_ratio_rr_min")) if not math.isnan(rr) else "skip")
            v_rr.append((rr, fl(r["strong_ratio_rr_mean"])))
            d = rs_minus_all(r)
            d_rs.setdefault(rc, []).append(d)
            sd = D.sd(rc, rs_minus_all)
            (f_rs10 if rc == 10 else f_rs30).append(greater(d, 0.02, sd) if rc == 10 else within(d, 0.0, 0.03, sd))
    V["S1ss"], V["S1rr"], V["S1rs10"], V["S1rs30"] = verdict(f_ss), verdict(f_rr), verdict(f_rs10), verdict(f_rs30)
    if d_ss:
        S["S1ss"] = (f"ss - overall at 15 %: {fmt(min(d_ss), 2)} to {fmt(max(d_ss), 2)}" +
                     (f" (seed sd {fmt(D.sd(None, ss_minus_all), 2)})" if math.isfinite(D.sd(None, ss_minus_all)) else ""))
    rr_ok = [x for x in v_rr if not math.isnan(x[0])]
    if rr_ok:
        S["S1rr"] = (f"rr strong ratio: min over shearing {fmt(min(x[0] for x in rr_ok), 2)} to {fmt(max(x[0] for x in rr_ok), 2)}, "
                     f"mean {fmt(min(x[1] for x in rr_ok), 2)} to {fmt(max(x[1] for x in rr_ok), 2)}")
    for rc, k in ((10.0, "S1rs10"), (30.0, "S1rs30")):
        if d_rs.get(rc):
            S[k] = (f"rs - overall at 15 %: {fmt(min(d_rs[rc]), 2)} to {fmt(max(d_rs[rc]), 2)}" +
                    (f" (seed sd {fmt(D.sd(rc, rs_minus_all), 2)})" if math.isfinite(D.sd(rc, rs_minus_all)) else ""))
    P(f"\nRules per mixture test: |ss - overall| < 0.03; min rr over shearing >= 0.8; RC 10: rs - overall > 0.02; "
      f"RC 30: |rs - overall| < 0.03. **verdict: ss ~ overall {V['S1ss']}; rr >= 0.8 {V['S1rr']}; "
      f"rs > overall at 10 % {V['S1rs10']}; rs ~ overall at 30 % {V['S1rs30']}**\n")

    P("### S2 the rs strong ratio falls with b while Zrs rises with b (concl. 4)")
    lines, f, s2 = [], [], []
    for rc in [r for r in D.rcs if r > 0]:
        bs, v = D.series(rc, "strong_ratio_rs_mean")
        bz, z = D.series(rc, "Zrs_end")
        a1, a2 = spearman(bs, v), spearman(bz, z)
        f.append(trend(bs, v, -1, D.sd(rc, "strong_ratio_rs_mean")))
        f.append(trend(bz, z, +1, D.sd(rc, "Zrs_end")))
        s2.append(f"RC {rc:g}: {fmt(a1, 2)} / {fmt(a2, 2)}")
        lines.append(f"- RC {rc:g} %: rho_s(rs strong ratio (mean over shearing), b) = {fmt(a1, 2)}; rho_s(Zrs(15 %), b) = {fmt(a2, 2)}")
    P("\n".join(lines))
    V["S2"] = verdict(f)
    S["S2"] = "rho_s(rs strong ratio, b) / rho_s(Zrs, b): " + "; ".join(s2)
    P(f"\n**verdict: {V['S2']}**\n")

    P("### F1 strong fabric: phi1s and phi3s fall with b, phi2s rises with b (Fig 11); deviatoric strong fabric falls with b and with RC; "
      "peak deviatoric fabric: sand highest, 10 % ~ 30 % (Figs 13, 14, concl. 5)")
    for col in ("fabric_strong_1_end", "fabric_strong_2_end", "fabric_strong_3_end", "fabric_strong_dev_peak", "fabric_strong_dev_end"):
        P(f"\n{col}:\n")
        P(table_by_rc_b(D, col))
    lines, f_b, f_123, f1a, f1b = [], [], [], [], []
    for rc in D.rcs:
        bs, v = D.series(rc, "fabric_strong_dev_peak")
        f_b.append(trend(bs, v, -1, D.sd(rc, "fabric_strong_dev_peak")))
        r1 = spearman(*D.series(rc, "fabric_strong_1_end"))
        r2 = spearman(*D.series(rc, "fabric_strong_2_end"))
        r3 = spearman(*D.series(rc, "fabric_strong_3_end"))
        f_123 += [trend(*D.series(rc, f"fabric_strong_{k}_end"), sg, D.sd(rc, f"fabric_strong_{k}_end"))
                  for k, sg in ((1, -1), (2, +1), (3, -1))]
        f1a.append(f"RC {rc:g}: {fmt(r1, 2)}, {fmt(r2, 2)}, {fmt(r3, 2)}")
        f1b.append(f"RC {rc:g}: {fmt(spearman(bs, v), 2)}")
        lines.append(f"- RC {rc:g} %: rho_s with b: phi1s {fmt(r1, 2)}, phi2s {fmt(r2, 2)}, phi3s {fmt(r3, 2)}, peak dev {fmt(spearman(bs, v), 2)}")
    f_rc = []
    for b in D.bs:
        v = [D.value(rc, b, "fabric_strong_dev_peak") for rc in (0.0, 10.0, 30.0)]
        sd = [D.sd(rc, "fabric_strong_dev_peak") for rc in (0.0, 10.0, 30.0)]
        if not any(math.isnan(x) for x in v):
            f_rc.append(all3(greater(v[0], v[1], sd[0], sd[1]), greater(v[0], v[2], sd[0], sd[2])))
    P("\n".join(lines))
    V["F1a"], V["F1b"], V["F1c"] = verdict(f_123), verdict(f_b), verdict(f_rc)
    S["F1a"] = "rho_s(phi1s, phi2s, phi3s at 15 %, b): " + "; ".join(f1a)
    S["F1b"] = "rho_s(peak dev. strong fabric, b): " + "; ".join(f1b)
    S["F1c"] = (f"sand above both mixtures at {sum(1 for f in f_rc if f)} of {len(f_rc)} b values"
                + (f", not resolved at {sum(1 for f in f_rc if f is None)}" if None in f_rc else ""))
    P(f"\n**verdict: phi1s/phi2s/phi3s trends with b {V['F1a']}; peak deviatoric fabric falls with b {V['F1b']}; "
      f"sand above both mixtures at each b {V['F1c']}**\n")

    P("### N1 <fn> at eps1 = 15 % rises with b (same RC) and with RC (same b) (Fig 17)")
    P(table_by_rc_b(D, "mean_fn_end_N"))
    f_b, f_rc = [], []
    for rc in D.rcs:
        f_b.append(trend(*D.series(rc, "mean_fn_end_N"), +1, D.sd(rc, "mean_fn_end_N")))
    for b in D.bs:
        v = [D.value(rc, b, "mean_fn_end_N") for rc in (0.0, 10.0, 30.0)]
        sd = [D.sd(rc, "mean_fn_end_N") for rc in (0.0, 10.0, 30.0)]
        if not any(math.isnan(x) for x in v):
            f_rc.append(all3(greater(v[1], v[0], sd[1], sd[0]), greater(v[2], v[1], sd[2], sd[1])))
    V["N1b"], V["N1rc"] = verdict(f_b), verdict(f_rc)
    S["N1b"] = "rho_s(<fn>(15 %), b): " + "; ".join(f"RC {rc:g}: {fmt(spearman(*D.series(rc, 'mean_fn_end_N')), 2)}" for rc in D.rcs)
    S["N1rc"] = f"<fn>(0 %) < <fn>(10 %) < <fn>(30 %) at {sum(1 for f in f_rc if f)} of {len(f_rc)} b values; b = 0: " + ", ".join(
        f"{fmt(D.value(rc, 0.0, 'mean_fn_end_N'))} N" for rc in D.rcs)
    if None in f_rc:
        S["N1rc"] += f"; not resolved at {sum(1 for f in f_rc if f is None)} b values (seed sd " + ", ".join(
            f"RC {rc:g}: {fmt(D.sd(rc, 'mean_fn_end_N'), 2)} N" for rc in D.rcs) + ")"
    P(f"\n**verdict: rises with b {V['N1b']}; rises with RC {V['N1rc']}**\n")

    P("### P0 preparation: porosity / void ratio at the start of shearing, particle counts, overlaps")
    P(table_by_rc_b(D, "porosity_0"))
    lines = []
    for rc in D.rcs:
        rs = D.sel(rc=rc, b=0.0)
        if rs:
            r = rs[0]
            lines.append(f"- RC {rc:g} %: {r['n_sand']} sand + {r['n_rubber']} rubber, porosity {fmt(fl(r['porosity_0']), 4)}, "
                         f"void ratio {fmt(fl(r['void_ratio_0']), 4)}, max overlap/radius while shearing "
                         f"{fmt(fl(r['max_overlap_frac_max']))}, rr contacts > 20 % overlap at 15 %: {r['big_overlaps_rr_end']}")
    P("\n".join(lines))
    P("\nStress-path check (sigma3 held by the z walls' servo; docs/physics.md §5.4): sigma3 / target - 1 [%] at the "
      "phi_p peak, and the largest deviation while shearing.\n")
    P("At the peak:\n")
    P(table_by_rc_b(D, "sigma3_dev_peak_pct", 2))
    P("\nLargest while shearing:\n")
    P(table_by_rc_b(D, "sigma3_dev_max_pct", 2))
    bad_pk = [r["test"] for r in D.sel() if abs(fl(r.get("sigma3_dev_peak_pct"))) > 2]
    bad_mx = [r["test"] for r in D.sel() if abs(fl(r.get("sigma3_dev_max_pct"))) > 5]
    P(f"\n- sigma3 off by more than 2 % at the peak (phi_p, eta_peak, peak fabric affected): "
      f"{', '.join(bad_pk) if bad_pk else 'none'}")
    P(f"- sigma3 off by more than 5 % somewhere while shearing (values at 15 % affected): "
      f"{', '.join(bad_mx) if bad_mx else 'none'}")
    S["QC"] = (f"{len(bad_pk)} of {len(D.sel())} tests with abs(sigma3 dev) > 2 % at the peak, "
               f"{len(bad_mx)} with > 5 % while shearing")
    walls = [fl(r["wall_seconds"]) for r in D.all]
    P(f"\nwall time per test (all sigma3): mean {fmt(np.mean(walls))} s, min {fmt(min(walls))}, max {fmt(max(walls))} "
      f"({len(walls)} tests)\n")

    return V


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep", nargs="+", help="the sweep; more folders add replicate seeds (their scatter)")
    ap.add_argument("--out")
    ap.add_argument("--sigma3", type=float, nargs="+", default=[100.0, 200.0],
                    help="confining stresses, one card each (default 100 200)")
    ap.add_argument("--notes", help="markdown with one '## KEY' section per claim: the discussion (causes) "
                                    "printed with the summary table")
    ap.add_argument("--title", default="Reproduction scorecard")
    ap.add_argument("--b", type=float, nargs="+", help="only these b values (e.g. those a variant was run at)")
    ap.add_argument("--replace", nargs="+", default=[], help="variant sweeps whose tests replace the same (RC, sigma3) series")
    ap.add_argument("--scatter-sigma3", type=float, help="judge every card against the replicate seeds at this "
                                                          "sigma3 (default: each card's own)")
    a = ap.parse_args(argv)
    sweeps = [os.path.abspath(x) for x in a.sweep]
    replace = [os.path.abspath(x) for x in a.replace]
    notes = read_notes(a.notes) if a.notes else {}
    cards, verdicts, summaries = [], {}, {}
    for s3 in a.sigma3:
        D = Data(sweeps, s3, a.scatter_sigma3, replace, a.b)
        lines = []
        S = {}
        lines.append(f"## Numbers at sigma3 = {s3:g} kPa ({len(D.rows)} complete tests; RC "
                     f"{', '.join(f'{x:g}' for x in D.rcs)} %; b {', '.join(f'{x:g}' for x in D.bs)})\n")
        if D.rows:
            V = card(D, lines.append, S)
        else:
            V = {}
        verdicts[s3], summaries[s3] = V, S
        cards.append("\n".join(lines))
    D = Data(sweeps, a.sigma3[0], a.scatter_sigma3, replace, a.b)
    out = []
    P = out.append
    scales = sorted({r["scale"] for r in D.all})
    P(f"# {a.title}\n")
    P(f"Generated by `tools/scorecard.py {' '.join(os.path.relpath(x) for x in a.sweep)}"
      + (f" --notes {os.path.relpath(a.notes)}" if a.notes else "")
      + (f" --replace {' '.join(os.path.relpath(x) for x in a.replace)}" if a.replace else "")
      + (f" --scatter-sigma3 {a.scatter_sigma3:g}" if a.scatter_sigma3 is not None else "")
      + (f" --b {' '.join(f'{b:g}' for b in a.b)}" if a.b else "") + "` from `summary/summary.csv` (tools/sweep.py "
      f"summarize) and the time series: {len(D.all)} complete tests, sample.scale {', '.join(scales)}"
      + (f", replicate sweeps {', '.join(os.path.basename(x) for x in sweeps[1:])}" if len(sweeps) > 1 else "")
      + (f", tests replaced by the variant {', '.join(os.path.basename(x) for x in replace)}" if replace else "")
      + ". The verdicts are mechanical (the rule is stated with each claim's numbers below): **yes** = holds in every "
      "series it is claimed for, **partly** = in some, **no** = in none. Read the numbers, not just the word.\n")
    P("## Summary\n")
    P("| claim | the paper | " + " | ".join(f"sigma3 = {s:g}" for s in a.sigma3) + f" | measured (sigma3 = {a.sigma3[0]:g} kPa) |")
    P("|---|---|" + "---|" * len(a.sigma3) + "---|")
    for k, text in CLAIMS.items():
        P(f"| {k} | {text} | " + " | ".join(verdicts[s].get(k, "n/a") for s in a.sigma3) +
          f" | {summaries[a.sigma3[0]].get(k, '')} |")
    P("| QC | sigma3 held constant while shearing (the test's definition) | " +
      " | ".join(summaries[s].get("QC", "") for s in a.sigma3) + " | see 'P0' below |")
    counts = {s: {v: sum(1 for x in verdicts[s].values() if x.split(" (")[0] == v) for v in ("yes", "partly", "no", NOT_RESOLVED)}
              for s in a.sigma3}
    P("\n" + "; ".join(f"sigma3 = {s:g} kPa: {c['yes']} yes, {c['partly']} partly, {c['no']} no, {c[NOT_RESOLVED]} not resolved"
                        for s, c in counts.items()) + ".\n")
    sc = [D for D in (Data(sweeps, s, a.scatter_sigma3, replace, a.b) for s in a.sigma3) if D.scatter_rows]
    if sc and any(math.isfinite(D.sd(None, "phi_p_deg")) for D in sc):
        D0 = sc[0]
        P(f"Seed scatter: the replicate seeds at sigma3 = {D0.scatter_sigma3:g} kPa; a comparison whose margin is within "
          f"{Z:g} standard deviations of that margin is **not resolved** (tools/demtools/scorecard_stats.py). Seed sd of phi_p: "
          + ", ".join(f"RC {rc:g} %: {fmt(D0.sd(rc, 'phi_p_deg'), 2)} deg" for rc in D0.rcs) + ".\n")
    if notes:
        P("## Discussion: disagreements and their likely causes\n")
        for k, text in notes.items():
            title = CLAIMS.get(k, "")
            P(f"### {k}" + (f": {title}" if title else "") + "\n")
            P(text + "\n")
    for c in cards:
        P(c)
    return emit(out, a.out)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
