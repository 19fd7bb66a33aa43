#!/usr/bin/env bash
# Runs ONE test of an expanded sweep (tools/sweep.py expand), with the skip/resume logic every
# runner shares (the local runner, the SLURM and PBS array tasks all call this script):
#   - status complete          -> nothing to do (exit 0)
#   - a checkpoint exists      -> resume it: dem_triaxial --restart auto
#   - a shared preparation     -> (SWEEPDIR/preparations.txt names one for the test) make sure it
#                                 is prepared: the first runner prepares it (SWEEPDIR/_prep/<key>,
#                                 dem_triaxial --stop-after isotropic) under a lock while the others
#                                 wait; then shear from its sample.h5 (--from-sample)
#   - otherwise                -> start from scratch (--overwrite: a run that died before its
#                                 first checkpoint leaves nothing worth keeping)
#   - status failed: ...       -> not retried (the same input fails the same way) unless
#                                 DEM_RETRY_FAILED=1; exit 4. A failed preparation fails its tests
#                                 the same way, naming it.
# A status that cannot be read (tools/sweep.py fails, e.g. a python without tomllib or h5py) stops
# the task with exit 5 before anything runs: nothing is overwritten. A complete test is never run
# again, unless it is named with --redo (a name, not an index): then it starts from the beginning.
# On SIGTERM, SIGUSR1 or SIGINT it sends SIGUSR1 to the solver (through mpirun/srun, which forward
# it), which writes a checkpoint and exits 3; this script then exits 3 too.
#
#   job_scripts/run_one.sh SWEEPDIR TEST        TEST = a name from SWEEPDIR/tests.txt or its 0-based index
#   job_scripts/run_one.sh SWEEPDIR NAME --redo run NAME again from the beginning, even when complete
#   job_scripts/run_one.sh --help | --version
#
# Environment (all optional):
#   DEM_BIN          dem_triaxial binary (default: build-release/bin, then build/bin of this repo)
#   DEM_PYTHON       python for tools/sweep.py (default /usr/bin/python3, else python3 on the PATH)
#   DEM_RANKS        MPI ranks (default 1, or SLURM_NTASKS / PBS's node file size inside a job)
#   DEM_LAUNCH       auto | direct | mpirun | srun   (auto: direct for 1 rank outside SLURM,
#                    mpirun otherwise; srun uses DEM_SRUN_ARGS, default --mpi=pmix)
#   DEM_MPIRUN_ARGS  extra mpirun arguments (default --oversubscribe outside a batch job)
#   DEM_EXTRA_ARGS   extra dem_triaxial arguments (e.g. "--halt-after-steps 5000 --quiet")
#   DEM_RETRY_FAILED 1 = run a failed test (or preparation) again
#   DEM_PREP_WAIT_MESSAGE_S  seconds between the "waiting for preparation" lines (default 60)
# Each run appends a row to TESTDIR/runs.csv (start, end, wall seconds, exit code, host, ranks,
# launcher, job id, action) and its output to TESTDIR/run.log; a preparation to _prep/<key>/runs.csv
# and run.log. The row says exit code 'running' while the solver runs; the next runner of the folder
# turns a 'running' row into 'lost' (its runner was killed or its node failed). runs.csv is rewritten
# whole (.tmp, sync, rename) under the folder's lock.
# Exit: 0 complete, 3 halted with a checkpoint (run again to resume), 4 failed before (the test or
# its preparation), 5 status unreadable, 74 the storage of the folder is full (make room, run again),
# 75 another runner holds the test, 2 bad arguments, else the solver's exit code (128 + N: killed by
# signal N).
set -u
# A halt signal is caught from the first line on: one that comes before the solver runs stops the
# task before it starts one (exit 3), one that comes while it runs is passed on to it.
child=""
got_signal=0
forward() { got_signal=1; [ -n "$child" ] && kill -USR1 "$child" 2>/dev/null; }
trap forward TERM USR1 INT
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"
if [ -n "${DEM_PYTHON:-}" ]; then PY="$DEM_PYTHON"; elif [ -x /usr/bin/python3 ]; then PY=/usr/bin/python3; else PY=python3; fi

usage() { sed -n '2,43p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-2}"; }
find_bin() {
  if [ -z "${DEM_BIN:-}" ]; then
    for b in "$repo/build-release/bin/dem_triaxial" "$repo/build/bin/dem_triaxial"; do
      [ -x "$b" ] && { DEM_BIN="$b"; break; }
    done
  fi
  [ -x "${DEM_BIN:-}" ] || { echo "run_one: no dem_triaxial binary (set DEM_BIN)" >&2; exit 2; }
}
case "${1:-}" in
  -h|--help) usage 0 ;;
  --version)
    echo "job_scripts $(git -C "$repo" describe --always --dirty --tags 2>/dev/null || echo '(not a git checkout)') in $here"
    find_bin; "$DEM_BIN" --version; exit $? ;;
esac
redo=0
if [ $# -eq 3 ] && [ "$3" = --redo ]; then redo=1; set -- "$1" "$2"; fi
[ $# -eq 2 ] || { echo "usage: $0 SWEEPDIR TEST(name or index) [--redo]   ($0 --help)" >&2; exit 2; }
sweep="$(cd "$1" 2>/dev/null && pwd)" || { echo "run_one: no sweep folder '$1'" >&2; exit 2; }
if [ ! -f "$sweep/tests.txt" ]; then
  echo "run_one: $sweep is not an expanded sweep (no tests.txt: tools/sweep.py expand SWEEP.toml $1 first)" >&2
  [ -f "$sweep/config.toml" ] && [ -f "$(dirname "$sweep")/tests.txt" ] &&
    echo "run_one: $sweep looks like a test folder: job_scripts/run_one.sh $(dirname "$sweep") $(basename "$sweep")" >&2
  exit 2
fi
test="$2"
if [ "$redo" -eq 1 ] && [[ "$test" =~ ^[0-9]+$ ]]; then
  echo "run_one: --redo runs a test again from the beginning: name it (got the index '$test')" >&2; exit 2
fi
if [[ "$test" =~ ^[0-9]+$ ]]; then
  name="$(sed -n "$((test + 1))p" "$sweep/tests.txt")"
  [ -n "$name" ] || { echo "run_one: index $test is past the end of $sweep/tests.txt" >&2; exit 2; }
else
  name="$test"
  grep -qxF "$name" "$sweep/tests.txt" || { echo "run_one: no test '$name' in $sweep/tests.txt" >&2; exit 2; }
fi
dir="$sweep/$name"
[ -f "$dir/config.toml" ] || { echo "run_one: $dir/config.toml missing" >&2; exit 2; }
find_bin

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
case "$launch" in direct|mpirun|srun) ;; *)
  echo "run_one: DEM_LAUNCH must be auto, direct, mpirun or srun (got '$launch')" >&2; exit 2 ;; esac
if [ "$(id -u)" -eq 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
job_id="${SLURM_ARRAY_JOB_ID:+${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}}"
job_id="${job_id:-${SLURM_JOB_ID:-${PBS_JOBID:-local}}}"


# runs.csv of a folder, rewritten whole under its lock: FILE.tmp, sync, rename (a failed write,
# e.g. a full disk, leaves the old file).
csv_commit() {  # FILE LINES...
  local f="$1"; shift
  { printf '%s\n' "$@" > "$f.tmp" && sync "$f.tmp" 2>/dev/null && mv -f "$f.tmp" "$f"; } ||
    { rm -f "$f.tmp"; echo "run_one: cannot write $f (disk full?)" >&2; return 1; }
}
# A 'running' row with no runner left (the lock is ours): that runner was killed or its node failed.
mark_lost() {  # DIR
  local f="$1/runs.csv" rows=() i n=0 IFS=,
  [ -f "$f" ] || return 0
  mapfile -t rows < "$f"
  for i in "${!rows[@]}"; do
    local -a c
    read -r -a c <<< "${rows[$i]}"
    if [ "$i" -gt 0 ] && [ "${c[4]:-}" = running ]; then
      c[4]=lost; c[9]="${c[9]:-} (its runner ended without recording an exit: killed or its node failed)"
      rows[$i]="${c[*]}"; n=$((n + 1))
    fi
  done
  [ "$n" -eq 0 ] && return 0
  unset IFS
  csv_commit "$f" "${rows[@]}" &&
    echo "[run_one] $(basename "$1"): $n earlier run(s) ended without recording an exit (runner killed or node failed): 'lost' in runs.csv"
}

# What a killed writer left in a folder we own: *.tmp files are never read, and on a full disk
# they may be what fills it.
remove_stale_tmp() {  # DIR
  local d
  for d in "$1" "$1/checkpoints" "$1/snapshots"; do
    [ -d "$d" ] && find "$d" -maxdepth 1 -type f -name '*.tmp' -delete 2>/dev/null
  done
  return 0
}

# The status of a test or preparation folder; a query that fails, or an answer that is not a
# status, stops the task (exit 5): acting on a wrong status could redo and overwrite finished work.
read_status() {
  local d="$1" out rc
  out="$("$PY" "$repo/tools/sweep.py" test-status "$d" 2>&1)"
  rc=$?
  case "$out" in complete|running|none|halted*|stopped*|failed*) ;; *) [ "$rc" -eq 0 ] && rc=1 ;; esac
  if [ "$rc" -ne 0 ]; then
    echo "run_one: cannot read the status of $d ($PY $repo/tools/sweep.py test-status exited $rc):" >&2
    printf '%s\n' "$out" | tail -n 3 >&2
    echo "run_one: $name not run and nothing overwritten (set DEM_PYTHON to a python 3.11+ with h5py)" >&2
    exit 5
  fi
  status="$out"
}

# run_solver DIR ACTION ARGS...: one solver run in DIR (runs.csv row, run.log, signals); sets rc, wall.
run_solver() {
  local d="$1" action="$2"; shift 2
  local solver=("$@") cmd
  # shellcheck disable=SC2206
  [ -n "${DEM_EXTRA_ARGS:-}" ] && solver+=(${DEM_EXTRA_ARGS})
  case "$launch" in
    direct) cmd=("${solver[@]}") ;;
    mpirun)
      local mpi_args="${DEM_MPIRUN_ARGS-}"
      [ -z "${DEM_MPIRUN_ARGS+x}" ] && [ -z "$in_job" ] && mpi_args="--oversubscribe"
      # shellcheck disable=SC2206
      cmd=(mpirun -n "$DEM_RANKS" ${mpi_args} "${solver[@]}") ;;
    srun)
      # shellcheck disable=SC2206
      cmd=(srun -n "$DEM_RANKS" ${DEM_SRUN_ARGS:---mpi=pmix} "${solver[@]}") ;;
  esac
  local rows=() attempt start_utc t0 t1 row
  if [ "$got_signal" -eq 1 ]; then
    rc=3; wall=0
    echo "[run_one] $(basename "$d"): stopped on a signal before starting (exit 3; run again to go on)"
    return
  fi
  [ -f "$d/runs.csv" ] && mapfile -t rows < "$d/runs.csv"
  [ "${#rows[@]}" -gt 0 ] || rows=("attempt,start_utc,end_utc,wall_seconds,exit_code,host,ranks,launcher,job_id,action")
  attempt=${#rows[@]}
  start_utc="$(date -u +%Y-%m-%dT%H:%M:%SZ)"
  t0="$(date +%s.%N)"
  row="$attempt,$start_utc,,,running,$(hostname),$DEM_RANKS,$launch,$job_id,$action"
  if ! csv_commit "$d/runs.csv" "${rows[@]}" "$row"; then
    rc=74; wall=0
    echo "[run_one] $(basename "$d"): not started: $d/runs.csv cannot be written" >&2
    return
  fi
  echo "[run_one] $(basename "$d"): $action on $DEM_RANKS rank(s) ($launch), attempt $attempt, $(hostname), job $job_id"
  { echo; echo "=== $start_utc attempt $attempt: $action: ${cmd[*]}"; } >> "$d/run.log"
  # own session: a terminal's Ctrl-C reaches only this script, which asks for a checkpoint (mpirun
  # would turn a SIGINT into SIGTERM + SIGKILL of the ranks)
  setsid "${cmd[@]}" >> "$d/run.log" 2>&1 < /dev/null &
  child=$!
  # a signal between the start and `child` being set: passed on once the solver catches signals
  if [ "$got_signal" -eq 1 ]; then sleep 1; kill -USR1 "$child" 2>/dev/null; fi
  while kill -0 "$child" 2>/dev/null; do wait "$child"; done
  wait "$child"
  rc=$?
  child=""
  t1="$(date +%s.%N)"
  wall="$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')"
  csv_commit "$d/runs.csv" "${rows[@]}" \
    "$attempt,$start_utc,$(date -u +%Y-%m-%dT%H:%M:%SZ),$wall,$rc,$(hostname),$DEM_RANKS,$launch,$job_id,$action" ||
    echo "[run_one] $(basename "$d"): its exit ($rc) is not in runs.csv (the row stays 'running')" >&2
}

# What an exit code of the solver means, for the messages.
exit_meaning() {  # RC DIR
  case "$1" in
    74) echo "the storage of $2 is full (exit 74: nothing is marked failed, the last good checkpoint is kept; make room, then run again)" ;;
    75) echo "another runner or solver holds $2 (nothing was done)" ;;
    *) if [ "$1" -gt 128 ]; then echo "killed by signal $(( $1 - 128 )) ($(kill -l $(( $1 - 128 )) 2>/dev/null || echo '?'))"
       else echo "dem_triaxial exited $1"; fi ;;
  esac
}

# one runner per test at a time (a requeued task may start while an old one is still ending)
exec 9>"$dir/.run.lock"
if ! flock -n 9; then echo "run_one: $name is being run by another runner" >&2; exit 75; fi

read_status "$dir"
remove_stale_tmp "$dir"
mark_lost "$dir"
if [ "$redo" -eq 1 ]; then
  echo "[run_one] $name: $status; run again from the beginning (--redo)"
else
  case "$status" in
    complete*) echo "[run_one] $name: complete, skipped"; exit 0 ;;
    failed*)
      if [ "${DEM_RETRY_FAILED:-0}" != 1 ]; then
        echo "[run_one] $name: $status (not retried; DEM_RETRY_FAILED=1 to run it again)" >&2; exit 4
      fi ;;
  esac
fi
ckpt="$(ls "$dir"/checkpoints/ckpt_*.h5 2>/dev/null | tail -n 1)"
[ "$redo" -eq 1 ] && ckpt=""
prep=""
[ -f "$sweep/preparations.txt" ] && prep="$(awk -v t="$name" '$1 == t { print $2 }' "$sweep/preparations.txt")"

# ---- the shared preparation (only for a test that has not started shearing)
from_sample=()
if [ -z "$ckpt" ] && [ -n "$prep" ]; then
  pdir="$sweep/_prep/$prep"
  [ -f "$pdir/config.toml" ] || { echo "run_one: $name: its preparation $pdir/config.toml is missing (expand the sweep again)" >&2; exit 2; }
  exec 8>"$pdir/.prep.lock"
  if ! flock -n 8; then
    echo "[run_one] $name: waiting for preparation $prep (another runner is preparing it: $pdir/run.log)"
    waited=0
    step="${DEM_PREP_WAIT_MESSAGE_S:-60}"
    until flock -w "$step" 8; do
      if [ "$got_signal" -eq 1 ]; then echo "[run_one] $name: stopped while waiting for preparation $prep"; exit 3; fi
      waited=$((waited + step))
      echo "[run_one] $name: still waiting for preparation $prep (${waited} s)"
    done
    [ "$got_signal" -eq 1 ] && { echo "[run_one] $name: stopped while waiting for preparation $prep"; exit 3; }
  fi
  read_status "$pdir"
  remove_stale_tmp "$pdir"
  mark_lost "$pdir"
  pstatus="$status"
  case "$pstatus" in
    "stopped after isotropic"*) ;;
    failed*)
      if [ "${DEM_RETRY_FAILED:-0}" != 1 ]; then
        echo "[run_one] $name: its preparation $prep FAILED ($pdir: $pstatus); not sheared (DEM_RETRY_FAILED=1 prepares it again)" >&2
        exit 4
      fi ;;
  esac
  if [ "${pstatus#stopped after isotropic}" = "$pstatus" ] || [ ! -f "$pdir/sample.h5" ]; then
    if [ -n "$(ls "$pdir"/checkpoints/ckpt_*.h5 2>/dev/null)" ]; then paction="prepare (resume)"; else paction="prepare"; fi
    run_solver "$pdir" "$paction for $name" "$DEM_BIN" "$pdir/config.toml" --set "output.dir=$pdir" --restart auto \
      --overwrite --stop-after isotropic
    case "$rc" in
      0) ;;
      3) [ "$wall" = 0 ] || echo "[run_one] $name: preparation $prep checkpointed and halted after ${wall} s (run again to resume)"
         exit 3 ;;
      *) if [ "$rc" -eq 74 ] || [ "$rc" -gt 128 ]; then
           echo "[run_one] $name: preparation $prep stopped after ${wall} s: $(exit_meaning "$rc" "$pdir"); last lines of its run.log:" >&2
         else
           echo "[run_one] $name: preparation $prep FAILED: dem_triaxial exited $rc after ${wall} s; last lines of $pdir/run.log:" >&2
         fi
         tail -n 5 "$pdir/run.log" >&2; exit "$rc" ;;
    esac
    read_status "$pdir"
    if [ "${status#stopped after isotropic}" = "$status" ] || [ ! -f "$pdir/sample.h5" ]; then
      echo "[run_one] $name: preparation $prep ended without a sample ($pdir: $status)" >&2; exit 1
    fi
    echo "[run_one] $name: preparation $prep done after ${wall} s"
  fi
  flock -u 8
  exec 8>&-
  from_sample=(--from-sample "$pdir/sample.h5")
elif [ -n "$prep" ] && [ -f "$sweep/_prep/$prep/sample.h5" ]; then
  # resuming: the test's own checkpoint comes first; the sample is there for when none of them is
  # good (the solver sets a damaged one aside and then shears from the sample again)
  from_sample=(--from-sample "$sweep/_prep/$prep/sample.h5")
fi

restart=(--restart auto)
if [ "$redo" -eq 1 ]; then action="redo (--redo)"; restart=()
elif [ -n "$ckpt" ]; then action="resume $(basename "$ckpt")"
elif [ -n "$prep" ]; then action="shear from _prep/$prep"
else action="start"; fi
run_solver "$dir" "$action" "$DEM_BIN" "$dir/config.toml" --set "output.dir=$dir" "${restart[@]}" "${from_sample[@]}" --overwrite
trap - TERM USR1 INT
case "$rc" in
  0) echo "[run_one] $name: complete after ${wall} s" ;;
  3) [ "$wall" = 0 ] || echo "[run_one] $name: checkpointed and halted after ${wall} s (run again to resume)" ;;
  *) echo "[run_one] $name: $(exit_meaning "$rc" "$dir") after ${wall} s; last lines of $dir/run.log:" >&2
     tail -n 5 "$dir/run.log" >&2 ;;
esac
exit "$rc"
