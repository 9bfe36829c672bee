#!/usr/bin/env bash
# Installs the Debian 12 packages magalign builds and tests with (as root). Skips the
# package index update when everything is already there.
#   bash scripts/install-deps.sh            build and test packages (README, scripts/test.sh)
#   bash scripts/install-deps.sh --build    only what building needs (the build stage of
#                                           docker/Dockerfile, which builds no tests)
#   bash scripts/install-deps.sh --runtime  only what the built programs need to run (the
#                                           slim stage of docker/Dockerfile)
set -euo pipefail
runtime=(libcpp-httplib0.11 libsqlite3-0 libssl3 libosmesa6 libpng16-16)
build=(build-essential cmake pkg-config libeigen3-dev nlohmann-json3-dev
       libcpp-httplib-dev libsqlite3-dev libssl-dev libosmesa6-dev libpng-dev)
# slurm-wlm and munge: the tests of the Slurm executor start a one-node cluster on loopback;
# lammps and openmpi-bin: the same-physics test runs Debian's lmp (and its read_dump reads
# the exported frames); python3-vtk9: VTK reads the exported .vtp and .pvd files.
# clang-14 and libfuzzer-14-dev: the fuzz target of the body parsers (tests/fuzz, libFuzzer).
test=(googletest libgtest-dev libbenchmark-dev chromium slurm-wlm munge lammps openmpi-bin python3-vtk9 clang-14 libfuzzer-14-dev)
case "${1:-}" in
  --runtime) packages=("${runtime[@]}") ;;
  --build | "")
    packages=("${runtime[@]}" "${build[@]}")
    [ -z "${1:-}" ] && packages+=("${test[@]}")
    # node 18 or later builds the dashboard's assets and drives the browser tests; Debian's
    # nodejs and npm only when there is no node yet.
    command -v node >/dev/null || packages+=(nodejs)
    command -v npm >/dev/null || packages+=(npm)
    ;;
  *) echo "usage: $0 [--build | --runtime]" >&2; exit 2 ;;
esac
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
