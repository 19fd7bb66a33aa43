"""Where each fault the chaos test injected shows in the sweep (tests/sweep/test_chaos.py): the row
of the attempt it hit in runs.csv, a message in a run.log or in a runner's log. account(rec, logs)
returns (True, evidence) when the fault is accounted for, else (False, what is missing); `corrupted`
are the checkpoints the test damaged on purpose."""
import glob
import os

import chaos_procs


def _rows(rec):
    """[(folder label, attempt, exit code)] of the attempts the fault hit."""
    out = []
    for d, att in rec["dirs"].items():
        row = chaos_procs.attempt_rows(d).get(att) if att else None
        out.append((os.path.basename(d), att, row["exit_code"] if row else None))
    return out


def _log(d):
    p = os.path.join(d, "run.log")
    return open(p, errors="replace").read() if os.path.exists(p) else ""


def _slurm_out(rec):
    """The SLURM output of the task the fault hit (SWEEP/slurm/<job>_<task>.out)."""
    p = os.path.join(rec["sweep"], "slurm", rec["job_task"] + ".out")
    return open(p, errors="replace").read() if os.path.exists(p) else ""


def account(rec, logs, corrupted=()):
    k = rec["kind"]
    rows = _rows(rec)
    shown = ", ".join(f"{n} attempt {a}: exit {c}" for n, a, c in rows)
    if k in ("kill_rank", "kill_mpirun"):
        ok = bool(rows) and all(c not in (None, "0", "3", "running") for _, _, c in rows)
        return ok, shown
    if k == "kill_script":
        # run_one.sh never finishes its row: the next runner of the folder marks it 'lost'. A SLURM
        # batch script's run_one.sh may outlive it and close its row; the task's output then shows
        # a start without its end.
        ok = bool(rows) and all(c not in (None, "running") for _, _, c in rows)
        if rec.get("job_task"):
            out = _slurm_out(rec)
            starts, ends = out.count("[slurm_task] job "), out.count("[slurm_task] run_one.sh exited")
            ok = ok and starts > ends
            shown += f"; {rec['job_task']}.out: {starts} start(s), {ends} end(s)"
        return ok, shown
    if k == "signal_runner":
        if not rows and rec.get("job_task"):  # a SLURM task waiting for its preparation
            out = _slurm_out(rec)
            ok = any(m in out for m in ("stopped while waiting for preparation", "stopped on a signal before starting",
                                        "(signal received: 1)"))
            return ok, f"{rec['job_task']}.out: the task stopped on the signal: {ok}"
        ok = bool(rows) and all(c not in (None, "running") for _, _, c in rows)
        return ok, shown
    if k == "requeue":
        # the task's output shows slurmstepd cancelling it for the requeue, or (a task still starting
        # when it landed) the task starting again
        out = _slurm_out(rec)
        restarts = out.count("[slurm_task] job ") - 1
        ok = all(c not in (None, "running") for _, _, c in rows) and ("DUE TO JOB REQUEUE" in out or restarts >= 1)
        return ok, shown + f"; {rec['job_task']}.out: cancelled due to job requeue: {'DUE TO JOB REQUEUE' in out}, " \
                           f"restarts {restarts}; scontrol replies {rec.get('replies')}"
    if k == "second_runner":
        text = open(rec["log"], errors="replace").read() if os.path.exists(rec["log"]) else ""
        ok = "[run_local]" in text and rec.get("exit") is not None
        held = text.count("is being run by another runner")
        return ok, (f"its log {os.path.basename(rec['log'])}: exit {rec.get('exit')}, {held} test(s) found held by the "
                    f"other runner, {text.count('complete, skipped')} found complete")
    if k == "corrupt_ckpt":
        d = next(iter(rec["dirs"]))
        p = rec["path"]
        named = f"checkpoint {p} cannot be used" in _log(d)
        kept = os.path.exists(p + ".corrupt")
        cleared = not os.path.exists(os.path.join(d, "checkpoints")) or not os.path.exists(p)
        return named and (kept or cleared), (f"run.log names it: {named}; "
                                             f"{'kept as .corrupt' if kept else 'set aside'}")
    if k == "full_disk":
        d = next(iter(rec["dirs"]))
        if "stopped_at" not in rec:
            return False, "no run stopped on the full device"
        left = rec["left"]
        # (a checkpoint the test itself damaged, before or after, is not one the full disk must keep)
        bad = {os.path.basename(p) for p in corrupted if os.path.dirname(os.path.dirname(p)) == d}
        before = [c for c in rec.get("ckpts_before", []) if c not in bad]
        kept = not before or bool(left["checkpoints"] and max(left["checkpoints"]) >= max(before))
        first = int(rec["dirs"][d] or 0)
        codes = sorted({r["exit_code"] for a, r in chaos_procs.attempt_rows(d).items() if int(a) >= first})
        ok = not left["tmp"] and kept
        return ok, (f"a log names the folder as full; exit codes since: {codes}; temporaries left: {left['tmp']}; "
                    f"checkpoints before {before}, after {left['checkpoints']}")
    if k == "status_fail":
        fails = rec.get("failures", [])
        missing = [d for d in fails if f"cannot read the status of {d}" not in logs]
        return bool(fails) and not missing, (f"{len(fails)} failed query(ies), each answered by 'cannot read the status' "
                                             f"(exit 5)" if not missing else f"no message for {missing}")
    return False, f"unknown fault kind {k}"


def runner_logs(work, sweep):
    """The text of every runner log of the test (work/logs) and of the SLURM task outputs."""
    text = []
    for p in sorted(glob.glob(os.path.join(work, "logs", "*.log")) + glob.glob(os.path.join(sweep, "slurm", "*.out"))):
        text.append(open(p, errors="replace").read())
    return "\n".join(text)
