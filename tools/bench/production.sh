#!/usr/bin/env bash
# Production against kernel (a benchmark, not a test): the shearing stage of a full-size true
# triaxial test (dem_triaxial, with its servo, statistics, time series, snapshots and checkpoints
# on) against dem_bench on the same prepared sample (the contact kernel alone: the x walls moving
# at the production's platen speed, no servo, no statistics), alternated A B A B in the same run,
# as particle-steps/s and peak memory.
#
#   tools/bench/production.sh [--repeats 2] [--strain 2] [--ranks "1 2"] [--rc 0] [--out DIR]
#
#   --strain  shearing to this eps1 [%] from the prepared sample (snapshots at 0 and at the end)
#   --rc      rubber content [% by mass] of the sample (0: CS of Table 1, 43,362 particles)
# The sample (drivers/configs/full_size.toml at scale 1, sigma3 = 100 kPa) is prepared once with
# the same binary (dem_triaxial --stop-after isotropic, on the largest rank count). Outputs go to
# DIR (default build-release/bench/production-<date>): every run's log and timing.csv, summary.md.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
REPEATS=2 STRAIN=2 RANKS="1 2" RC=0 OUT=""
while [ $# -gt 0 ]; do
  case "$1" in
    --repeats) REPEATS="$2"; shift 2 ;;
    --strain) STRAIN="$2"; shift 2 ;;
    --ranks) RANKS="$2"; shift 2 ;;
    --rc) RC="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    -h|--help) sed -n 2,14p "$0"; exit 0 ;;
    *) echo "production.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
"$ROOT/tools/install_deps.sh"
. "$ROOT/tools/env.sh"
cmake -S "$ROOT" -B "$ROOT/build-release" -DCMAKE_BUILD_TYPE=Release -DDEM_BUILD_TESTS=OFF > /dev/null
cmake --build "$ROOT/build-release" -j "$(nproc)" --target dem_triaxial dem_bench > /dev/null
BIN="$ROOT/build-release/bin"
OUT="${OUT:-$ROOT/build-release/bench/production-$(date -u +%Y%m%dT%H%M%S)}"
mkdir -p "$OUT"
MPI="mpirun --oversubscribe --allow-run-as-root --bind-to core"
CFG="$ROOT/drivers/configs/full_size.toml"
COMMON=(--set sample.scale=1.0 --set "sample.rubber_content_pct=$RC" --set isotropic.sigma0_kPa=100 --set shear.b=0.0)
{
  echo "date = $(date -u +%FT%TZ)"
  echo "git = $(git -C "$ROOT" rev-parse --short HEAD)$(git -C "$ROOT" diff --quiet || echo -dirty)"
  echo "cpu = $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
  echo "cores = $(nproc)"
  echo "load_before = $(cut -d' ' -f1-3 /proc/loadavg)"
  echo "command = $0 --repeats $REPEATS --strain $STRAIN --ranks \"$RANKS\" --rc $RC"
} > "$OUT/machine.txt"

maxr=1; for n in $RANKS; do [ "$n" -gt "$maxr" ] && maxr=$n; done
echo "[production] preparing the full-size sample (RC $RC %) on $maxr rank(s) in $OUT/prep"
$MPI -np "$maxr" "$BIN/dem_triaxial" "$CFG" "${COMMON[@]}" --set "output.dir=$OUT/prep" --stop-after isotropic \
  --overwrite > "$OUT/prep.log" 2>&1
SAMPLE="$OUT/prep/sample.h5"

for rep in $(seq 1 "$REPEATS"); do
  for np in $RANKS; do
    d="$OUT/production_np${np}_r${rep}"
    /usr/bin/time -f "max_rss_kib = %M" $MPI -np "$np" "$BIN/dem_triaxial" "$CFG" "${COMMON[@]}" \
      --set "shear.eps1_end_pct=$STRAIN" --set "shear.snapshot_strains_pct=[0.0,$STRAIN]" \
      --set "output.dir=$d" --from-sample "$SAMPLE" --overwrite > "$d.log" 2>&1
    echo "[production] production np$np repeat $rep: $(grep -m1 'shear (stage done)' "$d.log" | cut -c1-110)"
    # the kernel on the same sample, for as many steps, with the platens at the production's speed
    read -r steps vplaten < <(python3 - "$d" <<'EOF'
import csv, sys
d = sys.argv[1]
t = [r for r in csv.DictReader(open(d + "/timing.csv")) if r["stage"] == "shear"][-1]
rows = [r for r in csv.DictReader(open(d + "/timeseries.csv")) if float(r["stage"]) == 4]
print(t["steps"], 0.5 * float(rows[0]["strain_rate_per_s"]) * float(rows[0]["Lx_m"]))
EOF
)
    b="$OUT/bench_np${np}_r${rep}.out"
    $MPI -np "$np" "$BIN/dem_bench" --sample "$SAMPLE" --steps "$steps" --settle 0 --platen-speed "$vplaten" > "$b" 2>&1
    echo "[production] dem_bench  np$np repeat $rep: $(grep particle_steps_per_s "$b" | head -1)"
  done
done
echo "load_after = $(cut -d' ' -f1-3 /proc/loadavg)" >> "$OUT/machine.txt"

python3 "$ROOT/tools/bench/production_summary.py" "$OUT"
