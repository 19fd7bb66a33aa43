"""Reading dem_triaxial outputs and expanded sweep folders: the status, config and time series of a
results.h5, a timeseries.csv, a runs.csv, and a sweep's test list and shared preparations.

h5py is imported where a results.h5 is read, so that the sweep commands that read none (expand,
runs) work without it."""
import csv
import glob
import os
import sys
import tomllib

SHEAR_STAGE = 4  # time-series 'stage' code of shearing (2 rearrangement, 3 isotropic)


def as_str(v):
    """An HDF5 attribute value as text (bytes decoded, a one-element array unwrapped)."""
    if isinstance(v, bytes):
        return v.decode()
    import numpy as np
    if isinstance(v, np.ndarray):
        return as_str(v.item())
    return str(v)


def results_path(d):
    """d/results.h5 for a folder, d itself for a path ending in .h5."""
    return d if d.endswith(".h5") else os.path.join(d, "results.h5")


# ----------------------------------------------------------------------------- results.h5

def read_status(path, default="unknown"):
    """The status attribute of a results.h5 (path: the file or its folder; 'complete', 'running', 'halted ...',
    'stopped after isotropic ...', 'failed: ...'), `default` when it has none. Raises OSError when
    HDF5 cannot open the file (missing, truncated, being written)."""
    import h5py
    with h5py.File(results_path(path), "r") as f:
        s = f.attrs.get("status", default)
    return as_str(s)


def folder_status(d, unreadable="unreadable: {e}"):
    """The status of the test or preparation folder d: its results.h5 status attribute ('unknown'
    without one), 'none' without results.h5, `unreadable` (formatted with the error as {e}) when
    HDF5 cannot open it."""
    p = os.path.join(d, "results.h5")
    if not os.path.exists(p):
        return "none"
    try:
        return read_status(p)
    except OSError as e:
        return unreadable.format(e=e)


def read_toml(path):
    """A TOML file (a config, a sweep file) as nested dicts (tomllib; raises its TOMLDecodeError)."""
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def config(attrs):
    """The run's full config (the 'config' attribute of results.h5, TOML) as nested dicts; {}
    without it. `attrs`: the file's attributes (h5py's f.attrs or a dict)."""
    return tomllib.loads(as_str(attrs.get("config", "")))


def text_attr(d, name, default=""):
    """The attribute `name` of a results.h5 (d: the file or its folder) as text, `default` without it."""
    import h5py
    with h5py.File(results_path(d), "r") as f:
        return as_str(f.attrs.get(name, default))


def timeseries(d, stage=None, ndim=None):
    """The /timeseries datasets of a results.h5 (d: the file or its folder) by name, as numpy
    arrays; {} when the file has no /timeseries. With `ndim`, only the datasets of that rank; with
    `stage`, only the rows of that stage code (and only the datasets with one row per step)."""
    import h5py
    with h5py.File(results_path(d), "r") as f:
        if "timeseries" not in f:
            return {}
        g = f["timeseries"]
        ts = {k: g[k][()] for k in g.keys() if ndim is None or g[k].ndim == ndim}
    if stage is None:
        return ts
    if "stage" not in ts:
        return {}
    sel = ts["stage"] == stage
    return {k: v[sel] for k, v in ts.items() if v.ndim >= 1 and v.shape[0] == sel.shape[0]}


def differing(ta, tb):
    """The names, sorted, whose arrays in the two {name: array} (e.g. two timeseries()) are not the
    same bit for bit: on one side only, or of another shape, dtype or bytes."""
    return sorted(k for k in set(ta) | set(tb) if k not in ta or k not in tb or ta[k].shape != tb[k].shape
                  or ta[k].dtype != tb[k].dtype or ta[k].tobytes() != tb[k].tobytes())


def checkpoints(d):
    """The checkpoint files of the output folder d (checkpoints/ckpt_*.h5), oldest first."""
    return sorted(glob.glob(os.path.join(d, "checkpoints", "ckpt_*.h5")))


def snapshot_names(d):
    """The file names of the snapshots of the output folder d (snapshots/*.h5), sorted."""
    return sorted(os.path.basename(p) for p in glob.glob(os.path.join(d, "snapshots", "*.h5")))


def find_results(path):
    """(results.h5 paths, root) of INPUT: a results.h5 file, a test folder holding one, or a folder
    with test folders at any depth (sorted; root: the folder names are relative to)."""
    if os.path.isfile(path):
        return [path], os.path.dirname(os.path.abspath(path))
    if os.path.isfile(os.path.join(path, "results.h5")):
        return [os.path.join(path, "results.h5")], os.path.dirname(os.path.abspath(path))
    found = []
    for dirpath, dirnames, filenames in os.walk(path):
        dirnames.sort()
        if "results.h5" in filenames:
            found.append(os.path.join(dirpath, "results.h5"))
    return sorted(found), os.path.abspath(path)


# ----------------------------------------------------------------------------- CSV files

def read_csv(path):
    """The rows of a CSV file with a header, as dicts."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def timeseries_csv(path):
    """timeseries.csv by column name (float arrays). The names carry their unit (eps1_frac,
    sigma3_Pa; docs/outputs.md); a file written before the unit suffixes has the bare names, read
    as the same."""
    import numpy as np
    with open(path) as f:
        r = csv.reader(f)
        head = next(r)
        rows = [[float(x) for x in row] for row in r if row]
    a = np.array(rows, dtype=float).reshape(len(rows), len(head))
    c = {h: a[:, i] for i, h in enumerate(head)}
    for name, bare in (("eps1_frac", "eps1"), ("sigma3_Pa", "sigma3")):
        if name not in c and bare in c:
            c[name] = c[bare]
    return c


def number(v):
    """float(v); NaN for a blank or a text that is not a number."""
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def summary_rows(sweep):
    """The rows of SWEEP/summary/summary.csv (tools/sweep.py summarize), each with its test folder as
    '_dir'."""
    rows = read_csv(os.path.join(sweep, "summary", "summary.csv"))
    for r in rows:
        r["_dir"] = os.path.join(sweep, r["test"])
    return rows


def read_runs(d):
    """The rows of d/runs.csv (job_scripts/run_one.sh), [] without it."""
    p = os.path.join(d, "runs.csv")
    return read_csv(p) if os.path.exists(p) else []


# ----------------------------------------------------------------------------- sweeps

def flatten(d, prefix=""):
    """Nested tables -> {'section.key': value} (the schema's dotted key names)."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(flatten(v, key))
        else:
            out[key] = v
    return out


def sweep_tests(out):
    """The test names of the expanded sweep OUTDIR (tests.txt); exits with a message without it."""
    p = os.path.join(out, "tests.txt")
    if not os.path.exists(p):
        sys.exit(f"{out}: no tests.txt (expand a sweep first: tools/sweep.py expand SWEEP.toml {out})")
    with open(p) as fh:
        return [l.strip() for l in fh if l.strip()]


def read_preparations(out):
    """{test: preparation key} from OUTDIR/preparations.txt ({} when the tests prepare their own samples)."""
    p = os.path.join(out, "preparations.txt")
    if not os.path.exists(p):
        return {}
    with open(p) as fh:
        return dict(l.split() for l in fh if l.strip())
