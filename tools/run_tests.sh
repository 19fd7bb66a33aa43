#!/usr/bin/env bash
# Builds everything (with the tests) and runs the whole test suite with ctest, including the
# LAMMPS cross-check (label "peer"; it is skipped only where lmp is missing).
#   tools/run_tests.sh [extra ctest arguments, e.g. -L unit]
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install_deps.sh --lammps   # LAMMPS: the peer of the "peer" cross-check test (tests/peer/)
. tools/env.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
cmake --build build -j "$(nproc)"
cd build && ctest --output-on-failure -j "$(nproc)" "$@"
