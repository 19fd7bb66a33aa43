#!/usr/bin/env bash
# One SLURM array task = one test of an expanded sweep (submitted by job_scripts/submit_slurm.sh,
# which gives the #SBATCH options on its command line: --array, --ntasks, --time,
# --signal=B:USR1@LEAD, --requeue, --open-mode=append).
#
#   sbatch [options] job_scripts/slurm_task.sh SWEEPDIR
#
# The task runs job_scripts/run_one.sh SWEEPDIR $SLURM_ARRAY_TASK_ID (skips a complete test,
# resumes from the newest checkpoint, else starts). SLURM sends SIGUSR1 to this batch shell LEAD
# seconds before the time limit (--signal=B:USR1@LEAD; also `scancel --signal=USR1 --batch`); it
# is passed on to the solver, which checkpoints and exits 3, and the task then requeues itself
# (scontrol requeue <array job>_<task>: the same array index runs again and resumes; SLURM starts
# a requeued job after the credential lifetime, AuthInfo cred_expire, 120 s by default). At most
# DEM_MAX_REQUEUE (default 50) requeues per task (SLURM_RESTART_COUNT).
#SBATCH --job-name=dem-sweep
#SBATCH --requeue
#SBATCH --open-mode=append
set -u
# the time limit's signal is caught from the first line on (its default action would end the task)
child=""
got_signal=0
forward() { got_signal=1; [ -n "$child" ] && kill -USR1 "$child" 2>/dev/null; }
trap forward USR1 TERM INT
here="${DEM_JOB_SCRIPTS:-$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)}"  # sbatch copies the script: submit sets it
case "${1:-}" in
  -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) exec "$here/run_one.sh" --version ;;
esac
sweep="${1:?usage: sbatch ... slurm_task.sh SWEEPDIR}"
idx="${DEM_TEST_INDEX:-${SLURM_ARRAY_TASK_ID:?not an array task (no SLURM_ARRAY_TASK_ID)}}"
export DEM_RANKS="${DEM_RANKS:-${SLURM_NTASKS:-1}}"
echo "[slurm_task] job ${SLURM_JOB_ID} (array ${SLURM_ARRAY_JOB_ID:-}_${SLURM_ARRAY_TASK_ID:-}) restart ${SLURM_RESTART_COUNT:-0}" \
     "on $(hostname): test $idx of $sweep, $DEM_RANKS rank(s), $(date -u +%FT%TZ)"

"$here/run_one.sh" "$sweep" "$idx" &
child=$!
# a signal before `child` was set: run_one.sh catches signals from its first line
if [ "$got_signal" -eq 1 ]; then sleep 0.2; kill -USR1 "$child" 2>/dev/null; fi
while kill -0 "$child" 2>/dev/null; do wait "$child"; done
wait "$child"
rc=$?
trap - USR1 TERM INT
echo "[slurm_task] run_one.sh exited $rc (signal received: $got_signal) at $(date -u +%FT%TZ)"
if [ "$rc" -eq 74 ]; then
  echo "[slurm_task] the storage of the test's folder is full: not requeued (make room, then submit again)" >&2
  exit 74
fi
if [ "$rc" -eq 3 ]; then
  restarts="${SLURM_RESTART_COUNT:-0}"
  if [ "$restarts" -ge "${DEM_MAX_REQUEUE:-50}" ]; then
    echo "[slurm_task] checkpointed, but $restarts requeues already: not requeued (resubmit to go on)"
    exit 3
  fi
  # THIS task only: the first task's SLURM_JOB_ID equals SLURM_ARRAY_JOB_ID, which names the whole array
  me="${SLURM_ARRAY_JOB_ID:+${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}}"
  me="${me:-$SLURM_JOB_ID}"
  echo "[slurm_task] checkpointed: requeueing job $me"
  scontrol requeue "$me" || { echo "[slurm_task] scontrol requeue $me failed" >&2; exit 3; }
  sleep 5  # slurmctld ends this batch step as it requeues it
  exit 0
fi
exit "$rc"
