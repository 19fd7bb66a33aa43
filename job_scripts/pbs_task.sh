#!/usr/bin/env bash
# One PBS (PBS Pro / OpenPBS, or Torque) array sub-job = one test of an expanded sweep; submitted by
# job_scripts/submit_pbs.sh. UNTESTED here (no PBS server in CI; the SLURM path is the tested one):
# it is the same logic as slurm_task.sh with PBS's names.
#   - test index: DEM_TEST_INDEX (a resubmitted single test), else PBS_ARRAY_INDEX (PBS Pro), else
#     PBS_ARRAYID (Torque)
#   - PBS has no "signal me before the limit" option: this script arms its own timer and sends
#     SIGUSR1 to the test DEM_SIGNAL_LEAD seconds before DEM_WALL_SECONDS (given by submit_pbs.sh);
#     the SIGTERM PBS sends at the limit is forwarded the same way (kill_delay permitting)
#   - on a checkpoint (exit 3) the test is resubmitted as a plain job with DEM_TEST_INDEX set
#     (qsub -v), at most DEM_MAX_REQUEUE (default 50) times
#   qsub ... job_scripts/pbs_task.sh        (job_scripts/submit_pbs.sh builds the command)
#   job_scripts/pbs_task.sh --help | --version
set -u
# the walltime's signal is caught from the first line on (its default action would end the task)
child=""
got_signal=0
forward() { got_signal=1; [ -n "$child" ] && kill -USR1 "$child" 2>/dev/null; }
trap forward USR1 TERM INT
case "${1:-}" in
  -h|--help) sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) exec "${DEM_JOB_SCRIPTS:-$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)}/run_one.sh" --version ;;
esac
sweep="${DEM_SWEEP:?submit with job_scripts/submit_pbs.sh (DEM_SWEEP not set)}"
here="${DEM_JOB_SCRIPTS:?DEM_JOB_SCRIPTS not set}"
idx="${DEM_TEST_INDEX:-${PBS_ARRAY_INDEX:-${PBS_ARRAYID:?not an array sub-job and no DEM_TEST_INDEX}}}"
cd "$sweep" || exit 2
if [ -z "${DEM_RANKS:-}" ] && [ -n "${PBS_NODEFILE:-}" ]; then DEM_RANKS="$(wc -l < "$PBS_NODEFILE")"; fi
export DEM_RANKS="${DEM_RANKS:-1}"
echo "[pbs_task] job ${PBS_JOBID:-?} on $(hostname): test $idx of $sweep, $DEM_RANKS rank(s), requeue ${DEM_REQUEUE_COUNT:-0}"
"$here/run_one.sh" "$sweep" "$idx" &
child=$!
# a signal before `child` was set: run_one.sh catches signals from its first line
if [ "$got_signal" -eq 1 ]; then sleep 0.2; kill -USR1 "$child" 2>/dev/null; fi
timer=""
if [ -n "${DEM_WALL_SECONDS:-}" ]; then
  delay=$(( DEM_WALL_SECONDS - ${DEM_SIGNAL_LEAD:-300} ))
  [ "$delay" -lt 10 ] && delay=10
  ( sleep "$delay"; kill -USR1 "$child" 2>/dev/null ) &
  timer=$!
fi
while kill -0 "$child" 2>/dev/null; do wait "$child"; done
wait "$child"
rc=$?
[ -n "$timer" ] && kill "$timer" 2>/dev/null
trap - USR1 TERM INT
echo "[pbs_task] run_one.sh exited $rc"
if [ "$rc" -eq 3 ]; then
  n=$(( ${DEM_REQUEUE_COUNT:-0} + 1 ))
  if [ "$n" -gt "${DEM_MAX_REQUEUE:-50}" ]; then echo "[pbs_task] not resubmitted: $n requeues"; exit 3; fi
  qsub -N "${PBS_JOBNAME:-dem}-$idx" -l "walltime=${DEM_WALLTIME:-24:00:00}" -l "select=1:ncpus=${DEM_RANKS}:mpiprocs=${DEM_RANKS}" \
       -o "$sweep/pbs/" -j oe \
       -v "DEM_SWEEP=$sweep,DEM_JOB_SCRIPTS=$here,DEM_TEST_INDEX=$idx,DEM_RANKS=$DEM_RANKS,DEM_REQUEUE_COUNT=$n,DEM_WALL_SECONDS=${DEM_WALL_SECONDS:-},DEM_SIGNAL_LEAD=${DEM_SIGNAL_LEAD:-300},DEM_WALLTIME=${DEM_WALLTIME:-24:00:00}${DEM_BIN:+,DEM_BIN=$DEM_BIN}" \
       "$here/pbs_task.sh" && echo "[pbs_task] checkpointed: resubmitted test $idx"
  exit 0
fi
exit "$rc"
