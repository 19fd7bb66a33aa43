#!/usr/bin/env bash
# Submits an expanded sweep (tools/sweep.py expand) as ONE SLURM array job, one array task per
# test (job_scripts/slurm_task.sh). By default only the tests not yet complete are submitted
# (their array indices = their line in tests.txt - 1); finished tests would be skipped anyway.
#
#   job_scripts/submit_slurm.sh SWEEPDIR [--ranks N] [--time D-HH:MM:SS] [--signal-lead SECONDS]
#                               [--max-parallel M] [--partition P] [--all] [--dem BIN]
#                               [--launch mpirun|srun] [--dry-run] [-- extra sbatch arguments]
#
#   --ranks N          MPI ranks per test (sbatch --ntasks; default 1)
#   --time T           wall-time limit per task (default 24:00:00); a test that needs longer
#                      checkpoints before the limit and requeues itself
#   --signal-lead S    seconds before the limit at which SLURM sends SIGUSR1 (default 300; a
#                      full-size checkpoint takes seconds, SLURM's signal timer ticks ~60 s)
#   --max-parallel M   at most M tasks at once (--array=...%M)
#   --all              submit every test, also the complete ones (they exit at once)
#   --launch L         how a task starts the ranks (default mpirun; srun uses --mpi=pmix)
# Output of task k: SWEEPDIR/slurm/<jobid>_<k>.out (appended across requeues). Tasks whose tests
# share a preparation (SWEEPDIR/preparations.txt): the first prepares it, the others wait for it
# (a lock; a "waiting for preparation" line a minute), then each shears its own test.
#   job_scripts/submit_slurm.sh --help | --version
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
[ $# -ge 1 ] || { sed -n '2,23p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
case "$1" in
  -h|--help) sed -n '2,23p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) exec "$here/run_one.sh" --version ;;
esac
sweep="$(cd "$1" 2>/dev/null && pwd)" || { echo "submit_slurm: no sweep folder '$1'; nothing submitted" >&2; exit 2; }
shift
ranks=1; tlimit=24:00:00; lead=300; maxpar=""; part=""; all=0; dry=0; launch=mpirun; extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --ranks) ranks="$2"; shift 2 ;;
    --time) tlimit="$2"; shift 2 ;;
    --signal-lead) lead="$2"; shift 2 ;;
    --max-parallel) maxpar="%$2"; shift 2 ;;
    --partition) part="$2"; shift 2 ;;
    --all) all=1; shift ;;
    --dem) export DEM_BIN="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"; shift 2 ;;
    --launch) launch="$2"; shift 2 ;;
    --dry-run) dry=1; shift ;;
    --) shift; extra=("$@"); break ;;
    *) echo "submit_slurm: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
if [ ! -f "$sweep/tests.txt" ]; then
  echo "submit_slurm: $sweep is not an expanded sweep (no tests.txt: tools/sweep.py expand SWEEP.toml $sweep first); nothing submitted" >&2
  exit 2
fi
n=$(grep -c . "$sweep/tests.txt")
if [ "$all" -eq 1 ]; then
  indices="0-$((n - 1))"
else
  if [ -n "${DEM_PYTHON:-}" ]; then PY="$DEM_PYTHON"; elif [ -x /usr/bin/python3 ]; then PY=/usr/bin/python3; else PY=python3; fi
  indices="$("$PY" "$here/../tools/sweep.py" status "$sweep" --unfinished-indices)" ||
    { echo "submit_slurm: cannot read the sweep's status with $PY (set DEM_PYTHON to a python 3.11+ with h5py)" >&2; exit 5; }
  [ -n "$indices" ] || { echo "submit_slurm: every test of $sweep is complete"; exit 0; }
fi
mkdir -p "$sweep/slurm"
args=(--job-name "dem-$(basename "$sweep")" --array "${indices}${maxpar}" --ntasks "$ranks" --cpus-per-task 1
      --time "$tlimit" --signal "B:USR1@${lead}" --requeue --open-mode append
      --output "$sweep/slurm/%A_%a.out" --chdir "$sweep"
      --export "ALL,DEM_RANKS=${ranks},DEM_LAUNCH=${launch},DEM_JOB_SCRIPTS=${here}${DEM_BIN:+,DEM_BIN=$DEM_BIN}")
[ -n "$part" ] && args+=(--partition "$part")
args+=("${extra[@]}")
echo "sbatch ${args[*]} $here/slurm_task.sh $sweep"
[ "$dry" -eq 1 ] && exit 0
sbatch --parsable "${args[@]}" "$here/slurm_task.sh" "$sweep"
