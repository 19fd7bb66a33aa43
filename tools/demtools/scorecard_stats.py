"""The statistics of the reproduction scorecard (tools/scorecard.py): rank correlation, the seed
scatter of replicate samples, and comparisons that say 'not resolved' when a difference lies within
that scatter.

A scorecard claim compares values of single samples (one seed per test). Replicate samples of the
same (RC, b, sigma3) with other placement seeds give the scatter of one sample: the pooled standard
deviation sd of a quantity over the cells that have two seeds or more. A comparison is resolved
when its margin exceeds Z = 2 standard deviations of that margin:
  a - b       against Z sqrt(sd_a^2 + sd_b^2)    (two samples)
  a - t       against Z sd_a                      (a sample against a fixed threshold t)
  a trend     the least-squares slope of the series against b, against Z times its standard error
              sd / sqrt(sum (b - mean b)^2)
A comparison gives True or False when resolved and None ('not resolved') when not. Without a
scatter estimate (no replicates) every comparison is resolved, as before replicates existed.
"""
import math

import numpy as np

Z = 2.0
NOT_RESOLVED = "not resolved"


def spearman(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    m = np.isfinite(x) & np.isfinite(y)
    x, y = x[m], y[m]
    if len(x) < 3:
        return float("nan")
    rx = np.argsort(np.argsort(x)).astype(float)
    ry = np.argsort(np.argsort(y)).astype(float)
    if rx.std() == 0 or ry.std() == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def pooled_sd(groups):
    """Pooled standard deviation of groups of replicate values (each group: the seeds of one cell);
    NaN when no group has two finite values."""
    ss, dof = 0.0, 0
    for g in groups:
        v = np.asarray([x for x in g if x is not None and math.isfinite(x)], float)
        if len(v) >= 2:
            ss += float(((v - v.mean()) ** 2).sum())
            dof += len(v) - 1
    return math.sqrt(ss / dof) if dof else float("nan")


def _known(sd):
    return sd is not None and math.isfinite(sd)


def greater(a, b, sd_a=float("nan"), sd_b=float("nan")):
    """a > b, or None when |a - b| is within Z sqrt(sd_a^2 + sd_b^2). sd_b = NaN with a known sd_a
    counts b as exact (a threshold)."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return None
    if _known(sd_a) or _known(sd_b):
        sd = math.sqrt((sd_a if _known(sd_a) else 0.0) ** 2 + (sd_b if _known(sd_b) else 0.0) ** 2)
        if abs(a - b) <= Z * sd:
            return None
    return a > b


def within(a, b, tol, sd_a=float("nan"), sd_b=float("nan")):
    """|a - b| < tol, or None when the distance to the tolerance is within the scatter of a - b."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return None
    d = abs(a - b)
    if _known(sd_a) or _known(sd_b):
        sd = math.sqrt((sd_a if _known(sd_a) else 0.0) ** 2 + (sd_b if _known(sd_b) else 0.0) ** 2)
        if abs(d - tol) <= Z * sd:
            return None
    return d < tol


def trend(bs, vals, sign, sd=float("nan"), rho_min=0.5):
    """The series rises (sign +1) or falls (sign -1) with b: Spearman rho_s * sign > rho_min, or None
    when the least-squares slope is within Z standard errors of zero for a per-sample scatter sd."""
    b = np.asarray(bs, float)
    v = np.asarray(vals, float)
    m = np.isfinite(b) & np.isfinite(v)
    b, v = b[m], v[m]
    if len(b) < 3:
        return None
    rho = spearman(b, v)
    if _known(sd):
        sxx = float(((b - b.mean()) ** 2).sum())
        slope = float(((b - b.mean()) * (v - v.mean())).sum()) / sxx
        if abs(slope) <= Z * sd / math.sqrt(sxx):
            return None
    return bool(math.isfinite(rho) and sign * rho > rho_min)


def argmax_at(bs, vals, target, sd=float("nan")):
    """The series peaks at b = target: True when its maximum is there and exceeds every other point by
    more than Z sqrt(2) sd; False when the maximum lies elsewhere and exceeds the value at target by
    that much; None otherwise (the position of the maximum is within the scatter)."""
    b = list(bs)
    v = np.asarray(vals, float)
    if not len(v) or not np.isfinite(v).any():
        return None
    k = int(np.nanargmax(v))
    at_target = abs(b[k] - target) < 1e-9
    if not _known(sd):
        return at_target
    margin = Z * math.sqrt(2.0) * sd
    if at_target:
        others = [x for i, x in enumerate(v) if i != k and math.isfinite(x)]
        return True if not others or v[k] - max(others) > margin else None
    t = [i for i, x in enumerate(b) if abs(x - target) < 1e-9]
    if not t or not math.isfinite(v[t[0]]):
        return None
    return False if v[k] - v[t[0]] > margin else None


def verdict(flags):
    """yes: every comparison holds; no: none does; partly: the resolved ones disagree; 'not resolved':
    at least one lies within the scatter and the resolved ones do not already disagree (with the
    counts of the resolved yes and no and of those within the scatter, when some are resolved)."""
    flags = [f for f in flags if f != "skip"]
    if not flags:
        return "n/a"
    known = [f for f in flags if f is not None]
    if known and any(known) and not all(known):
        return "partly"
    if len(known) < len(flags):
        if not known:
            return NOT_RESOLVED
        return (f"{NOT_RESOLVED} ({sum(1 for f in known if f)} yes, {sum(1 for f in known if not f)} no, "
                f"{len(flags) - len(known)} within the scatter)")
    return "yes" if all(known) else "no"


def all3(*flags):
    """Every one of several comparisons holds: False if one is False, None if one is not resolved."""
    if any(f is False for f in flags):
        return False
    if any(f is None for f in flags):
        return None
    return True


def in_sd(d, sd):
    """' (d / sd = x)' for the summaries: a difference over the scatter of that difference; '' without one."""
    return f" ({d / sd:+.1f} sd)" if _known(sd) and sd > 0 and math.isfinite(d) else ""
