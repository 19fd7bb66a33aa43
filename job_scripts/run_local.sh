#!/usr/bin/env bash
# Local runner: works through an expanded sweep (tools/sweep.py expand) on one machine, N tests at
# a time with R MPI ranks each, with the skip/resume logic of job_scripts/run_one.sh (finished tests
# are skipped, interrupted ones resume from their newest checkpoint). Stop it with Ctrl-C or
# SIGTERM: every running test writes a checkpoint and halts; run the same command again to go on.
#
#   job_scripts/run_local.sh SWEEPDIR [-j N] [-n RANKS] [--only NAME,NAME|INDEX,...] [--redo NAME,...] [--dem BIN]
#   job_scripts/run_local.sh --help | --version
#
#   -j N       tests at a time (default 1)
#   -n RANKS   MPI ranks per test (default 1; 1 rank runs without mpirun)
#   --only     a comma-separated subset (names or 0-based indices), in that order
#   --redo     run these tests (names only) again from the beginning, also when complete
#   --dem BIN  dem_triaxial binary (else DEM_BIN, else build-release/bin, build/bin)
# Other DEM_* variables of run_one.sh pass through. Tests that share a preparation wait for the
# one that prepares it. A test that is not in tests.txt stops the runner before it starts anything.
# Exit 0 when every selected test is complete, 3 when stopped (tests halted with checkpoints), 1
# when a test failed or its storage is full (no further test is started then), 2 bad arguments.
set -u
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
usage() { sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//' >&"${2:-2}"; exit "${1:-2}"; }
if [ -n "${DEM_PYTHON:-}" ]; then PY="$DEM_PYTHON"; elif [ -x /usr/bin/python3 ]; then PY=/usr/bin/python3; else PY=python3; fi
[ $# -ge 1 ] || usage
case "$1" in
  -h|--help) usage 0 1 ;;
  --version) exec "$here/run_one.sh" --version ;;
  -*) echo "run_local: the first argument is the sweep folder (got option '$1')" >&2; usage ;;
esac
sweep="$1"; shift
jobs_n=1; ranks=1; only=""; redo=""
while [ $# -gt 0 ]; do
  case "$1" in
    -j|-n|--only|--redo|--dem)
      [ $# -ge 2 ] && [ -n "$2" ] || { echo "run_local: $1 needs a value" >&2; usage; } ;;
  esac
  case "$1" in
    -j) jobs_n="$2"; shift 2 ;;
    -n) ranks="$2"; shift 2 ;;
    --only) only="$2"; shift 2 ;;
    --redo) redo="$2"; shift 2 ;;
    --dem) export DEM_BIN="$2"; shift 2 ;;
    -h|--help) usage 0 1 ;;
    *) echo "run_local: unknown argument '$1'" >&2; usage ;;
  esac
done
for v in "$jobs_n" "$ranks"; do
  [[ "$v" =~ ^[1-9][0-9]*$ ]] || { echo "run_local: -j and -n take a whole number >= 1 (got '$v')" >&2; exit 2; }
done
if [ ! -f "$sweep/tests.txt" ]; then
  echo "run_local: $sweep is not an expanded sweep (no tests.txt: tools/sweep.py expand SWEEP.toml $sweep first); nothing started" >&2
  exit 2
fi
export DEM_RANKS="$ranks"
mapfile -t all_tests < <(grep . "$sweep/tests.txt")
# --only and --redo name tests of this sweep: one that is not stops the runner before anything starts
declare -A is_test=() redo_of=()
for t in "${all_tests[@]}"; do is_test[$t]=1; done
if [ -n "$only" ]; then
  IFS=, read -r -a list <<< "$only"
  for t in "${list[@]}"; do
    if [[ "$t" =~ ^[0-9]+$ ]]; then
      [ "$t" -lt "${#all_tests[@]}" ] || { echo "run_local: --only: index $t is past the last test (${#all_tests[@]} in $sweep/tests.txt); nothing started" >&2; exit 2; }
    else
      [ -n "${is_test[$t]:-}" ] || { echo "run_local: --only: no test '$t' in $sweep/tests.txt; nothing started" >&2; exit 2; }
    fi
  done
else
  list=("${all_tests[@]}")
fi
if [ -n "$redo" ]; then
  IFS=, read -r -a rl <<< "$redo"
  for t in "${rl[@]}"; do
    [ -n "${is_test[$t]:-}" ] || { echo "run_local: --redo: no test '$t' in $sweep/tests.txt (--redo takes names); nothing started" >&2; exit 2; }
    redo_of[$t]=1
  done
fi
if [ -z "$only" ] && [ -f "$sweep/preparations.txt" ]; then
  # the first test of each shared preparation first: distinct preparations are made side by side,
  # and a runner waits for a preparation that another one makes only when none is left to make
  mapfile -t list < <(awk 'NR == FNR { p[$1] = $2; next } NF {
      k = ($1 in p) ? p[$1] : $1; if (!(k in seen)) { seen[k] = 1; print $1 } else rest[++n] = $1 }
    END { for (i = 1; i <= n; i++) print rest[i] }' "$sweep/preparations.txt" "$sweep/tests.txt")
fi

stopping=0
declare -A running=()   # pid -> test
stop() {
  stopping=1
  echo "[run_local] stopping: asking ${#running[@]} running test(s) to checkpoint" >&2
  for pid in "${!running[@]}"; do kill -USR1 "$pid" 2>/dev/null; done
}
trap stop INT TERM USR1

n_ok=0; n_halt=0; n_fail=0
reap() {  # wait for one test to end (a trapped signal interrupts the wait: then just return)
  local pid=""
  wait -n -p pid "${!running[@]}"
  [ -z "$pid" ] && return 0
  kill -0 "$pid" 2>/dev/null && return 0   # the wait was interrupted by a signal: still running
  wait "$pid"                               # its real exit status (bash keeps it)
  local rc=$?
  case "$rc" in
    0) n_ok=$((n_ok + 1)) ;;
    3) n_halt=$((n_halt + 1)) ;;
    74) n_fail=$((n_fail + 1)); stopping=1
        echo "[run_local] ${running[$pid]}: exit 74, the storage of its folder is full: no further test is started (make room, then run again)" >&2 ;;
    *) n_fail=$((n_fail + 1)); echo "[run_local] ${running[$pid]}: exit $rc" >&2 ;;
  esac
  unset "running[$pid]"
}
t0=$(date +%s)
for t in "${list[@]}"; do
  [ -z "$t" ] && continue
  while [ "${#running[@]}" -ge "$jobs_n" ]; do reap; done
  [ "$stopping" -eq 1 ] && break
  if [ -n "${redo_of[$t]:-}" ]; then "$here/run_one.sh" "$sweep" "$t" --redo & else "$here/run_one.sh" "$sweep" "$t" & fi
  running[$!]="$t"
done
while [ "${#running[@]}" -gt 0 ]; do reap; done
echo "[run_local] $n_ok complete, $n_halt halted, $n_fail failed in $(( $(date +%s) - t0 )) s"
"$PY" "$here/../tools/sweep.py" status "$sweep" | tail -n 1
[ "$n_fail" -gt 0 ] && exit 1
{ [ "$n_halt" -gt 0 ] || [ "$stopping" -eq 1 ]; } && exit 3
exit 0
