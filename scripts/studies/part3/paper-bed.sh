#!/usr/bin/env bash
# Stage 2 of the paper bed (paper-1.4T's 1000 spheres, 3 µs) from the beds that the packing
# protocol study packed with the paper's protocol (seeds 1, 2 and 3; docs/RESULTS.md, "The
# packing protocol"), once for every variant of VARIANTS and every seed; then the table of
# alpha_final and alpha_mean_last10 (mean ± sample standard deviation over the seeds) and the
# moments' alpha where the magnetisation model induces them. A rerun keeps finished runs.
#   bash scripts/studies/part3/paper-bed.sh VARIANTS OUT_DIR [BEDS_DIR] [JOBS]
# VARIANTS: one variant a line, "NAME: --set key=value ..." (# starts a comment); the beds
# are BEDS_DIR/paper-sK/bed/packing.bin (default runs/protocol, made by
# scripts/packing-protocol-study.sh). Stage 2 only: options of stage 1 in a variant (friction,
# restitution) act in stage 2 alone here.
set -euo pipefail
cd "$(dirname "$0")/../../.."
bin=${MAGALIGN:-build/server/magalign}
variants=${1:?usage: paper-bed.sh VARIANTS OUT_DIR [BEDS_DIR] [JOBS]}
out=${2:?usage: paper-bed.sh VARIANTS OUT_DIR [BEDS_DIR] [JOBS]}
beds=${3:-runs/protocol}
jobs=${4:-2}
mkdir -p "$out"
run_one() {  # "SEED<TAB>NAME: SETS"
  local seed=${1%%$'\t'*} line=${1#*$'\t'}
  local name=${line%%:*} sets=${line#*:}
  local dir="$out/$name/s$seed"
  [ -f "$dir/summary.json" ] && grep -q '"status": "completed"' "$dir/summary.json" && return 0
  local args; eval "args=($sets)"
  "$bin" run --preset paper-1.4T --set seed="$seed" --set numerics.threads=1 "${args[@]}" \
    --packing "$beds/paper-s$seed/bed/packing.bin" --out "$dir" --quiet
}
export -f run_one; export bin out beds
grep -v '^\s*\(#\|$\)' "$variants" | while IFS= read -r line; do
  for seed in 1 2 3; do printf '%s\t%s\n' "$seed" "$line"; done
done | xargs -P "$jobs" -d '\n' -n 1 bash -c 'run_one "$0"'

python3 - "$variants" "$out" <<'PY'
import json, statistics, sys
from pathlib import Path
variants, out = sys.argv[1], Path(sys.argv[2])
names = [l.split(":", 1)[0] for l in open(variants) if l.strip() and not l.lstrip().startswith("#")]
keys = ["alpha_final", "alpha_mean_last10", "alpha_moment_final", "t90_stay_s"]
print("| variant | " + " | ".join(k[:-2] + " (µs)" if k.endswith("_s") else k for k in keys) + " | seeds |")
print("|---|" + "---|" * (len(keys) + 1))
for name in names:
    runs = [json.loads(p.read_text()) for p in sorted((out / name).glob("s*/summary.json"))]
    runs = [r for r in runs if r.get("status") == "completed"]
    cells = []
    for k in keys:
        v = [r[k] * (1e6 if k.endswith("_s") else 1) for r in runs if r.get(k) is not None]
        cells.append("–" if not v else f"{statistics.mean(v):.3f} ± {statistics.stdev(v) if len(v) > 1 else 0:.3f}")
    print(f"| {name} | " + " | ".join(cells) + f" | {len(runs)} |")
PY
