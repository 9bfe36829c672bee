#!/usr/bin/env bash
# The kill -9 fault test at full size: 50 short jobs, the daemon killed 8 times at random
# moments (fixed seed), then every acknowledged job accounted for and every result read
# back byte for byte. The suite runs it with 16 jobs and 3 kills.
set -euo pipefail
cd "$(dirname "$0")/.."
MAGALIGN_FAULT_JOBS=50 build/tests/server/test_daemon --gtest_filter='DaemonFaults.KilledAtRandomMomentsLosesNoAcknowledgedJob'
