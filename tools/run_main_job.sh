#!/usr/bin/env bash
# Builds (Release) and runs the main job: a reduced true triaxial test on 2 ranks with
# drivers/configs/main_job.toml, then plots eta and eps_v against eps_1.
#   tools/run_main_job.sh [extra dem_triaxial arguments, e.g. --set shear.b=0.8]
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install_deps.sh
. tools/env.sh
cmake -S . -B build-release -DCMAKE_BUILD_TYPE=Release -DDEM_BUILD_TESTS=OFF > /dev/null
cmake --build build-release -j "$(nproc)" > /dev/null
mpirun -n 2 build-release/bin/dem_triaxial drivers/configs/main_job.toml --overwrite "$@"
out=$(build-release/bin/dem_triaxial drivers/configs/main_job.toml "$@" --print-config | sed -n 's/^dir = "\(.*\)"$/\1/p')
/usr/bin/python3 tools/plot_triaxial.py "$out/results.h5" "$out/eta_epsv.png"
