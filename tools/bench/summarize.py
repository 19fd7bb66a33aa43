#!/usr/bin/env python3
"""Summarise a tools/bench/bench.sh output folder: medians over the repeats of particle-steps/s
per code and rank count, the ratios ours / peer measured in the same session, parallel efficiency
1 -> 2 ranks, our time per stage, imbalance, ghosts, communication, memory.

usage: summarize.py OUTDIR        writes OUTDIR/summary.md and OUTDIR/summary.csv, prints the md
"""
import csv
import glob
import os
import re
import statistics
import sys

STAGES = ["neighbor", "contacts", "walls", "integrate", "ghosts", "migration", "comm", "stats", "io", "other"]


def parse(path):
    txt = open(path).read()
    name = os.path.basename(path)[:-4]
    wl, code, np_, rep = re.match(r"(\w+?)_([\w-]+)_np(\d+)_r(\d+)$", name).groups()
    r = {"workload": wl, "code": code, "np": int(np_), "rep": int(rep)}
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", txt)
    r["rss_kib"] = int(m.group(1)) if m else None
    if code.startswith("ours"):
        kv = dict(re.findall(r"^(\w+) = (\S+)$", txt, re.M))
        if "seconds" not in kv:
            return None
        r["n"] = int(kv["particles"])
        r["loop_s"] = float(kv["seconds"])
        for k in ("imbalance_particles", "imbalance_cost", "ghosts_total", "forward_bytes_per_step",
                  "messages_per_step", "rebuilds", "Z", "bytes_per_particle", "rss_max_rank_kib"):
            r[k] = float(kv[k]) if k in kv else None
        for s in STAGES:
            r["t_" + s] = float(kv.get("time_" + s, "nan"))
        # every rank's stage times and preemptions (dem_bench since 2026-12-18; absent before)
        for s in ("contacts", "walls", "integrate", "ghosts", "comm"):
            m = re.search(rf"^rank_time_{s} = (.*)$", txt, re.M)
            if m:
                r["rt_" + s] = [float(x) for x in m.group(1).split()]
        m = re.search(r"^rank_preemptions = (.*)$", txt, re.M)
        r["preempt"] = [float(x) for x in m.group(1).split()] if m else None
    else:
        m = re.search(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", txt)
        if not m:
            return None
        r["loop_s"] = float(m.group(1))
        r["n"] = int(m.group(4))
        m2 = re.search(r"^Comm\s*\|\s*[\d.]+\s*\|\s*([\d.]+)\s*\|", txt, re.M)
        r["t_comm_avg"] = float(m2.group(1)) if m2 else None
    r["steps"] = steps = int(re.search(r"(?:--steps|nsteps) (\d+)", txt).group(1))
    r["ps"] = r["n"] * steps / r["loop_s"]
    parse_steal(txt, r)
    return r


def parse_steal(txt, r):
    """Stolen shares (bench.sh since 2026-12-18): r["steal_cpu"] = each CPU's stolen fraction of the
    run's wall time; for ours also r["rank_steal"] = each rank's stolen seconds in the timed steps.
    r["stolen"] = the share of the timed loop lost to steal: one rank, its CPU's share (a peer's
    CPU is not known: the mean over the CPUs); several ranks in lock step, (lower, upper) bounds on
    the share in which some rank was stolen: the largest single share and the sum of them."""
    b = re.search(r"^steal_ticks_before = (.*)$", txt, re.M)
    a = re.search(r"^steal_ticks_after = (.*)$", txt, re.M)
    el = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", txt)
    hz = re.search(r"^clk_tck = (\d+)$", txt, re.M)
    if b and a and el and hz:
        secs = 0.0
        for part in el.group(1).split(":"):
            secs = 60 * secs + float(part)
        d = [(int(y) - int(x)) / int(hz.group(1)) for x, y in zip(b.group(1).split(), a.group(1).split())]
        r["steal_cpu"] = [x / secs for x in d] if secs > 0 else None
    m = re.search(r"^rank_steal_s = (.*)$", txt, re.M)
    stolen_s = [float(x) for x in m.group(1).split()] if m else []
    if stolen_s and min(stolen_s) >= 0:
        r["rank_steal"] = stolen_s
        sh = [x / r["loop_s"] for x in stolen_s]
        r["stolen"] = (sh[0], sh[0]) if len(sh) == 1 else (max(sh), min(1.0, sum(sh)))
    elif r.get("steal_cpu"):
        f = r["steal_cpu"]
        if r["np"] == 1:
            r["stolen"] = (statistics.mean(f), statistics.mean(f))
        else:
            top = sorted(f, reverse=True)[:r["np"]]
            r["stolen"] = (top[0], min(1.0, sum(top)))


def med(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def main():
    out = sys.argv[1]
    rows = [r for r in (parse(p) for p in sorted(glob.glob(os.path.join(out, "*_np*_r*.out")))) if r]
    if not rows:
        sys.exit("no benchmark outputs in " + out)
    groups = {}
    for r in rows:
        groups.setdefault((r["workload"], r["code"], r["np"]), []).append(r)
    lines = []
    mach = open(os.path.join(out, "machine.txt")).read().strip() if os.path.exists(os.path.join(out, "machine.txt")) else ""
    lines += ["# Benchmark summary", "", "```", mach, "```", ""]
    csv_rows = []
    for wl in sorted({k[0] for k in groups}, key=lambda w: (w != "standard", w)):
        keys = sorted([k for k in groups if k[0] == wl], key=lambda k: (k[2], k[1]))
        n = groups[keys[0]][0]["n"]
        lines += [f"## Workload `{wl}` ({n} particles)", "",
                  "| code | ranks | runs | loop s (median) | particle-steps/s | per rank | spread | max RSS / process MiB | bytes/particle (job) |",
                  "|---|---|---|---|---|---|---|---|---|"]
        stat = {}
        for k in keys:
            g = groups[k]
            ps = [r["ps"] for r in g]
            loop = med([r["loop_s"] for r in g])
            p = med(ps)
            spread = (max(ps) - min(ps)) / p
            rss = med([r["rss_kib"] for r in g])
            bpp = rss * 1024 * k[2] / n if rss else None
            stat[k] = p
            lines.append(f"| {k[1]} | {k[2]} | {len(g)} | {loop:.2f} | {p:.3e} | {p / k[2]:.3e} | {100 * spread:.1f} % | "
                         f"{rss / 1024:.0f} | {bpp:.0f} |" if rss else f"| {k[1]} | {k[2]} | {len(g)} | {loop:.2f} | {p:.3e} | | | | |")
            csv_rows.append({"workload": wl, "code": k[1], "ranks": k[2], "runs": len(g), "loop_s": loop,
                             "particle_steps_per_s": p, "spread": spread, "rss_mib": rss / 1024 if rss else "",
                             "bytes_per_particle": bpp or ""})
        lines.append("")
        # ratios
        lines += ["Ratios (medians, same session):", ""]
        for np_ in sorted({k[2] for k in keys}):
            ours = stat.get((wl, "ours", np_))
            peers = {k[1]: v for k, v in stat.items() if k[0] == wl and k[2] == np_ and not k[1].startswith("ours")}
            if ours and peers:
                best = max(peers, key=peers.get)
                parts = ", ".join(f"ours / {c} = {ours / v:.2f}" for c, v in sorted(peers.items()))
                lines.append(f"- {np_} rank(s): {parts}; against the faster peer ({best}): **{ours / peers[best]:.2f}x**")
        ours1 = stat.get((wl, "ours", 1))
        for k, v in sorted(stat.items()):
            if k[0] == wl and k[1].startswith("ours-base-") and ours1:
                lines.append(f"- before/after: ours / {k[1]} (1 rank) = {ours1 / v:.2f}")
        codes = sorted({k[1] for k in keys})
        for c in codes:
            p1, p2 = stat.get((wl, c, 1)), stat.get((wl, c, 2))
            if p1 and p2:
                # best of the repeats as well: on a shared VM the slow runs are the host's, not the code's
                b1 = max(r["ps"] for r in groups[(wl, c, 1)])
                b2 = max(r["ps"] for r in groups[(wl, c, 2)])
                lines.append(f"- parallel efficiency 1 -> 2 ranks, {c}: {100 * p2 / (2 * p1):.1f} % (speed-up {p2 / p1:.2f}; "
                             f"best runs: {100 * b2 / (2 * b1):.1f} %)")
        # the hypervisor's steal: the efficiency with the stolen time taken out of both runs
        for c in codes:
            g1, g2 = groups.get((wl, c, 1), []), groups.get((wl, c, 2), [])
            if g1 and g2 and all(r.get("stolen") for r in g1 + g2):
                s1 = med([r["stolen"][0] for r in g1])
                q1 = med([r["ps"] / (1 - r["stolen"][0]) for r in g1])
                lo = med([r["ps"] / (1 - r["stolen"][0]) for r in g2])
                hi = med([r["ps"] / (1 - r["stolen"][1]) for r in g2])
                lines.append(f"- stolen by the hypervisor, {c}: {100 * s1:.1f} % of the 1-rank loop, "
                             f"{100 * med([r['stolen'][0] for r in g2]):.1f}-{100 * med([r['stolen'][1] for r in g2]):.1f} % of the "
                             f"2-rank loop (some rank stolen); efficiency with it taken out: "
                             f"{100 * lo / (2 * q1):.1f}-{100 * hi / (2 * q1):.1f} %")
        # machine ceiling: two independent 1-rank copies at once (bench.sh run_pair), per repeat
        pair = {}
        for k, g in groups.items():
            if k[0] == wl and k[1] in ("ours-pair0", "ours-pair1"):
                for r in g:
                    pair.setdefault(r["rep"], []).append(r["ps"])
        solo = stat.get((wl, "ours", 1))
        sums = [sum(v) for v in pair.values() if len(v) == 2]
        if sums and solo:
            ceil = med(sums) / (2 * solo)
            lines.append(f"- machine ceiling (two independent 1-rank copies of ours at once, no communication): "
                         f"{100 * ceil:.1f} % of twice the 1-rank rate (median of {len(sums)} repeats)")
            o2 = stat.get((wl, "ours", 2))
            if o2:
                lines.append(f"- ours at 2 ranks against that ceiling: {100 * o2 / med(sums):.1f} %")
        lines.append("")
        # our stages
        ours_keys = [k for k in keys if k[1].startswith("ours")]
        if ours_keys:
            lines += ["Our time per stage (median over repeats of the slowest rank's seconds in the timed steps):", "",
                      "| run | " + " | ".join(STAGES) + " | imbalance (particles / cost) | ghosts | bytes/step | msgs/step | rebuilds |",
                      "|---|" + "---|" * (len(STAGES) + 5)]
            for k in ours_keys:
                g = groups[k]
                st = [med([r["t_" + s] for r in g]) for s in STAGES]
                tot = med([r["loop_s"] for r in g])
                cells = " | ".join(f"{t:.2f} ({100 * t / tot:.0f} %)" for t in st)
                ib = f"{med([r['imbalance_particles'] for r in g]):.3f} / {med([r['imbalance_cost'] for r in g]):.3f}"
                lines.append(f"| {k[1]} np{k[2]} | {cells} | {ib} | {med([r['ghosts_total'] for r in g]):.0f} | "
                             f"{med([r['forward_bytes_per_step'] for r in g]):.0f} | {med([r['messages_per_step'] for r in g]):.0f} | "
                             f"{med([r['rebuilds'] for r in g]):.0f} |")
            lines.append("")
            # each rank of each multi-rank run: who waits, and how often a rank lost its core
            multi = [r for k in ours_keys if k[2] > 1 for r in groups[k] if r.get("rt_comm")]
            if multi:
                lines += ["Each rank of the multi-rank runs (seconds in the timed steps; preempted = times another "
                          "task of this guest took the rank's core; stolen = seconds the hypervisor ran something else on "
                          "the rank's virtual CPU; the other ranks wait for either at the next synchronisation):",
                          "", "| run | rank | contacts | walls | integrate | ghosts | comm | preempted | stolen s |",
                          "|---|---|---|---|---|---|---|---|---|"]
                for r in sorted(multi, key=lambda r: (r["code"], r["np"], r["rep"])):
                    for q in range(r["np"]):
                        cells = " | ".join(f"{r['rt_' + s][q]:.2f}" if r.get("rt_" + s) else "–"
                                           for s in ("contacts", "walls", "integrate", "ghosts", "comm"))
                        pre = f"{r['preempt'][q]:.0f}" if r.get("preempt") else "–"
                        sto = f"{r['rank_steal'][q]:.2f}" if r.get("rank_steal") else "–"
                        lines.append(f"| {r['code']} np{r['np']} r{r['rep']} | {q} | {cells} | {pre} | {sto} |")
                lines.append("")
    md = "\n".join(lines) + "\n"
    open(os.path.join(out, "summary.md"), "w").write(md)
    with open(os.path.join(out, "summary.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(csv_rows[0].keys()))
        w.writeheader()
        w.writerows(csv_rows)
    print(md)


if __name__ == "__main__":
    main()
