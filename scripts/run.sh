#!/usr/bin/env bash
# Installs what is missing, builds, and runs the paper's 1.4 T case with the command-line
# tool (the daemon arrives with the REST service). Results land in runs/paper-1.4T/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
exec build/server/magalign run --preset paper-1.4T --out runs/paper-1.4T "$@"
