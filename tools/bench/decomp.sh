#!/usr/bin/env bash
# Decomposition study (benchmark, not a test): the Cartesian (recursive bisection) split against the
# METIS k-way partition of the cell graph on the same packing, for several rank counts. Reports what
# does not depend on the machine's load: load imbalance (max / mean of the owned particles and of
# the cost = particles + listed pairs), ghosts in total and per rank, halo bytes and messages per
# step. Rank counts above the core count are oversubscribed on purpose: their timings are
# meaningless, their counts are exact (a projection of the communication volume at that size).
# Time per step at 1 and 2 ranks comes from tools/bench/bench.sh.
#
#   tools/bench/decomp.sh [--packing /tmp/dem-peers-mix] [--ranks "2 3 4 8 16"] [--steps 20]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
RUN=/tmp/dem-peers-mix RANKS="2 3 4 8 16" STEPS=20
while [ $# -gt 0 ]; do
  case "$1" in
    --packing) RUN="$2"; shift 2 ;;
    --ranks) RANKS="$2"; shift 2 ;;
    --steps) STEPS="$2"; shift 2 ;;
    -h|--help) sed -n 2,11p "$0"; exit 0 ;;
    *) echo "decomp.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
. "$ROOT/tools/env.sh"
BENCH="$ROOT/build-release/bin/dem_bench"
[ -x "$BENCH" ] || { cmake -S "$ROOT" -B "$ROOT/build-release" -DCMAKE_BUILD_TYPE=Release -DDEM_BUILD_TESTS=OFF > /dev/null;
                     cmake --build "$ROOT/build-release" -j "$(nproc)" --target dem_bench > /dev/null; }
[ -s "$RUN/packing.data" ] || { echo "decomp.sh: no packing in $RUN (run tools/bench/bench.sh --workload mix first)" >&2; exit 2; }
extra=""
case "$RUN" in *mix*) extra="--rubber-min-diameter 3.0e-3" ;; esac
echo "| ranks | decomposition | imbalance (particles) | imbalance (cost) | ghosts total | ghosts / rank | ghosts / owned | halo bytes / step | messages / step |"
echo "|---|---|---|---|---|---|---|---|---|"
for np in $RANKS; do
  for m in cartesian metis; do
    # shellcheck disable=SC2086
    out=$(mpirun --oversubscribe --allow-run-as-root -np "$np" "$BENCH" --packing "$RUN/packing.data" \
            --walls "$RUN/walls.txt" --steps "$STEPS" --settle 0 --decomposition "$m" $extra)
    v() { echo "$out" | sed -n "s/^$1 = //p"; }
    n=$(v particles) g=$(v ghosts_total)
    printf '| %s | %s | %.3f | %.3f | %s | %.0f | %.3f | %s | %s |\n' "$np" "$m" "$(v imbalance_particles)" \
      "$(v imbalance_cost)" "$g" "$(echo "$g / $np" | bc -l)" "$(echo "$g / $n" | bc -l)" \
      "$(v forward_bytes_per_step)" "$(v messages_per_step)"
  done
done
