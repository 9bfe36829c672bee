#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# With the daemon's concurrency tests again under TSan (tests/CMakeLists.txt); the ASan +
# UBSan run ("asan") is not in the suite: it alone takes about 16 min (docs/VALIDATION.md).
bash scripts/build.sh -DMAGALIGN_SANITIZE_TESTS=tsan
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 600
