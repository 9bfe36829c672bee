#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# With the daemon's concurrency tests again under TSan, and the engine's unit tests and the
# body parsers' fuzzing under ASan + UBSan in a clang tree (tests/CMakeLists.txt); the GCC
# ASan + UBSan run of the daemon's parts ("asan") is not in the suite: it alone takes about
# 19 min (docs/VALIDATION.md, "Under sanitizers").
bash scripts/build.sh -DMAGALIGN_SANITIZE_TESTS=tsan
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 600
