#!/usr/bin/env bash
# Configures and builds everything (Release) into build/. Extra arguments go to the
# configure step, e.g. -DMAGALIGN_TESTS=OFF -DMAGALIGN_BENCH=OFF (docker/Dockerfile).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build build -j "$(nproc)"
