#!/usr/bin/python3
"""Sweep expansion test (issue 6): tools/sweep.py expand on job_scripts/table1.toml and on small
sweep files with a seed axis, a name template, duplicate names and a bad key.

Checks: 36 Table 1 tests in product order (sigma3 outermost, b innermost) with the paper's labels;
every config.toml holds the base/fixed/--set/axis values and its own output.dir and is accepted
by `dem_triaxial --print-config` (which prints the values back); tests.txt and sweep.csv agree;
a swept seed appears in the names; duplicate names, an axis overridden by --set and an unknown
config key are refused with a non-zero exit. Exit 0 when all pass.

usage: test_expand.py --repo REPO --dem BIN --work DIR
"""
import csv
import os
import subprocess
import sys
import tomllib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import args, check, fresh_dir, summary  # noqa: E402


def main():
    a = args()
    sweep_py = a.sweep_py
    fresh_dir(a.work)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")

    def expand(spec, out, *extra):
        return subprocess.run(["/usr/bin/python3", sweep_py, "expand", spec, out, "--dem", a.dem, *extra], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    # Table 1
    out = os.path.join(a.work, "table1")
    r = expand(os.path.join(a.repo, "job_scripts", "table1.toml"), out, "--set", "sample.scale=0.4")
    check(r.returncode == 0, f"expand table1.toml ({r.stdout.strip()} {r.stderr.strip()})")
    names = open(os.path.join(out, "tests.txt")).read().split()
    check(len(names) == 36 and len(set(names)) == 36, f"36 unique test names ({len(names)})")
    expect = []
    for s3 in (100, 200):
        for rc in (0, 10, 30):
            for b in ("0.0", "0.2", "0.4", "0.6", "0.8", "1.0"):
                expect.append(f"CS-{s3}-b{b}" if rc == 0 else f"RS-{rc}-{s3}-b{b}")
    check(names == expect, f"the paper's labels in product order (first {names[:3]}, last {names[-1]})")
    rows = list(csv.DictReader(open(os.path.join(out, "sweep.csv"))))
    check([r["name"] for r in rows] == names and [int(r["index"]) for r in rows] == list(range(36)),
          "sweep.csv lists the same tests with indices 0..35")
    for i in (0, 8, 35):
        n = names[i]
        cfg = tomllib.load(open(os.path.join(out, n, "config.toml"), "rb"))
        row = rows[i]
        ok = (cfg["sample"]["scale"] == 0.4 and cfg["shear"]["eps1_end_pct"] == 15.0
              and cfg["isotropic"]["sigma0_kPa"] == float(row["isotropic.sigma0_kPa"])
              and cfg["sample"]["rubber_content_pct"] == float(row["sample.rubber_content_pct"])
              and cfg["shear"]["b"] == float(row["shear.b"])
              and cfg["output"]["dir"] == os.path.join(out, n))
        check(ok, f"{n}/config.toml: --set scale, fixed eps1_end, axis values, output.dir ({cfg})")
        p = subprocess.run([a.dem, os.path.join(out, n, "config.toml"), "--print-config"], env=env,
                           stdout=subprocess.PIPE, text=True)
        full = tomllib.loads(p.stdout)
        check(p.returncode == 0 and full["shear"]["b"] == float(row["shear.b"]) and full["sample"]["scale"] == 0.4,
              f"{n}: dem_triaxial reads the config back with its values")
    # a second expand of the same sweep is allowed (same definition); a different one is refused
    # prepare once, shear many: the six b of one (RC, sigma3) share one preparation; the six groups differ
    preps = dict(l.split() for l in open(os.path.join(out, "preparations.txt")) if l.strip())
    check(sorted(preps) == sorted(names), "preparations.txt names a preparation for every test")
    groups = {}
    for n in names:
        groups.setdefault(preps.get(n), []).append(n)
    want = {tuple(expect[k:k + 6]) for k in range(0, 36, 6)}
    check({tuple(v) for v in groups.values()} == want,
          f"6 preparations, one per (RC, sigma3), each shared by its 6 b ({len(groups)} groups)")
    for key, members in groups.items():
        pc = tomllib.load(open(os.path.join(out, "_prep", str(key), "config.toml"), "rb"))
        first = tomllib.load(open(os.path.join(out, members[0], "config.toml"), "rb"))
        same = all(pc[s][k] == first[s][k] for s in first for k in first[s] if (s, k) != ("output", "dir"))
        check(same and pc["output"]["dir"] == os.path.join(out, "_prep", key) and
              open(os.path.join(out, "_prep", key, "tests.txt")).read().split() == members,
              f"_prep/{key}: the config of {members[0]} with its own output.dir, and its tests listed")
    check("6 preparation(s)" in r.stdout, f"expand reports the preparations ({r.stdout.strip().splitlines()[-1]})")
    r = expand(os.path.join(a.repo, "job_scripts", "table1.toml"), os.path.join(a.work, "t1own"), "--set",
               "sample.scale=0.4", "--no-shared-preparation")
    check(r.returncode == 0 and not os.path.exists(os.path.join(a.work, "t1own", "preparations.txt")) and
          not os.path.exists(os.path.join(a.work, "t1own", "_prep")),
          "--no-shared-preparation: no preparations.txt and no _prep/ (every test prepares its own sample)")
    # a --set that makes every config invalid (snapshots beyond the end of shearing)
    # is refused at expansion, naming the keys, not reported as validated
    r = expand(os.path.join(a.repo, "job_scripts", "table1.toml"), os.path.join(a.work, "t1eps5"), "--set",
               "shear.eps1_end_pct=5")
    check(r.returncode != 0 and "shear.snapshot_strains_pct" in r.stderr and "shear.eps1_end_pct" in r.stderr
          and "validated" not in r.stdout and not os.path.exists(os.path.join(a.work, "t1eps5")),
          f"--set shear.eps1_end_pct=5 with snapshots at 15 % is refused at expansion, no folder left "
          f"({r.stderr.strip()[-200:]})")
    r = expand(os.path.join(a.repo, "job_scripts", "table1.toml"), out, "--set", "sample.scale=0.4")
    check(r.returncode == 0, "re-expanding the same sweep into its folder is allowed")
    r = expand(os.path.join(a.repo, "job_scripts", "table1.toml"), out, "--set", "sample.scale=0.5")
    check(r.returncode != 0 and "different sweep" in r.stderr, f"a different sweep into the same folder is refused "
          f"({r.stderr.strip()})")

    # a seed axis: names carry it
    spec = os.path.join(a.work, "seeds.toml")
    open(spec, "w").write('[sweep]\nname = "seeds"\n[axes]\n"sample.rubber_content_pct" = [10.0]\n'
                          '"shear.b" = [0.4]\n"sample.seed" = [1, 2, 3]\n')
    r = expand(spec, os.path.join(a.work, "seeds"))
    names = open(os.path.join(a.work, "seeds", "tests.txt")).read().split() if r.returncode == 0 else []
    check(names == ["RS-10-100-b0.4-seed1", "RS-10-100-b0.4-seed2", "RS-10-100-b0.4-seed3"],
          f"a swept seed is in the default names ({names} {r.stderr.strip()})")
    # a template, base config and fixed values
    spec = os.path.join(a.work, "tmpl.toml")
    open(spec, "w").write('[sweep]\nbase = "' + os.path.join(a.repo, "drivers", "configs", "main_job.toml") + '"\n'
                          'name_template = "rc{sample.rubber_content_pct}_b{shear.b:.2f}_{index:03d}"\n'
                          '[fixed]\n"shear.eps1_end_pct" = 6.0\n[axes]\n"shear.b" = [0.25, 0.75]\n')
    r = expand(spec, os.path.join(a.work, "tmpl"))
    names = open(os.path.join(a.work, "tmpl", "tests.txt")).read().split() if r.returncode == 0 else []
    check(names == ["rc10_b0.25_000", "rc10_b0.75_001"], f"name_template with formats and {{index}} ({names})")
    if names:
        cfg = tomllib.load(open(os.path.join(a.work, "tmpl", names[1], "config.toml"), "rb"))
        check(cfg["sample"]["rubber_content_pct"] == 10.0 and cfg["shear"]["eps1_end_pct"] == 6.0
              and cfg["shear"]["b"] == 0.75 and cfg["shear"]["snapshot_strains_pct"] == [0.0, 2.5, 5.0],
              "base config values kept, fixed values override them, axis values override both")
    # refusals
    spec = os.path.join(a.work, "dup.toml")
    open(spec, "w").write('[sweep]\nname_template = "{paper}"\n[axes]\n"shear.b" = [0.4]\n"sample.seed" = [1, 2]\n')
    r = expand(spec, os.path.join(a.work, "dup"))
    check(r.returncode != 0 and "duplicate" in r.stderr, f"duplicate names refused ({r.stderr.strip()})")
    spec = os.path.join(a.work, "badkey.toml")
    open(spec, "w").write('[axes]\n"shear.bb" = [0.4, 0.5]\n')
    r = expand(spec, os.path.join(a.work, "badkey"))
    check(r.returncode != 0 and "shear.bb" in r.stderr, f"unknown config key refused ({r.stderr.strip()[-160:]})")
    spec = os.path.join(a.work, "badval.toml")
    open(spec, "w").write('[axes]\n"shear.b" = [0.4, 1.5]\n')
    r = expand(spec, os.path.join(a.work, "badval"))
    check(r.returncode != 0 and "shear.b" in r.stderr, f"out-of-range value refused ({r.stderr.strip()[-160:]})")
    r = expand(os.path.join(a.repo, "job_scripts", "table1.toml"), os.path.join(a.work, "t2"), "--set", "shear.b=0.3")
    check(r.returncode != 0 and "axis" in r.stderr, "--set of an axis refused")

    return summary()


if __name__ == "__main__":
    sys.exit(main())
