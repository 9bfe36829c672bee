#!/usr/bin/env bash
# Installs what is missing, builds, and starts the job service magalignd with its built-in
# defaults: http://127.0.0.1:8080, the database ./var/magalign.db (created with its folder),
# the dashboard root ./web. Extra arguments go to magalignd (see magalignd --help).
# Ctrl-C or SIGTERM checkpoints running jobs; the next start resumes them.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
exec build/server/magalignd "$@"
