#!/usr/bin/env python3
"""Summarise a tools/bench/production.sh folder: medians over the repeats of the shearing stage's
particle-steps/s (dem_triaxial, timing.csv) and of dem_bench on the same sample, their ratio, and
the peak RSS of the largest process of each.

usage: production_summary.py OUTDIR      writes OUTDIR/summary.md and OUTDIR/summary.csv, prints the md
"""
import csv
import glob
import os
import re
import statistics
import sys


def kv(path):
    return dict(re.findall(r"^(\w+) = (\S+)$", open(path).read(), re.M))


def main(out):
    lines = ["# Production against kernel: full-size shearing stage", "",
             open(os.path.join(out, "machine.txt")).read().strip().replace("\n", "  \n"), "",
             "| ranks | particles | dem_triaxial shearing [particle-steps/s] | dem_bench, same sample "
             "[particle-steps/s] | production / kernel | peak RSS of the largest process, production / kernel "
             "[MiB] | the same per particle of that process [kB] |",
             "|---|---|---|---|---|---|---|"]
    rows = []
    ranks = sorted({int(m) for m in re.findall(r"production_np(\d+)_r\d+\.log",
                                                " ".join(os.listdir(out)))})
    for np_ in ranks:
        prod, bench, prss, brss, n = [], [], [], [], 0
        for log in sorted(glob.glob(os.path.join(out, f"production_np{np_}_r*.log"))):
            d = log[:-4]
            t = [r for r in csv.DictReader(open(d + "/timing.csv")) if r["stage"] == "shear"][-1]
            prod.append(float(t["particle_steps_per_s"]))
            n = int(t["particles"])
            m = re.search(r"max_rss_kib = (\d+)", open(log).read())
            if m:
                prss.append(int(m.group(1)))
            k = kv(log.replace("production_", "bench_").replace(".log", ".out"))
            bench.append(float(k["particle_steps_per_s"]))
            brss.append(int(k["rss_max_rank_kib"]))
        if not prod:
            continue
        p, b = statistics.median(prod), statistics.median(bench)
        mib = lambda x: max(x) / 1024 if x else float("nan")
        # the largest process holds about n / ranks particles
        kb = lambda x: max(x) * 1024 / (n / np_) / 1000 if x else float("nan")
        lines.append(f"| {np_} | {n} | {p:.3e} | {b:.3e} | {p / b:.3f} | {mib(prss):.1f} / {mib(brss):.1f} | "
                     f"{kb(prss):.2f} / {kb(brss):.2f} |")
        rows.append({"ranks": np_, "particles": n, "production": p, "kernel": b, "ratio": p / b,
                     "production_rss_mib": mib(prss), "kernel_rss_mib": mib(brss),
                     "production_kB_per_particle": kb(prss), "kernel_kB_per_particle": kb(brss),
                     "repeats": len(prod)})
    lines += ["", "Medians over the repeats. Peak RSS: VmHWM of the largest process (dem_bench) and the "
              "largest child of mpirun (/usr/bin/time); per particle: over the n / ranks particles that "
              "process holds, so at 2 ranks each process's fixed part (libraries, MPI) counts twice "
              "per particle. The production rate is the shearing stage's own (timing.csv: the stage's wall "
              "time with its statistics, time series, snapshots and servo reductions)."]
    open(os.path.join(out, "summary.md"), "w").write("\n".join(lines) + "\n")
    with open(os.path.join(out, "summary.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    print("\n".join(lines))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
