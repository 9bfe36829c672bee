#!/usr/bin/env bash
# The dashboard's npm packages from the lock file (again only when it changed), uPlot and
# three.js (with its OrbitControls, importing three by a relative path: the dashboard has
# no import map) copied into web/vendor/ where magalignd serves it. Run by the build (CMakeLists.txt).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f node_modules/.package-lock.json ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
  npm ci --no-audit --no-fund
fi
mkdir -p web/vendor
cp node_modules/uplot/dist/uPlot.esm.js node_modules/uplot/dist/uPlot.min.css web/vendor/
cp node_modules/three/build/three.module.js node_modules/three/build/three.core.js web/vendor/
sed "s#from 'three';#from './three.module.js';#" node_modules/three/examples/jsm/controls/OrbitControls.js \
  > web/vendor/OrbitControls.js
