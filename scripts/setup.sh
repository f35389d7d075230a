#!/usr/bin/env bash
# From a fresh Debian machine: install what is missing, configure, build, run the quick-start
# sweep and plot its basin map. Usage: scripts/setup.sh [BUILD_DIR] (default: build).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}

packages=(cmake make g++ pkg-config libeigen3-dev libhdf5-dev zlib1g-dev nlohmann-json3-dev catch2 libcli11-dev
          libboost-dev   # only for the optional second implementation tests/reference/odeint_sweep.cpp
          python3 python3-numpy python3-h5py python3-matplotlib python3-xarray python3-netcdf4
          python3-dev pybind11-dev python3-pybind11 python3-pytest python3-pandas   # the Python module (python/)
          slurmctld slurmd slurm-client munge)   # Slurm: scripts/slurm/ and its test (tests/test_slurm.py)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo=sudo
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >/dev/null
fi

cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)"
"$build"/slipsweep run sweeps/quickstart.json --force
/usr/bin/python3 analysis/plot_basin.py results/quickstart.h5 -o results/quickstart.png
echo "setup: basin map in results/quickstart.png"
