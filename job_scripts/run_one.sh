#!/usr/bin/env bash
# Runs ONE test of an expanded sweep (tools/sweep.py expand), with the skip/resume logic every
# runner shares (the local runner, the SLURM and PBS array tasks all call this script):
#   - status complete          -> nothing to do (exit 0)
#   - a checkpoint exists      -> resume it: dem_triaxial --restart auto
#   - otherwise                -> start from scratch (--overwrite: a run that died before its
#                                 first checkpoint leaves nothing worth keeping)
#   - status failed: ...       -> not retried (the same input fails the same way) unless
#                                 DEM_RETRY_FAILED=1; exit 4
# On SIGTERM, SIGUSR1 or SIGINT it sends SIGUSR1 to the solver (through mpirun/srun, which forward
# it), which writes a checkpoint and exits 3; this script then exits 3 too.
#
#   job_scripts/run_one.sh SWEEPDIR TEST        TEST = a name from SWEEPDIR/tests.txt or its 0-based index
#
# Environment (all optional):
#   DEM_BIN          dem_triaxial binary (default: build-release/bin, then build/bin of this repo)
#   DEM_RANKS        MPI ranks (default 1, or SLURM_NTASKS / PBS's node file size inside a job)
#   DEM_LAUNCH       auto | direct | mpirun | srun   (auto: direct for 1 rank outside SLURM,
#                    mpirun otherwise; srun uses DEM_SRUN_ARGS, default --mpi=pmix)
#   DEM_MPIRUN_ARGS  extra mpirun arguments (default --oversubscribe outside a batch job)
#   DEM_EXTRA_ARGS   extra dem_triaxial arguments (e.g. "--halt-after-steps 5000 --quiet")
#   DEM_RETRY_FAILED 1 = run a failed test again
# Each run appends a row to TESTDIR/runs.csv (start, end, wall seconds, exit code, host, ranks,
# launcher, job id, action) and its output to TESTDIR/run.log.
# Exit: 0 complete, 3 halted with a checkpoint (run again to resume), 4 failed before, 75 another
# runner holds the test, 2 bad arguments, else the solver's exit code.
set -u
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"
PY=/usr/bin/python3

[ $# -eq 2 ] || { echo "usage: $0 SWEEPDIR TEST(name or index)" >&2; exit 2; }
sweep="$(cd "$1" 2>/dev/null && pwd)" || { echo "run_one: no sweep folder '$1'" >&2; exit 2; }
[ -f "$sweep/tests.txt" ] || { echo "run_one: $sweep/tests.txt missing (tools/sweep.py expand first)" >&2; exit 2; }
test="$2"
if [[ "$test" =~ ^[0-9]+$ ]]; then
  name="$(sed -n "$((test + 1))p" "$sweep/tests.txt")"
  [ -n "$name" ] || { echo "run_one: index $test is past the end of $sweep/tests.txt" >&2; exit 2; }
else
  name="$test"
  grep -qxF "$name" "$sweep/tests.txt" || { echo "run_one: no test '$name' in $sweep/tests.txt" >&2; exit 2; }
fi
dir="$sweep/$name"
[ -f "$dir/config.toml" ] || { echo "run_one: $dir/config.toml missing" >&2; exit 2; }

if [ -z "${DEM_BIN:-}" ]; then
  for b in "$repo/build-release/bin/dem_triaxial" "$repo/build/bin/dem_triaxial"; do
    [ -x "$b" ] && { DEM_BIN="$b"; break; }
  done
fi
[ -x "${DEM_BIN:-}" ] || { echo "run_one: no dem_triaxial binary (set DEM_BIN)" >&2; exit 2; }

in_job=""
[ -n "${SLURM_JOB_ID:-}" ] && in_job=slurm
[ -n "${PBS_JOBID:-}" ] && in_job=pbs
if [ -z "${DEM_RANKS:-}" ]; then
  DEM_RANKS=1
  [ "$in_job" = slurm ] && DEM_RANKS="${SLURM_NTASKS:-1}"
  [ "$in_job" = pbs ] && [ -n "${PBS_NODEFILE:-}" ] && DEM_RANKS="$(wc -l < "$PBS_NODEFILE")"
fi
launch="${DEM_LAUNCH:-auto}"
if [ "$launch" = auto ]; then
  if [ "$DEM_RANKS" -eq 1 ] && [ -z "$in_job" ]; then launch=direct; else launch=mpirun; fi
fi
if [ "$(id -u)" -eq 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi

# one runner per test at a time (a requeued task may start while an old one is still ending)
exec 9>"$dir/.run.lock"
if ! flock -n 9; then echo "run_one: $name is being run by another runner" >&2; exit 75; fi

status="$($PY "$repo/tools/sweep.py" test-status "$dir")"
case "$status" in
  complete*) echo "[run_one] $name: complete, skipped"; exit 0 ;;
  failed*)
    if [ "${DEM_RETRY_FAILED:-0}" != 1 ]; then
      echo "[run_one] $name: $status (not retried; DEM_RETRY_FAILED=1 to run it again)" >&2; exit 4
    fi ;;
esac
ckpt="$(ls "$dir"/checkpoints/ckpt_*.h5 2>/dev/null | tail -n 1)"
if [ -n "$ckpt" ]; then action="resume $(basename "$ckpt")"; else action="start"; fi

solver=("$DEM_BIN" "$dir/config.toml" --set "output.dir=$dir" --restart auto --overwrite)
# shellcheck disable=SC2206
[ -n "${DEM_EXTRA_ARGS:-}" ] && solver+=(${DEM_EXTRA_ARGS})
case "$launch" in
  direct) cmd=("${solver[@]}") ;;
  mpirun)
    mpi_args="${DEM_MPIRUN_ARGS-}"
    [ -z "${DEM_MPIRUN_ARGS+x}" ] && [ -z "$in_job" ] && mpi_args="--oversubscribe"
    # shellcheck disable=SC2206
    cmd=(mpirun -n "$DEM_RANKS" ${mpi_args} "${solver[@]}") ;;
  srun)
    # shellcheck disable=SC2206
    cmd=(srun -n "$DEM_RANKS" ${DEM_SRUN_ARGS:---mpi=pmix} "${solver[@]}") ;;
  *) echo "run_one: DEM_LAUNCH must be auto, direct, mpirun or srun (got '$launch')" >&2; exit 2 ;;
esac

[ -f "$dir/runs.csv" ] || echo "attempt,start_utc,end_utc,wall_seconds,exit_code,host,ranks,launcher,job_id,action" > "$dir/runs.csv"
attempt=$(( $(wc -l < "$dir/runs.csv") ))
job_id="${SLURM_ARRAY_JOB_ID:+${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}}"
job_id="${job_id:-${SLURM_JOB_ID:-${PBS_JOBID:-local}}}"
start_utc="$(date -u +%Y-%m-%dT%H:%M:%SZ)"
t0="$(date +%s.%N)"
echo "[run_one] $name: $action on $DEM_RANKS rank(s) ($launch), attempt $attempt, $(hostname), job $job_id"
{ echo; echo "=== $start_utc attempt $attempt: $action: ${cmd[*]}"; } >> "$dir/run.log"

child=""
forward() { [ -n "$child" ] && kill -USR1 "$child" 2>/dev/null; }
trap forward TERM USR1 INT
# own session: a terminal's Ctrl-C reaches only this script, which asks for a checkpoint (mpirun
# would turn a SIGINT into SIGTERM + SIGKILL of the ranks)
setsid "${cmd[@]}" >> "$dir/run.log" 2>&1 < /dev/null &
child=$!
while kill -0 "$child" 2>/dev/null; do wait "$child"; done
wait "$child"
rc=$?
trap - TERM USR1 INT
t1="$(date +%s.%N)"
wall="$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')"
echo "$attempt,$start_utc,$(date -u +%Y-%m-%dT%H:%M:%SZ),$wall,$rc,$(hostname),$DEM_RANKS,$launch,$job_id,$action" >> "$dir/runs.csv"
case "$rc" in
  0) echo "[run_one] $name: complete after ${wall} s" ;;
  3) echo "[run_one] $name: checkpointed and halted after ${wall} s (run again to resume)" ;;
  *) echo "[run_one] $name: dem_triaxial exited $rc after ${wall} s; last lines of $dir/run.log:" >&2
     tail -n 5 "$dir/run.log" >&2 ;;
esac
exit "$rc"
