"""The faults the chaos test (tests/sweep/test_chaos.py) injects into a running sweep, each on a
target chosen with the test's seeded random generator, and the record each leaves for the
accounting: which folder and which attempt of its runs.csv it hit.

  kill_rank      SIGKILL of one dem_triaxial process (a rank)
  kill_mpirun    SIGKILL of an mpirun
  kill_script    SIGKILL of the task script (run_one.sh; under SLURM the batch script)
  signal_runner  SIGTERM or SIGUSR1 to a runner (run_one.sh / run_local.sh; under SLURM the time
                 limit's signal, scancel --signal=USR1 --batch)
  requeue        (SLURM) scontrol requeue of a running task, twice in a row
  second_runner  another job_scripts/run_local.sh started on the same sweep folder
  corrupt_ckpt   the newest checkpoint of a stopped folder truncated or overwritten in the middle
  full_disk      the folder of a running test (its own small tmpfs) filled up until a run stops on
                 it, then emptied again
  status_fail    tools/sweep.py test-status made to fail for a while (DEM_PYTHON is a wrapper that
                 fails while a flag file exists), as a node with another python would
"""
import errno
import fcntl
import glob
import os
import signal
import subprocess
import sys
import time

import chaos_procs
from chaos_checks import read_status

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
from demtools.readers import checkpoints  # noqa: E402


def write_python_wrapper(work):
    """A DEM_PYTHON that fails every 'test-status' query while <work>/status_fail.flag exists and
    logs each failure to <work>/status_fail.log; otherwise it is /usr/bin/python3."""
    flag, log, path = (os.path.join(work, n) for n in ("status_fail.flag", "status_fail.log", "python_wrapper.sh"))
    with open(path, "w") as fh:
        fh.write(f"""#!/bin/sh
# chaos test: a python whose status query fails while {flag} exists
if [ -e "{flag}" ]; then
  case " $* " in *" test-status "*)
    echo "$(date +%s.%N) $*" >> "{log}"
    echo "chaos test: this python cannot read the status" >&2
    exit 1 ;;
  esac
fi
exec /usr/bin/python3 "$@"
""")
    os.chmod(path, 0o755)
    return path, flag, log


def mount_small(d, size_kb):
    """Mounts a tmpfs of size_kb at folder d (keeping its config.toml); False when mounting is not
    possible here (not root, no mount permission)."""
    cfg = open(os.path.join(d, "config.toml"), "rb").read()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_kb}k", "tmpfs", d], stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        print(f"cannot mount a tmpfs at {d}: {r.stdout.strip()}")
        return False
    with open(os.path.join(d, "config.toml"), "wb") as fh:
        fh.write(cfg)
    return True


def unmount_below(root):
    """Unmounts every mount point below root (deepest first)."""
    pts = [l.split()[1] for l in open("/proc/mounts") if l.split()[1].startswith(root.rstrip("/") + "/")]
    for p in sorted(pts, key=len, reverse=True):
        subprocess.run(["umount", "-l", p], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def fill(d, leave):
    """Fills the device of d (d/chaos_filler) until at most `leave` bytes are free; returns the
    filler's size."""
    p = os.path.join(d, "chaos_filler")
    st = os.statvfs(d)
    want = max(0, st.f_bavail * st.f_frsize - leave)
    n = 0
    chunk = b"\0" * 65536
    with open(p, "wb", buffering=0) as fh:
        for size in (65536, 4096, 512, 1):
            while n + size <= want or (leave == 0 and size == 1):
                try:
                    fh.write(chunk[:size])
                    n += size
                except OSError as e:
                    if e.errno != errno.ENOSPC:
                        raise
                    break
            if n >= want and leave > 0:
                break
    return n


def full_messages(d, logs):
    """How many times the logs and d/run.log say that the storage of d is full."""
    p = os.path.join(d, "run.log")
    text = logs + (open(p, errors="replace").read() if os.path.exists(p) else "")
    return text.count(f"storage of {d} is full") + text.count(f"storage of the output folder {d} is full")


def task_of(pid):
    """<array job>_<task> of a SLURM batch script, from its environment."""
    try:
        env = dict(e.split("=", 1) for e in open(f"/proc/{pid}/environ", "rb").read().decode(errors="replace")
                   .split("\0") if "=" in e)
    except OSError:
        return ""
    return f"{env.get('SLURM_ARRAY_JOB_ID', '')}_{env.get('SLURM_ARRAY_TASK_ID', '')}"


class Faults:
    """Injects faults into the sweep `sweep` and keeps their records (self.records)."""

    def __init__(self, sweep, rng, mode, small_dirs, flag, flag_log, logs, cluster=None):
        self.sweep, self.rng, self.mode, self.flag, self.flag_log, self.cluster = sweep, rng, mode, flag, flag_log, cluster
        self.logs = logs  # () -> the text of every runner log
        self.small_dirs = small_dirs  # test folders on their own small tmpfs
        self.records = []
        self.filled = {}  # dir -> record of the full_disk fault filling it
        self.flag_until = None
        self.jobs = []  # SLURM array job ids (test_chaos.py appends)
        self.halt_wait = 0.0  # corrupt_ckpt: a halt it asked for is pending until then
        self.corrupted = set()  # checkpoints damaged so far
        self.t0 = time.time()

    def _record(self, kind, what, dirs, **kw):
        """dirs: folders (their running attempt is read now) or {folder: attempt read before the fault}."""
        att = dirs if isinstance(dirs, dict) else {d: chaos_procs.running_attempt(d) for d in dirs}
        rec = dict(kind=kind, t=time.time(), what=what, dirs=att, sweep=self.sweep, **kw)
        self.records.append(rec)
        print(f"[chaos] {time.time() - self.t0:6.1f} s  {kind}: {what}", flush=True)
        return rec

    def _kill(self, pid, sig):
        try:
            os.kill(pid, sig)
            return True
        except ProcessLookupError:
            return False

    # ---- the faults: each returns its record, or None when it has no target now
    def kill_rank(self, snap):
        sol = snap.solvers()
        if not sol:
            return None
        pid, d = self.rng.choice(sorted(sol))
        att = chaos_procs.running_attempt(d)
        if att is None or not self._kill(pid, signal.SIGKILL):
            return None
        return self._record("kill_rank", f"SIGKILL dem_triaxial pid {pid} ({os.path.relpath(d, self.sweep)}, "
                            f"attempt {att})", {d: att})

    def kill_mpirun(self, snap):
        mp = [(p, d) for p, d in snap.mpiruns() if d and chaos_procs.running_attempt(d)]
        if not mp:
            return None
        pid, d = self.rng.choice(sorted(mp))
        att = chaos_procs.running_attempt(d)
        if att is None or not self._kill(pid, signal.SIGKILL):
            return None
        return self._record("kill_mpirun", f"SIGKILL mpirun pid {pid} ({os.path.relpath(d, self.sweep)})", {d: att})

    def _scripts_with_solvers(self, snap, names):
        out = []
        for n in names:
            for pid, argv in snap.scripts(n):
                dirs = [d for d in snap.solver_dirs_under(pid) if chaos_procs.running_attempt(d)]
                if dirs:
                    out.append((pid, n, dirs))
        return sorted(out)

    def kill_script(self, snap):
        c = self._scripts_with_solvers(snap, ["run_one.sh"])
        if self.mode == "slurm":  # the run_one.sh of an array task: started with the task's index
            c = [x for x in c if snap.t[x[0]][2][3:4] and snap.t[x[0]][2][3].isdigit()]
        if not c:
            return None
        pid, _, dirs = self.rng.choice(c)
        extra = {}
        if self.mode == "slurm":
            pid = snap.parent(pid)  # the batch script that started run_one.sh
            extra["job_task"] = task_of(pid)
            what = f"SIGKILL the SLURM batch script pid {pid} (task {extra['job_task']})"
        else:
            what = f"SIGKILL run_one.sh pid {pid}"
        rec = self._record("kill_script", what + f" ({', '.join(os.path.relpath(d, self.sweep) for d in dirs)})", dirs,
                           **extra)
        if not self._kill(pid, signal.SIGKILL):
            self.records.pop()
            return None
        return rec

    def signal_runner(self, snap):
        if self.mode == "slurm":
            return self._slurm_task("signal_runner", snap)
        c = self._scripts_with_solvers(snap, ["run_one.sh", "run_local.sh"])
        if not c:
            return None
        pid, name, dirs = self.rng.choice(c)
        sig = self.rng.choice([signal.SIGTERM, signal.SIGUSR1])
        rec = self._record("signal_runner", f"{signal.Signals(sig).name} to {name} pid {pid} "
                           f"({', '.join(os.path.relpath(d, self.sweep) for d in dirs)})", dirs)
        if not self._kill(pid, sig):
            self.records.pop()
            return None
        return rec

    def requeue(self, snap):
        return self._slurm_task("requeue", snap)

    def _running_tasks(self, snap):
        """[(job_task, folders)] of the running SLURM array tasks whose run_one.sh runs (it is called
        with the task's index); folders: where its solver runs (the test's or its preparation's), []
        while it waits for a preparation."""
        by_index = {}
        for pid, argv in snap.scripts("run_one.sh"):
            if len(argv) >= 4 and argv[3].isdigit():
                by_index[argv[3]] = [d for d in snap.solver_dirs_under(pid) if chaos_procs.running_attempt(d)]
        out = []
        for job in self.jobs:
            r = self.cluster.run(["squeue", "-h", "-j", job, "-t", "R", "-o", "%i"])
            for jt in r.stdout.split():
                k = jt.rsplit("_", 1)[-1]
                if k in by_index:
                    out.append((jt, by_index[k]))
        return out

    def _slurm_task(self, kind, snap):
        tasks = self._running_tasks(snap)
        if not tasks:
            return None
        # a task whose solver runs if there is one, else one waiting for its preparation
        jt, dirs = self.rng.choice(sorted([t for t in tasks if t[1]] or tasks))
        if kind == "requeue":
            cmds = [["scontrol", "requeue", jt], ["scontrol", "requeue", jt]]
            what = f"scontrol requeue {jt}, twice"
        else:
            cmds = [["scancel", "--signal=USR1", "--batch", jt]]
            what = f"scancel --signal=USR1 --batch {jt} (the time limit's signal)"
        where = os.path.relpath(dirs[0], self.sweep) if dirs else "waiting for its preparation"
        rec = self._record(kind, what + f" ({where})", dirs, job_task=jt)
        replies = []
        for c in cmds:
            try:
                # (scancel retries for seconds on a job that "can not be altered now": given up)
                o = self.cluster.run(c, timeout=2.0)
                replies.append((o.returncode, o.stdout.strip()))
            except subprocess.TimeoutExpired:
                replies.append((None, "no answer within 2 s"))
        rec["replies"] = replies
        if replies[0][0] != 0:
            self.records.pop()
            print(f"[chaos]   (not delivered: {replies[0][1]})")
            return None
        return rec

    def corrupt_ckpt(self, snap, finished):
        """The newest checkpoint of a folder that no runner holds and that is not finished. When there
        is none, a test that is shearing is halted first (SIGUSR1 to its run_one.sh: it checkpoints,
        and its runner goes on with other tests), and its checkpoint is the target of a later call."""
        rec = self._corrupt_stopped(snap, finished)
        if rec is not None or time.time() < self.halt_wait:
            return rec
        for pid, argv in self.rng.sample(snap.scripts("run_one.sh"), len(snap.scripts("run_one.sh"))):
            dirs = [d for d in snap.solver_dirs_under(pid) if "/_prep/" not in d and
                    checkpoints(d)]
            if dirs and self._kill(pid, signal.SIGUSR1):
                print(f"[chaos] corrupt_ckpt: halting {os.path.relpath(dirs[0], self.sweep)} first (SIGUSR1 to its "
                      f"run_one.sh pid {pid})", flush=True)
                self.halt_wait = time.time() + 3.0
                break
        return None

    def _corrupt_stopped(self, snap, finished):
        live = {d for _, d in snap.solvers()}
        cands = []
        for d in sorted(glob.glob(os.path.join(self.sweep, "*", "checkpoints")) +
                        glob.glob(os.path.join(self.sweep, "_prep", "*", "checkpoints"))):
            d = os.path.dirname(d)
            label = os.path.relpath(d, self.sweep)
            if label in finished or d in live or not checkpoints(d):
                continue
            cands.append(d)
        self.rng.shuffle(cands)
        for d in cands:
            lock = os.path.join(d, ".prep.lock" if "/_prep/" in d else ".run.lock")
            with open(lock, "a") as fh:
                try:
                    fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)  # the runners' lock: nobody resumes it meanwhile
                except OSError:
                    continue
                ck = checkpoints(d)
                if not ck or os.path.relpath(d, self.sweep) in finished or ck[-1] in self.corrupted:
                    continue  # (a damaged checkpoint not yet read counts once)
                st = read_status(d) or ""  # read again under the lock: it may have finished just now
                if st == "complete" or st.startswith("stopped after isotropic"):
                    continue
                p = ck[-1]
                self.corrupted.add(p)
                size = os.path.getsize(p)
                if self.rng.random() < 0.5:
                    os.truncate(p, size // 2)
                    how = f"truncated to {size // 2} of {size} bytes"
                else:
                    with open(p, "r+b") as f:
                        f.seek(size // 2)
                        f.write(bytes(self.rng.randrange(256) for _ in range(4096)))
                    how = f"4096 random bytes written at offset {size // 2} of {size}"
                return self._record("corrupt_ckpt", f"{os.path.relpath(p, self.sweep)} {how}", [d], path=p)
        return None

    def full_disk(self, snap):
        live = {d for _, d in snap.solvers()}
        # (a folder with a checkpoint already: the one the full device must not cost)
        c = [d for d in self.small_dirs if d in live and d not in self.filled and chaos_procs.running_attempt(d)
             and checkpoints(d)]
        if not c:
            return None
        d = self.rng.choice(sorted(c))
        # the good checkpoints before (one this test damaged itself is not one the full disk may keep)
        before = sorted(os.path.basename(p) for p in checkpoints(d)
                        if p not in self.corrupted)
        leave = self.rng.choice([0, 32768])  # nothing at all, or room for the small files only
        n0 = full_messages(d, self.logs())
        att = chaos_procs.running_attempt(d)
        n = fill(d, leave)
        rec = self._record("full_disk", f"the device of {os.path.relpath(d, self.sweep)} filled ({n} bytes, "
                           f"{leave} left free)", {d: att}, ckpts_before=before, messages_before=n0)
        self.filled[d] = rec
        return rec

    def status_fail(self, snap):
        if self.flag_until is not None:
            return None
        open(self.flag, "w").close()
        self.flag_until = time.time() + self.rng.uniform(0.4, 1.0)
        self.flag_rec = self._record("status_fail", f"test-status fails for {self.flag_until - time.time():.1f} s", [])
        return self.flag_rec

    def tick(self):
        """Ends what lasts: removes the status flag at its time; empties a full device once a run has
        stopped on it (and checks what that run left)."""
        now = time.time()
        if self.flag_until is not None and now >= self.flag_until:
            os.remove(self.flag)
            self.flag_until = None
            rec = self.flag_rec
            lines = open(self.flag_log).read().splitlines() if os.path.exists(self.flag_log) else []
            rec["failures"] = [l.split()[-1] for l in lines if float(l.split()[0]) >= rec["t"]]
            rec["landed"] = bool(rec["failures"])
            print(f"[chaos] status_fail: {len(rec['failures'])} status query(ies) failed", flush=True)
        for d, rec in list(self.filled.items()):
            if "stopped_at" not in rec:
                if now < rec.get("next_look", 0):
                    continue
                rec["next_look"] = now + 0.5
                if full_messages(d, self.logs()) > rec["messages_before"]:
                    # what the stopped run left, looked at under the folder's lock (no runner
                    # writing there meanwhile); while a runner holds it, looked at again later
                    with open(os.path.join(d, ".run.lock"), "a") as fh:
                        try:
                            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                        except OSError:
                            continue
                        rec["left"] = {"tmp": sorted(os.path.basename(p) for p in
                                                     glob.glob(os.path.join(d, "**", "*.tmp"), recursive=True)),
                                       "checkpoints": sorted(os.path.basename(p) for p in
                                                             checkpoints(d))}
                    rec["stopped_at"] = now
                    rec["empty_at"] = now + self.rng.uniform(0.3, 1.0)
            elif now >= rec["empty_at"]:
                os.remove(os.path.join(d, "chaos_filler"))
                print(f"[chaos] full_disk: {os.path.relpath(d, self.sweep)} emptied again", flush=True)
                del self.filled[d]

    def missed(self):
        """The full_disk records whose test finished before any run stopped on the full device (it
        was filled as its last write was done, and no run writes there again): emptied, marked not
        landed, and returned once."""
        out = []
        for d, rec in list(self.filled.items()):
            if "stopped_at" in rec or read_status(d) != "complete":
                continue
            if any(sd == d for _, sd in chaos_procs.Snapshot(self.sweep).solvers()):
                continue
            os.remove(os.path.join(d, "chaos_filler"))
            rec["landed"] = False
            del self.filled[d]
            print(f"[chaos] full_disk: {os.path.relpath(d, self.sweep)} finished before a run stopped on it: "
                  "emptied, not counted", flush=True)
            out.append(rec)
        return out

    def busy(self):
        """A fault still lasts (a full device, the status flag)."""
        return bool(self.filled) or self.flag_until is not None
