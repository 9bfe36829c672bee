#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# With the unit and end-to-end tests again under ASan + UBSan, and the concurrency tests
# under TSan (tests/CMakeLists.txt).
bash scripts/build.sh "-DMAGALIGN_SANITIZE_TESTS=asan;tsan"
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 600
