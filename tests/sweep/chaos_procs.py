"""The processes of a running sweep as the chaos test sees them (tests/sweep/test_chaos.py): the
solvers (dem_triaxial, by output folder), their mpirun, the job scripts (run_one.sh, run_local.sh,
a SLURM batch script) and which of them runs which test, read from /proc."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
from demtools.readers import read_runs  # noqa: E402


def table():
    """{pid: (ppid, state, argv)} of every process."""
    out = {}
    for p in os.listdir("/proc"):
        if not p.isdigit():
            continue
        try:
            with open(f"/proc/{p}/stat") as fh:
                st = fh.read()
            with open(f"/proc/{p}/cmdline", "rb") as fh:
                argv = [a.decode(errors="replace") for a in fh.read().split(b"\0") if a]
        except OSError:
            continue
        rest = st[st.rfind(")") + 2:].split()
        out[int(p)] = (int(rest[1]), rest[0], argv)
    return out


def output_dir(argv):
    for a in argv:
        if a.startswith("output.dir="):
            return a[len("output.dir="):]
    return None


class Snapshot:
    """One look at the processes of the sweep in `sweep` (an absolute path)."""

    def __init__(self, sweep):
        self.sweep = sweep
        self.t = table()
        self.children = {}
        for pid, (ppid, _, _) in self.t.items():
            self.children.setdefault(ppid, []).append(pid)

    def alive(self, pid):
        return pid in self.t and self.t[pid][1] not in ("Z", "X")

    def _mine(self, argv):
        return any(a.startswith(self.sweep + "/") or a == self.sweep for a in argv)

    def solvers(self):
        """[(pid, output dir)] of the dem_triaxial processes (ranks) of this sweep."""
        return [(pid, output_dir(argv)) for pid, (_, _, argv) in self.t.items() if self.alive(pid) and argv and
                os.path.basename(argv[0]) == "dem_triaxial" and (output_dir(argv) or "").startswith(self.sweep + "/")]

    def mpiruns(self):
        return [(pid, output_dir(argv)) for pid, (_, _, argv) in self.t.items() if self.alive(pid) and argv and
                os.path.basename(argv[0]) in ("mpirun", "mpiexec", "orterun") and self._mine(argv)]

    def scripts(self, name):
        """[(pid, argv)] of the bash scripts job_scripts/<name> working on this sweep."""
        return [(pid, argv) for pid, (_, _, argv) in self.t.items() if self.alive(pid) and len(argv) >= 3 and
                argv[1].endswith("/" + name) and os.path.abspath(argv[2]) == self.sweep]

    def descendants(self, pid):
        out, todo = [], [pid]
        while todo:
            p = todo.pop()
            for c in self.children.get(p, []):
                out.append(c)
                todo.append(c)
        return out

    def solver_dirs_under(self, pid):
        """The output folders of the solvers started (directly or not) by process pid."""
        sol = dict(self.solvers())
        return sorted({sol[c] for c in self.descendants(pid) if c in sol})

    def parent(self, pid):
        return self.t[pid][0] if pid in self.t else None


def running_attempt(d):
    """The attempt number of the row of d/runs.csv whose exit code is 'running' (the last one), or None."""
    p = os.path.join(d, "runs.csv")
    if not os.path.exists(p):
        return None
    try:
        rows = read_runs(d)
    except OSError:
        return None
    run = [r["attempt"] for r in rows if r.get("exit_code") == "running"]
    return run[-1] if run else None


def attempt_rows(d):
    """{attempt: row} of d/runs.csv."""
    return {r["attempt"]: r for r in read_runs(d)}
