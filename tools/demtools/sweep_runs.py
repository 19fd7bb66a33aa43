"""The run log of a whole sweep: every run of every test and shared preparation in one table, the
time the machine was busy with them, and the wall time the same runs would take on a node with
more cores (`tools/sweep.py runs OUTDIR`)."""
import csv
import datetime
import os

from demtools.readers import read_preparations, read_runs, sweep_tests

COLUMNS = ["test", "kind", "action", "attempt", "start_utc", "end_utc", "wall_seconds", "ranks", "exit_code",
           "host", "launcher", "job_id"]


def _utc(s):
    return datetime.datetime.strptime(s, "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=datetime.timezone.utc)


def collect(out):
    """Every runs.csv row of the sweep's tests and preparations, in start order."""
    rows = []
    names = sweep_tests(out)
    preps = read_preparations(out)
    for n in names:
        for r in read_runs(os.path.join(out, n)):
            rows.append(dict(r, test=n, kind="test"))
    for k in sorted(set(preps.values())):
        for r in read_runs(os.path.join(out, "_prep", k)):
            rows.append(dict(r, test=f"_prep/{k}", kind="preparation"))
    rows.sort(key=lambda r: (r.get("start_utc", ""), r["test"]))
    return rows, names, preps


def busy_seconds(rows):
    """Length of the union of the runs' [start, end] intervals: the time the machine was busy."""
    iv = sorted((_utc(r["start_utc"]), _utc(r["end_utc"])) for r in rows if r.get("start_utc") and r.get("end_utc"))
    total, cur = 0.0, None
    for a, b in iv:
        if cur is None or a > cur[1]:
            if cur:
                total += (cur[1] - cur[0]).total_seconds()
            cur = [a, b]
        else:
            cur[1] = max(cur[1], b)
    if cur:
        total += (cur[1] - cur[0]).total_seconds()
    return total


def projection(rows, names, preps, cores):
    """Wall time of the campaign on `cores` cores at one rank per run, from the measured core-seconds
    (wall x ranks of every run, so a run measured on 2 ranks counts its parallel losses too): every
    preparation first, then every test sheared from it, greedily packed longest first."""
    cs = {}
    for r in rows:
        if r.get("wall_seconds"):
            cs[r["test"]] = cs.get(r["test"], 0.0) + float(r["wall_seconds"]) * int(r.get("ranks") or 1)
    jobs = []  # (ready time, duration)
    for n in names:
        k = preps.get(n)
        jobs.append((cs.get(f"_prep/{k}", 0.0) if k else 0.0, cs.get(n, 0.0)))
    # preparations run on their own cores first; a test starts when its preparation is done and a core is free
    free = [0.0] * cores
    for ready, dur in sorted(jobs, key=lambda j: -(j[0] + j[1])):
        free.sort()
        start = max(free[0], ready)
        free[0] = start + dur
    longest = max((r + d for r, d in jobs), default=0.0)
    return max(max(free), longest)


def cmd_runs(a):
    out = os.path.abspath(a.outdir)
    rows, names, preps = collect(out)
    if a.out:
        with open(a.out, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
    busy = busy_seconds(rows)
    core_s = sum(float(r["wall_seconds"]) * int(r.get("ranks") or 1) for r in rows if r.get("wall_seconds"))
    done = {n for n in names if any(r["test"] == n and r.get("exit_code") == "0" for r in rows)}
    print(f"{len(rows)} runs ({sum(1 for r in rows if r['kind'] == 'preparation')} preparation runs) "
          f"of {len(names)} tests ({len(done)} ended with exit code 0)")
    print(f"busy wall time (union of the runs' intervals): {busy:.0f} s = {busy / 3600:.2f} h")
    print(f"core time (wall x ranks): {core_s:.0f} core-s = {core_s / 3600:.2f} core-h")
    for c in a.cores:
        p = projection(rows, names, preps, c)
        print(f"projection on {c} cores, one rank per run: {p:.0f} s = {p / 3600:.2f} h")
    if a.out:
        print(f"run table: {a.out}")
    return 0
