"""Reading dem_triaxial outputs for tools/figures.py: the config of each results.h5, the shearing
rows of its time series, and the numbers derived from them (peaks, the eq 17 fit of the force PDF)."""
import math
import os

import h5py
import numpy as np

from demtools.readers import SHEAR_STAGE, as_str, config, timeseries


# ----------------------------------------------------------------------------- reading

class Test:
    """One test output: parameters and its shearing rows."""

    def __init__(self, h5path, root):
        self.h5path = h5path
        folder = os.path.dirname(os.path.abspath(h5path))
        rel = os.path.relpath(folder, root) if root else os.path.basename(folder)
        self.name = os.path.basename(folder) if rel in (".", "") else rel
        self.notes = []
        self.cols = {}
        self.pdf_fn = None
        with h5py.File(h5path, "r") as f:
            self.status = as_str(f.attrs.get("status", "unknown"))
            cfg = config(f.attrs)
            has_ts = "timeseries" in f
        self.cfg = cfg
        self.RC = float(cfg.get("sample", {}).get("rubber_content_pct", 0.0))
        self.b = float(cfg.get("shear", {}).get("b", float("nan")))
        self.sigma3 = float(cfg.get("isotropic", {}).get("sigma0_kPa", float("nan")))
        stats = cfg.get("stats", {})
        self.pdf_max = float(stats.get("pdf_max", 6.0))
        if not has_ts:
            self.notes.append("no time series")
            self.n_rows = 0
            return
        ts = timeseries(h5path, stage=SHEAR_STAGE)
        if not ts:
            self.notes.append("time series without a stage column")
            self.n_rows = 0
            return
        self.n_rows = len(ts["stage"])
        self.cols = {k: np.asarray(v, dtype=float) for k, v in ts.items() if v.ndim == 1}
        if "pdf_fn" in ts and ts["pdf_fn"].ndim == 2:
            self.pdf_fn = np.asarray(ts["pdf_fn"], dtype=float)
            self.bins = self.pdf_fn.shape[1]
            self.dx = self.pdf_max / self.bins
            self.pdf_x = (np.arange(self.bins) + 0.5) * self.dx
        # undefined values are stored as 0 (src/stats/micro_stats.cpp); blank them here
        for ty in ("ss", "rs", "rr"):
            c, n = "strong_ratio_" + ty, "Nc_" + ty
            if c in self.cols and n in self.cols:
                self.cols[c] = np.where(self.cols[n] > 0, self.cols[c], np.nan)
        if self.RC == 0.0 and "Zrr" in self.cols:
            self.cols["Zrr"] = np.full_like(self.cols["Zrr"], np.nan)  # eq 13 over Nb,r = 0 rubber particles
        if self.n_rows == 0:
            self.notes.append(f"no shearing rows (stage {SHEAR_STAGE}); status '{self.status}'")
        elif not self.status.startswith("complete"):
            self.notes.append(f"status '{self.status}': shearing incomplete")

    @property
    def usable(self):
        return self.n_rows > 0

    def has(self, col):
        return col in self.cols

    def eps1_pct(self):
        return 100.0 * self.cols["eps1"]

    def label_b(self):
        return f"b = {self.b:g}"

    def label_rc(self):
        return f"RC = {self.RC:g} %"


# ----------------------------------------------------------------------------- derived numbers

def fit_eq17(x, pdf):
    """Eq 17 fit, the same algorithm as dem::fit_eq17 (src/stats/micro_stats.cpp): count-weighted
    least squares of ln P = ln kA - A x on the bins with x > 1 and ln P = ln kB + B ln x on the
    bins with 0 < x <= 1, empty bins skipped, free prefactors. Returns (A, B, kA, kB)."""
    x = np.asarray(x, float)
    pdf = np.asarray(pdf, float)
    ok = (pdf > 0) & (x > 0) & np.isfinite(pdf)

    def line(t, y, w):
        if t.size < 2 or not w.sum() > 0:
            return None
        tm = (w * t).sum() / w.sum()
        ym = (w * y).sum() / w.sum()
        stt = (w * (t - tm) ** 2).sum()
        if not stt > 0:
            return None
        s = (w * (t - tm) * (y - ym)).sum() / stt
        return ym - s * tm, s

    A = B = kA = kB = 0.0
    sa = ok & (x > 1.0)
    sb = ok & (x <= 1.0)
    r = line(x[sa], np.log(pdf[sa]), pdf[sa])
    if r:
        kA, A = math.exp(r[0]), -r[1]
    r = line(np.log(x[sb]), np.log(pdf[sb]), pdf[sb])
    if r:
        kB, B = math.exp(r[0]), r[1]
    return A, B, kA, kB


def eq17_curve(x, A, B, kA, kB):
    x = np.asarray(x, float)
    return np.where(x > 1.0, kA * np.exp(-A * x), kB * np.power(np.maximum(x, 1e-300), B))


def peak(t, col):
    y = t.cols[col]
    k = int(np.nanargmax(y))
    return float(y[k]), float(t.eps1_pct()[k]), k == len(y) - 1
