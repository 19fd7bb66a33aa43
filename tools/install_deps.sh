#!/usr/bin/env bash
# Installs every Debian 12 package the project needs (idempotent: apt-get runs
# only when something is missing). Called by tools/run_main_job.sh and
# tools/run_tests.sh, so a fresh machine needs nothing else.
#   tools/install_deps.sh [--lammps] [--peers] [--paraview]
#     --lammps    also installs LAMMPS (the peer of the ctest "peer" cross-check, tests/peer/)
#     --peers     also installs every reference solver (lammps, liggghts)
#     --paraview  also installs ParaView with pvpython and Xvfb (tools/paraview_render.py, the ctest
#                 "viewer" test; Debian's ParaView renders through X, so headless runs use xvfb-run)
set -euo pipefail
PKGS=(build-essential cmake pkg-config libopenmpi-dev openmpi-bin libeigen3-dev libhdf5-openmpi-dev
      libmetis-dev libboost-dev libnlopt-dev libnlopt-cxx-dev nlohmann-json3-dev libtoml11-dev libcli11-dev hdf5-tools googletest libgtest-dev
      python3 python3-h5py python3-numpy python3-matplotlib clang libclang-rt-14-dev)
for arg in "$@"; do
  case "$arg" in
    --lammps) PKGS+=(lammps) ;;
    --peers) PKGS+=(lammps liggghts) ;;
    --paraview) PKGS+=(paraview python3-paraview xvfb xauth) ;;
    *) echo "install_deps.sh: unknown option '$arg' (use --lammps, --peers or --paraview)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[install_deps] installing: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
