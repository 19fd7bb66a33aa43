#!/usr/bin/env bash
# Benchmark suite (a benchmark, not a test): builds Release, prepares the shared packing once,
# then runs our solver and the peers (LIGGGHTS, LAMMPS; Debian packages) on the same packing in
# the same session, alternating the codes repeat by repeat so that machine load hits all alike,
# and prints particle-steps/s, our time per stage, imbalance, ghosts, memory and the ratios.
#
#   tools/bench/bench.sh [--workload standard|mix|both] [--repeats 3] [--steps 2000]
#                        [--ranks "1 2"] [--peers "liggghts lammps"] [--out DIR] [--no-cartesian] [--no-ceiling]
#                        [--baseline NAME=PATH ...]   (an older dem_bench, timed at 1 rank as ours-NAME:
#                                                      before/after ratios; standard workload only)
#
#   standard: 40,000 dense spheres in the 80 x 39.1 x 39.1 mm box, six walls (tools/bench/peers,
#             PEERS_README.md), the x walls moving in at 0.02 m/s, dt 1e-6 s, skin 0.15 mm.
#   mix:      the 30 % rubber mixture (Table 1 RC 30 % counts: 18,995 sand + 631 rubber, size
#             ratio ~3), same box, generated and loaded the same way (MIX=1 prepare.sh).
#   steal:    every run records each CPU's steal time (/proc/stat: the hypervisor running another
#             guest on our virtual CPU); summary.md gives each code's stolen share and the 1 -> 2
#             efficiency with the stolen time taken out. Ranks in lock step all wait for a stolen one.
#   ceiling:  with 2 in --ranks, each repeat also runs two independent 1-rank copies of ours at once,
#             one pinned to each core (ours-pair0/1): their summed rate over twice the 1-rank rate is
#             what this machine allows two processes with no communication at all, the ceiling of
#             any code's 1 -> 2 rank efficiency here (shared caches, memory bandwidth, host load).
# Packings are kept in /tmp/dem-peers and /tmp/dem-peers-mix (REGEN=1 rebuilds them).
# Raw outputs go to DIR (default build-release/bench/<date>); summary.md / summary.csv there.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
WORKLOAD=standard REPEATS=3 STEPS=2000 RANKS="1 2" PEERS="liggghts lammps" OUT="" CART=1 BASELINES="" CEIL=1
while [ $# -gt 0 ]; do
  case "$1" in
    --workload) WORKLOAD="$2"; shift 2 ;;
    --repeats) REPEATS="$2"; shift 2 ;;
    --steps) STEPS="$2"; shift 2 ;;
    --ranks) RANKS="$2"; shift 2 ;;
    --peers) PEERS="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --no-cartesian) CART=0; shift ;;
    --no-ceiling) CEIL=0; shift ;;
    --baseline) BASELINES="$BASELINES $2"; shift 2 ;;
    -h|--help) sed -n 2,20p "$0"; exit 0 ;;
    *) echo "bench.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
case "$WORKLOAD" in standard|mix|both) ;; *) echo "bench.sh: --workload standard|mix|both" >&2; exit 2 ;; esac

"$ROOT/tools/install_deps.sh" --peers
. "$ROOT/tools/env.sh"
cmake -S "$ROOT" -B "$ROOT/build-release" -DCMAKE_BUILD_TYPE=Release -DDEM_BUILD_TESTS=OFF > /dev/null
cmake --build "$ROOT/build-release" -j "$(nproc)" --target dem_bench > /dev/null
BENCH="$ROOT/build-release/bin/dem_bench"
PEERDIR="$ROOT/tools/bench/peers"
OUT="${OUT:-$ROOT/build-release/bench/$(date -u +%Y%m%dT%H%M%S)}"
mkdir -p "$OUT"
MPI="mpirun --oversubscribe --allow-run-as-root --bind-to core"
echo "[bench] outputs in $OUT"
{
  echo "date = $(date -u +%FT%TZ)"
  echo "git = $(git -C "$ROOT" rev-parse --short HEAD)$(git -C "$ROOT" diff --quiet || echo -dirty)"
  echo "cpu = $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
  echo "cores = $(nproc)"
  echo "load_before = $(cut -d' ' -f1-3 /proc/loadavg)"
} > "$OUT/machine.txt"

prepare() {  # $1 = run folder, $2 = MIX flag
  if [ ! -s "$1/liggghts_loaded.restart" ] || [ ! -s "$1/lammps_loaded.restart" ] || [ "${REGEN:-0}" = 1 ]; then
    echo "[bench] preparing the packing in $1 (LAMMPS radius growth + peer settles; minutes)"
    MIX="$2" NO_YADE=1 "$PEERDIR/prepare.sh" "$1" > "$OUT/prepare_$(basename "$1").log" 2>&1
  fi
}

ours_args() {  # $1 workload, $2 run folder: dem_bench's arguments for the workload
  local extra=""
  [ "$1" = mix ] && extra=" --rubber-min-diameter 3.0e-3"
  echo "--packing $2/packing.data --walls $2/walls.txt --steps $STEPS --settle 2000$extra"
}

steal_ticks() {  # every CPU's steal (/proc/stat, USER_HZ ticks): the time the hypervisor ran something else
  awk '/^cpu[0-9]/ {printf "%s ", $9} END {print ""}' /proc/stat
}

header() {  # $1 output file, $2 command, $3 steal ticks before: the lines every run's output begins with
  { echo "command = $2"; echo "load = $(cut -d' ' -f1 /proc/loadavg)"; echo "clk_tck = $(getconf CLK_TCK)"
    echo "steal_ticks_before = $3"; } > "$1"
}

run_one() {  # $1 workload, $2 code, $3 ranks, $4 repeat, $5 run folder
  local wl="$1" code="$2" np="$3" rep="$4" run="$5" f cmd launch=""
  f="$OUT/${wl}_${code}_np${np}_r${rep}.out"
  [ "$np" -gt 1 ] && launch="$MPI -np $np"
  case "$code" in
    ours|ours-cartesian|ours-base-*)  # ours: the default decomposition (METIS); ours-cartesian: bisection
      local extra="" bin="$BENCH"
      if [[ "$code" == ours-base-* ]]; then
        for b in $BASELINES; do [ "ours-base-${b%%=*}" = "$code" ] && bin="${b#*=}"; done
      fi
      [ "$code" = ours-cartesian ] && extra=" --decomposition cartesian"
      cmd="$launch $bin $(ours_args "$wl" "$run")$extra" ;;
    liggghts) cmd="$launch liggghts -in $PEERDIR/liggghts/bench.lgt -var run $run -var dir $PEERDIR/liggghts -var nsteps $STEPS -log none" ;;
    lammps) cmd="$launch lmp -in $PEERDIR/lammps/bench.lmp -var run $run -var dir $PEERDIR/lammps -var nsteps $STEPS -log none" ;;
  esac
  header "$f" "$cmd" "$(steal_ticks)"
  # shellcheck disable=SC2086
  ( cd "$run" && /usr/bin/time -v $cmd ) >> "$f" 2>&1 || echo "[bench] $code np$np failed: see $f" >&2
  echo "steal_ticks_after = $(steal_ticks)" >> "$f"
  printf '[bench] %-8s %-12s np%s repeat %s done\n' "$wl" "$code" "$np" "$rep"
}

run_pair() {  # $1 workload, $2 repeat, $3 run folder: two independent 1-rank copies at once
  local wl="$1" rep="$2" run="$3" c pids="" before
  before="$(steal_ticks)"
  for c in 0 1; do
    local f="$OUT/${wl}_ours-pair${c}_np1_r${rep}.out"
    local cmd="taskset -c $c $BENCH $(ours_args "$wl" "$run")"
    header "$f" "$cmd" "$before"
    # shellcheck disable=SC2086
    ( cd "$run" && /usr/bin/time -v $cmd ) >> "$f" 2>&1 &
    pids="$pids $!"
  done
  # shellcheck disable=SC2086
  wait $pids || echo "[bench] ours-pair failed: see $OUT/${wl}_ours-pair*_np1_r${rep}.out" >&2
  for c in 0 1; do echo "steal_ticks_after = $(steal_ticks)" >> "$OUT/${wl}_ours-pair${c}_np1_r${rep}.out"; done
  printf '[bench] %-8s %-12s np1 repeat %s done\n' "$wl" "ours-pair x2" "$rep"
}

WLS="$WORKLOAD"; [ "$WORKLOAD" = both ] && WLS="standard mix"
for wl in $WLS; do
  run="/tmp/dem-peers"; mixflag=0
  [ "$wl" = mix ] && { run="/tmp/dem-peers-mix"; mixflag=1; }
  prepare "$run" "$mixflag"
  for rep in $(seq 1 "$REPEATS"); do
    for np in $RANKS; do
      codes="ours $PEERS"
      if [ "$np" = 1 ] && [ "$wl" = standard ]; then for b in $BASELINES; do codes="$codes ours-base-${b%%=*}"; done; fi
      [ "$CART" = 1 ] && [ "$np" -gt 1 ] && codes="ours ours-cartesian $PEERS"
      for code in $codes; do run_one "$wl" "$code" "$np" "$rep" "$run"; done
      [ "$CEIL" = 1 ] && [ "$np" = 2 ] && run_pair "$wl" "$rep" "$run"
    done
  done
done
echo "load_after = $(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/machine.txt"
/usr/bin/python3 "$ROOT/tools/bench/summarize.py" "$OUT"
