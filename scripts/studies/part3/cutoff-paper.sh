#!/usr/bin/env bash
# What the cutoff leaves out on the paper bed (docs/RESULTS.md part 3): stage 2 only (3 µs)
# from the paper-protocol packings of seeds 1-3 (scripts/packing-protocol-study.sh makes
# them in PACKINGS/paper-sK/bed/packing.bin), at 0.1 and 1 T, with alignment.dipole_cutoff_d
# 2.5, 4, 6 and none and with 2.5 plus alignment.mean_field "box"; one thread per run, JOBS
# runs at a time; then the table (mean ± sample std over the seeds). A rerun keeps finished
# runs.
#   bash scripts/studies/part3/cutoff-paper.sh PACKINGS [OUT_DIR] [JOBS]
#   (default runs/p3/cutoff-paper, 2 at a time)
set -euo pipefail
cd "$(dirname "$0")/../../.."
bin=${MAGALIGN:-build/server/magalign}
packings=$1
out=${2:-runs/p3/cutoff-paper}
jobs=${3:-2}
mkdir -p "$out"
done_run() { [ -f "$1/summary.json" ] && grep -q '"status": "completed"' "$1/summary.json"; }
export -f done_run

# Slowest first (all pairs), so that the two slots stay busy to the end.
for cut in none 6 4 2.5 2.5+box; do for field in 0.1 1; do for seed in 1 2 3; do
  echo "$cut $field $seed"
done; done; done | xargs -P "$jobs" -L 1 bash -c '
  dir="$0/c$3-B$4-s$5"
  done_run "$dir" && exit 0
  mf=none; cut=$3
  [ "$cut" = 2.5+box ] && mf=box && cut=2.5
  nice -n 10 "$1" run --preset paper-1.4T --set alignment.field_T="$4" --set seed="$5" --set numerics.threads=1 \
    --set alignment.dipole_cutoff_d="$cut" --set alignment.mean_field="$mf" \
    --packing "$2/paper-s$5/bed/packing.bin" --out "$dir" --quiet' "$out" "$bin" "$packings"

python3 - "$out" <<'PY'
import csv, json, statistics, sys
out = sys.argv[1]
times_us = [0.1, 0.3, 1.0, 2.0]

def alpha_at(series, t_us):
    rows = list(csv.DictReader(open(series)))
    best = min(rows, key=lambda r: abs(float(r["t_s"]) * 1e6 - t_us))
    return float(best["alpha"])

def cell(v):
    sd = statistics.stdev(v) if len(v) > 1 else 0.0
    return f"{statistics.mean(v):.3f} ± {sd:.3f}"

cols = [f"α({t:g} µs)" for t in times_us] + ["alpha_final", "alpha_mean_last10"]
print("| field_T | dipole_cutoff_d | mean_field | " + " | ".join(cols) + " | seeds | wall (s) |")
print("|---|---|---|" + "---|" * len(cols) + "---|---|")
for field in ["0.1", "1"]:
    for cut in ["2.5", "2.5+box", "4", "6", "none"]:
        vals = [[] for _ in cols]
        wall = []
        for seed in [1, 2, 3]:
            d = f"{out}/c{cut}-B{field}-s{seed}"
            try:
                s = json.load(open(f"{d}/summary.json"))
            except FileNotFoundError:
                continue
            if s.get("status") != "completed":
                continue
            for k, t in enumerate(times_us):
                vals[k].append(alpha_at(f"{d}/series.csv", t))
            vals[-2].append(s["alpha_final"])
            vals[-1].append(s["alpha_mean_last10"])
            wall.append(s["wall_time_s"])
        if not wall:
            continue
        c, mf = (cut[:-4], "box") if cut.endswith("+box") else (cut, "none")
        print(f"| {field} | {c} | {mf} | " + " | ".join(cell(v) for v in vals) +
              f" | {len(wall)} | {statistics.mean(wall):.0f} |")
PY
