#!/usr/bin/env bash
# How many steps the dipole forces may skip (numerics.dipole_every, r-RESPA; docs/RESULTS.md,
# "Multiple time stepping"): the paper bed packed once (paper-1.4T, seed 1), then stage 2 at
# 0.1, 0.5 and 1.4 T with the easy axes of seeds 1, 2 and 3, the dipoles every 1, 5, 10, 20
# and 50 steps, two runs at a time; then the table. A rerun keeps finished runs.
#   bash scripts/respa-study.sh [OUT_DIR] [JOBS]     (default runs/respa, 2 at a time)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${MAGALIGN:-build/server/magalign}
out=${1:-runs/respa}
jobs=${2:-2}
mkdir -p "$out"
[ -f "$out/bed/summary.json" ] || "$bin" run --preset paper-1.4T --set packing.protocol=paper --set alignment.duration_us=0.01 --out "$out/bed" --quiet
for field in 0.1 0.5 1.4; do for k in 1 5 10 20 50; do for seed in 1 2 3; do
  echo "$field $k $seed"
done; done; done | xargs -P "$jobs" -L 1 bash -c '
  dir="$0/B$2-k$3-s$4"
  [ -f "$dir/summary.json" ] && grep -q "\"status\": \"completed\"" "$dir/summary.json" && exit 0
  "$1" run --preset paper-1.4T --set alignment.field_T="$2" --set numerics.dipole_every="$3" --set seed="$4" \
    --set numerics.threads=1 --packing "$0/bed/packing.bin" --out "$dir" --quiet' "$out" "$bin"
python3 - "$out" <<'PY'
import csv, json, statistics, sys
out = sys.argv[1]
times_ns = [20, 50, 100, 200, 400, 1000]
print("| B (T) | k | " + " | ".join(f"α({t} ns)" for t in times_ns) + " | α_final | largest \\|Δ\\| to k = 1 |")
print("|---|---|" + "---|" * (len(times_ns) + 2))
for field in ["0.1", "0.5", "1.4"]:
    ref = None
    for k in [1, 5, 10, 20, 50]:
        vals = []
        for seed in [1, 2, 3]:
            d = f"{out}/B{field}-k{k}-s{seed}"
            series = list(csv.DictReader(open(f"{d}/series.csv")))
            summary = json.load(open(f"{d}/summary.json"))
            ts = [float(r["t_s"]) for r in series]
            alphas = [float(r["alpha"]) for r in series]
            def at(t_ns):  # linear between the samples around t (their times depend on k)
                t = t_ns * 1e-9
                i = next(i for i in range(1, len(ts)) if ts[i] >= t)
                return alphas[i - 1] + (alphas[i] - alphas[i - 1]) * (t - ts[i - 1]) / (ts[i] - ts[i - 1])
            vals.append([at(t) for t in times_ns] + [summary["alpha_final"]])
        mean = [statistics.mean(c) for c in zip(*vals)]
        ref = ref or mean
        dev = max(abs(a - b) for a, b in zip(mean, ref))
        print(f"| {field} | {k} | " + " | ".join(f"{m:.4f}" for m in mean) + f" | {dev:.4f} |")
PY
