"""Parameter sweeps of dem_triaxial as batch jobs: expand, status, summarize (issue 6).

usage: /usr/bin/python3 tools/sweep.py expand SWEEP.toml OUTDIR [--set key=value ...] [--dem BIN]
       /usr/bin/python3 tools/sweep.py status OUTDIR [--unfinished-indices]
       /usr/bin/python3 tools/sweep.py test-status TESTDIR
       /usr/bin/python3 tools/sweep.py summarize OUTDIR [--out DIR] [--no-figures]
       /usr/bin/python3 tools/sweep.py runs OUTDIR [--out runs.csv] [--cores 64 ...]

A SWEEP file is TOML (docs/sweeps.md):

    [sweep]
    name = "table1"                      # label of the sweep
    base = "../drivers/configs/x.toml"   # optional base config (relative to the sweep file)
    name_template = "{paper}"            # optional; see below
    [fixed]                              # optional: overrides applied to every test
    "shear.eps1_end_pct" = 15.0
    [axes]                               # the cartesian product of these lists, first axis outermost
    "isotropic.sigma0_kPa" = [100.0, 200.0]
    "sample.rubber_content_pct" = [0.0, 10.0, 30.0]
    "shear.b" = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]

Any config key (src/config/schema.cpp; `dem_triaxial --print-config` lists them) may be an axis or
a fixed value. `expand` writes OUTDIR/<test>/config.toml (the base config, the fixed values, the
`--set` overrides of the command line, then the axis values, with output.dir = that folder), plus
OUTDIR/tests.txt (one test name a line, in product order: line k+1 is SLURM array index k),
OUTDIR/sweep.csv (index, name, axis values), OUTDIR/sweep.toml (the definition as given) and
OUTDIR/sweep.json (everything, incl. the command-line overrides). With --dem (or a dem_triaxial
found in build*/bin) every config is validated by `dem_triaxial CONFIG --print-preparation`, which
also names its preparation (a hash of every key that influences generation, rearrangement and
isotropic compression, and the code version): the tests with one preparation share it, prepared
once in OUTDIR/_prep/<key>/ (config.toml, tests.txt; OUTDIR/preparations.txt lists '<test> <key>').
job_scripts/run_one.sh prepares it before the first of them and shears each from its sample.h5.
--no-shared-preparation: every test prepares its own sample.

Test names: name_template may use {paper} (the paper's label: CS-<sigma3>-b<b> for RC = 0,
RS-<RC>-<sigma3>-b<b> otherwise, e.g. RS-10-100-b0.4), {index} and {<config key>} or
{<config key>:<format spec>}. The default is {paper} followed by -<key><value> for every axis
that the paper's label does not show (e.g. RS-10-100-b0.4-seed3 when sample.seed is swept).
Names must be unique and are checked.

`status` lists each test's status (results.h5 attribute `status`: complete, running, halted ...,
stopped after ..., failed: ...; `none` before its first run), its attempts and wall time (runs.csv,
written by job_scripts/run_one.sh), then the shared preparations. `test-status` prints one test's status word (used by the job scripts).
`summarize` writes OUTDIR/summary/summary.csv and summary.h5 (one row per test: phi_p, eta, eps1
at the peak, eps_v at 15 %, Zm, strong ratios, strong fabric, <fn>, measured b, wall time ...)
and runs tools/figures.py on the sweep into OUTDIR/summary/figures.
`runs` gathers every run of the tests and shared preparations (their runs.csv rows: test, kind,
action, start and end in UTC, wall seconds, ranks, exit code) into one table (--out), and prints
the busy wall time (the union of the runs' intervals), the core time, and for each --cores the
wall time of the same runs at one rank per core (preparations first, then the tests sheared from
them, longest first).
"""
import argparse
import concurrent.futures
import csv
import itertools
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tomllib

from demtools.readers import flatten, folder_status, read_preparations, read_runs, read_toml, sweep_tests
from demtools.sweep_runs import cmd_runs
from demtools.sweep_summary import cmd_summarize

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # the repository
PAPER_AXES = ("isotropic.sigma0_kPa", "sample.rubber_content_pct", "shear.b")


# ----------------------------------------------------------------------------- TOML helpers

def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v) or math.isinf(v):
            raise ValueError(f"cannot write {v} to a config")
        r = repr(v)
        return r if ("." in r or "e" in r or "inf" in r) else r + ".0"
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string is a JSON string for what configs hold
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise ValueError(f"unsupported value {v!r}")


def write_toml(flat, path, header=""):
    sections = {}
    for key, v in flat.items():
        sec, _, name = key.rpartition(".")
        if not sec:
            raise ValueError(f"config key '{key}' has no section (expected section.key)")
        sections.setdefault(sec, []).append((name, v))
    lines = [header.rstrip()] if header else []
    for sec, items in sections.items():
        lines.append(f"[{sec}]")
        lines.extend(f"{n} = {toml_value(v)}" for n, v in items)
        lines.append("")
    with open(path, "w") as fh:
        fh.write("\n".join(lines))


def parse_set(s):
    """--set key=value with a TOML value (bare words are taken as strings)."""
    if "=" not in s:
        sys.exit(f"--set {s}: expected key=value")
    k, v = (x.strip() for x in s.split("=", 1))
    try:
        val = tomllib.loads("v = " + v)["v"]
    except tomllib.TOMLDecodeError:
        val = v
    return k, val


# ----------------------------------------------------------------------------- names

def num(v):
    """Numbers as the paper writes them in labels: 100, 10, 0.4, b with one decimal (b0.0)."""
    if isinstance(v, float) and v.is_integer():
        return str(int(v))
    return f"{v:g}" if isinstance(v, (int, float)) else str(v)


def paper_label(cfg):
    rc = float(cfg.get("sample.rubber_content_pct", 0.0))
    s3 = float(cfg.get("isotropic.sigma0_kPa", 100.0))
    b = float(cfg.get("shear.b", 0.5))
    bs = f"{b:.1f}" if round(b, 1) == b else f"{b:g}"
    return (f"CS-{num(s3)}-b{bs}" if rc == 0 else f"RS-{num(rc)}-{num(s3)}-b{bs}")


def default_template(axes):
    t = "{paper}"
    for k in axes:
        if k not in PAPER_AXES:
            t += "-" + k.rsplit(".", 1)[-1].replace("_", "") + "{" + k + "}"
    return t


def render_name(template, cfg, index):
    def sub(m):
        key, spec = m.group(1), m.group(2)
        if key == "paper":
            return paper_label(cfg)
        if key == "index":
            return format(index, spec) if spec else str(index)
        if key not in cfg:
            sys.exit(f"name_template: unknown key '{key}' (not in the config of test {index})")
        v = cfg[key]
        return format(v, spec) if spec else num(v)
    name = re.sub(r"\{([A-Za-z0-9_.]+)(?::([^}]*))?\}", sub, template)
    if not re.fullmatch(r"[A-Za-z0-9_.+=-]+", name):
        sys.exit(f"test name '{name}' (from '{template}') must use only letters, digits and _ . + = -")
    return name


# ----------------------------------------------------------------------------- expand

def find_dem(explicit):
    if explicit:
        return explicit
    for b in ("build-release", "build"):
        p = os.path.join(REPO, b, "bin", "dem_triaxial")
        if os.access(p, os.X_OK):
            return p
    return None


def cmd_expand(a):
    spec = read_toml(a.sweep)
    unknown = set(spec) - {"sweep", "fixed", "axes"}
    if unknown:
        sys.exit(f"{a.sweep}: unknown table(s) {sorted(unknown)} (expected [sweep], [fixed], [axes])")
    meta = spec.get("sweep", {})
    axes = flatten(spec.get("axes", {})) if spec.get("axes") else {}
    # quoted dotted keys ("shear.b") arrive as one key; bare dotted keys as nested tables: both flatten
    if not axes:
        sys.exit(f"{a.sweep}: [axes] is empty")
    for k, vals in axes.items():
        if not isinstance(vals, list) or not vals:
            sys.exit(f"{a.sweep}: axis '{k}' must be a non-empty list")
    fixed = flatten(spec.get("fixed", {}))
    sets = dict(parse_set(s) for s in a.set)
    for k in sets:
        if k in axes:
            sys.exit(f"--set {k}: '{k}' is an axis of the sweep; edit the sweep file instead")
    base = {}
    base_path = meta.get("base")
    if base_path:
        if not os.path.isabs(base_path):
            base_path = os.path.join(os.path.dirname(os.path.abspath(a.sweep)), base_path)
        base = flatten(read_toml(base_path))
    template = meta.get("name_template") or default_template(axes)

    out = os.path.abspath(a.outdir)
    if os.path.exists(os.path.join(out, "tests.txt")) and not a.force:
        old = json.load(open(os.path.join(out, "sweep.json"))) if os.path.exists(os.path.join(out, "sweep.json")) else {}
        if old.get("fixed") != fixed or old.get("set") != sets or old.get("axes") != axes or old.get("base") != base:
            sys.exit(f"{out} already holds a different sweep (pass --force to rewrite its configs)")
    dem = None if a.no_validate else find_dem(a.dem)

    # every name is made and checked before anything is written: a sweep refused here leaves no trace
    keys = list(axes)
    tests = []
    for index, combo in enumerate(itertools.product(*(axes[k] for k in keys))):
        cfg = dict(base)
        cfg.update(fixed)
        cfg.update(sets)
        cfg.update(dict(zip(keys, combo)))
        name = render_name(template, cfg, index)
        cfg["output.dir"] = os.path.join(out, name)
        tests.append((index, name, dict(zip(keys, combo)), cfg))
    names = [t[1] for t in tests]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        clash = "; ".join(f"{n} = " + " and ".join("(" + ", ".join(f"{k} = {num(v)}" for k, v in t[2].items()) + ")"
                                                   for t in tests if t[1] == n) for n in dup)
        sys.exit(f"{a.sweep}: name_template '{template}' gives duplicate names (two or more tests, one name): {clash}; give the "
                 f"template a placeholder that tells them apart (e.g. {{index}}) or remove the repeated axis value; "
                 f"nothing written")
    fresh = not os.path.exists(out)  # an invalid sweep leaves no folder it made behind
    os.makedirs(out, exist_ok=True)

    for index, name, point, cfg in tests:
        d = os.path.join(out, name)
        os.makedirs(d, exist_ok=True)
        header = (f"# test {name} (index {index}) of sweep '{meta.get('name', '')}', expanded by tools/sweep.py from "
                  f"{os.path.abspath(a.sweep)}\n# axes: " + ", ".join(f"{k} = {num(v)}" for k, v in point.items()) +
                  "\n# run: job_scripts/run_one.sh " + out + " " + name + "\n")
        write_toml(cfg, os.path.join(d, "config.toml"), header)
    prep_of = {}
    if dem:
        # validates every config (as a run would) and names its preparation; one process per core,
        # the first invalid test in sweep order is the one reported
        env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")

        def probe(name):
            return subprocess.run([dem, os.path.join(out, name, "config.toml"), "--print-preparation"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)

        with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            results = list(pool.map(probe, names))
        for name, r in zip(names, results):
            if r.returncode != 0:
                if fresh:
                    shutil.rmtree(out, ignore_errors=True)
                sys.exit(f"config of test {name} is invalid:\n{r.stderr.strip()}" +
                         ("" if fresh else f"\n(the configs are written in {out}; fix the sweep and expand again)"))
            m = re.match(r'preparation_key = "([0-9a-f]+)"', r.stdout)
            if not m:
                sys.exit(f"{dem} --print-preparation gave no preparation key for test {name}:\n{r.stdout[:200]}")
            prep_of[name] = m.group(1)
    groups = {}
    if dem and not a.no_shared_preparation:
        for index, name, point, cfg in tests:
            groups.setdefault(prep_of[name], []).append(name)
        write_preparations(out, groups, {t[1]: t for t in tests}, meta, a.sweep)
    else:
        for f in ("preparations.txt",):
            if os.path.exists(os.path.join(out, f)):
                os.remove(os.path.join(out, f))
    with open(os.path.join(out, "tests.txt"), "w") as fh:
        fh.write("\n".join(names) + "\n")
    with open(os.path.join(out, "sweep.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["index", "name"] + keys)
        for index, name, point, _ in tests:
            w.writerow([index, name] + [point[k] for k in keys])
    if os.path.abspath(a.sweep) != os.path.join(out, "sweep.toml"):
        shutil.copyfile(a.sweep, os.path.join(out, "sweep.toml"))
    with open(os.path.join(out, "sweep.json"), "w") as fh:
        json.dump({"name": meta.get("name", ""), "definition": os.path.abspath(a.sweep), "base": base,
                   "base_path": base_path, "fixed": fixed, "set": sets, "axes": axes, "name_template": template,
                   "tests": names, "preparations": groups}, fh, indent=1)
    print(f"{len(tests)} tests in {out} ({' x '.join(str(len(axes[k])) for k in keys)}: {', '.join(keys)})"
          + (f"; configs validated by {dem}" if dem else "; configs NOT validated (no dem_triaxial found)"))
    if groups:
        print(f"{len(groups)} preparation(s) in {out}/_prep, each prepared once and shared by its tests "
              f"({', '.join(str(len(v)) for v in groups.values())} tests)")
    else:
        print("no shared preparations: every test prepares its own sample"
              + ("" if dem else " (no dem_triaxial to name the preparations)"))
    return 0


def write_preparations(out, groups, by_name, meta, sweep_path):
    """OUTDIR/_prep/<key>/config.toml (the first test's config; every preparation key is the same in each
    test of the group, the rest is not read before shearing) and OUTDIR/preparations.txt ('<test> <key>')."""
    for key, members in groups.items():
        d = os.path.join(out, "_prep", key)
        os.makedirs(d, exist_ok=True)
        cfg = dict(by_name[members[0]][3])
        cfg["output.dir"] = d
        header = (f"# preparation {key} of sweep '{meta.get('name', '')}' ({os.path.abspath(sweep_path)}): generation, "
                  f"rearrangement and isotropic compression, shared by {len(members)} test(s):\n# "
                  + ", ".join(members) + "\n# run: dem_triaxial config.toml --stop-after isotropic "
                  "(job_scripts/run_one.sh does it before the first of these tests)\n")
        write_toml(cfg, os.path.join(d, "config.toml"), header)
        with open(os.path.join(d, "tests.txt"), "w") as fh:
            fh.write("\n".join(members) + "\n")
    with open(os.path.join(out, "preparations.txt"), "w") as fh:
        for key, members in groups.items():
            for n in members:
                fh.write(f"{n} {key}\n")


# ----------------------------------------------------------------------------- status

def cmd_status(a):
    out = os.path.abspath(a.outdir)
    names = sweep_tests(out)
    unfinished = []
    counts = {}
    rows = []
    for i, n in enumerate(names):
        st = folder_status(os.path.join(out, n))
        word = st.split(":")[0].split()[0] if st else "none"
        counts[word] = counts.get(word, 0) + 1
        runs = read_runs(os.path.join(out, n))
        wall = sum(float(r["wall_seconds"]) for r in runs if r.get("wall_seconds"))
        rows.append((i, n, st, len(runs), wall))
        if word != "complete":
            unfinished.append(i)
    if a.unfinished_indices:
        print(",".join(str(i) for i in unfinished))
        return 0
    preps = read_preparations(out)
    pstat = {k: folder_status(os.path.join(out, "_prep", k)) for k in sorted(set(preps.values()))}
    w = max(len(n) for n in names)
    print(f"{'idx':>4}  {'test':<{w}}  {'runs':>4}  {'wall_s':>8}  status")
    for i, n, st, nr, wall in rows:
        note = ""
        if st == "none" and n in preps and pstat[preps[n]].startswith("failed"):
            note = f" (its preparation {preps[n]} failed)"
        print(f"{i:>4}  {n:<{w}}  {nr:>4}  {wall:>8.1f}  {st}{note}")
    if pstat:
        print("preparations (_prep/<key>, each shared by its tests):")
        for k, st in pstat.items():
            runs = read_runs(os.path.join(out, "_prep", k))
            wall = sum(float(r["wall_seconds"]) for r in runs if r.get("wall_seconds"))
            nt = sum(1 for v in preps.values() if v == k)
            print(f"      {k}  {nt:>3} tests  {len(runs):>4}  {wall:>8.1f}  {(st.splitlines() or [''])[0]}")
    print("; ".join(f"{v} {k}" for k, v in sorted(counts.items())) + f" (of {len(names)})")
    return 0


def cmd_test_status(a):
    print(folder_status(a.testdir))
    return 0


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    e = sub.add_parser("expand", help="expand a sweep file into one folder per test")
    e.add_argument("sweep")
    e.add_argument("outdir")
    e.add_argument("--set", action="append", default=[], help="override a key in every test (key=value)")
    e.add_argument("--dem", help="dem_triaxial binary used to validate the configs")
    e.add_argument("--no-validate", action="store_true")
    e.add_argument("--force", action="store_true", help="rewrite the configs of a folder holding another sweep")
    e.add_argument("--no-shared-preparation", action="store_true",
                   help="every test prepares its own sample (default: tests with equal preparation keys share one)")
    s = sub.add_parser("status", help="status of every test of an expanded sweep")
    s.add_argument("outdir")
    s.add_argument("--unfinished-indices", action="store_true", help="print the indices of the tests not complete")
    t = sub.add_parser("test-status", help="status word of one test folder")
    t.add_argument("testdir")
    m = sub.add_parser("summarize", help="summary table (CSV + HDF5) and figures of a sweep")
    m.add_argument("outdir")
    m.add_argument("--out", help="folder for the summary (default OUTDIR/summary)")
    m.add_argument("--no-figures", action="store_true")
    r = sub.add_parser("runs", help="every run of the sweep in one table, busy wall time, projection to more cores")
    r.add_argument("outdir")
    r.add_argument("--out", help="write the run table (CSV) here")
    r.add_argument("--cores", type=int, nargs="+", default=[64], help="project the wall time to these core counts")
    a = ap.parse_args(argv)
    return {"expand": cmd_expand, "status": cmd_status, "test-status": cmd_test_status,
            "summarize": cmd_summarize, "runs": cmd_runs}[a.cmd](a)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
