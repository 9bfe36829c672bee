#!/usr/bin/env bash
# Stage 1 protocols side by side (docs/RESULTS.md, "The packing protocol"): the paper bed
# (paper-1.4T) packed by packing.protocol "paper" and "fast" with seeds 1, 2 and 3, each bed
# then aligned at 0.1, 0.5 and 1.4 T (3 µs, the same seed); then the table of the beds'
# figures, stage 1's steps and wall time, and α_final. A rerun keeps finished runs.
#   bash scripts/packing-protocol-study.sh [OUT_DIR] [JOBS] [EXTRA --set ARGS for "fast"...]
#   (default runs/protocol, 2 at a time; SEEDS="1 2 3 4 5 6" for more seeds)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${MAGALIGN:-build/server/magalign}
out=${1:-runs/protocol}
jobs=${2:-2}
shift $(( $# < 2 ? $# : 2 ))
export FAST_SETS="$*"
seeds=${SEEDS:-1 2 3}
mkdir -p "$out"
done_run() { [ -f "$1/summary.json" ] && grep -q '"status": "completed"' "$1/summary.json"; }
export -f done_run

# Stage 1: one bed per protocol and seed, on one thread each (two beds at a time).
for protocol in paper fast; do for seed in $seeds; do echo "$protocol $seed"; done; done |
  xargs -P "$jobs" -L 1 bash -c '
    dir="$0/$2-s$3/bed"
    done_run "$dir" && exit 0
    sets=""; [ "$2" = fast ] && sets="$FAST_SETS"
    "$1" run --preset paper-1.4T --set packing.protocol="$2" $sets --set seed="$3" --set alignment.duration_us=0.01 \
      --set numerics.threads=1 --out "$dir" --quiet' "$out" "$bin"
# Stage 2 from each bed.
for protocol in paper fast; do for seed in $seeds; do for field in 0.1 0.5 1.4; do
  echo "$protocol $seed $field"
done; done; done | xargs -P "$jobs" -L 1 bash -c '
  dir="$0/$2-s$3/B$4"
  done_run "$dir" && exit 0
  "$1" run --preset paper-1.4T --set alignment.field_T="$4" --set seed="$3" --set numerics.threads=1 \
    --packing "$0/$2-s$3/bed/packing.bin" --out "$dir" --quiet' "$out" "$bin"

python3 - "$out" $seeds <<'PY'
import json, statistics, sys
out, seeds = sys.argv[1], [int(s) for s in sys.argv[2:]]
fields = ["0.1", "0.5", "1.4"]
cols = ["stage 1 steps", "simulated (ms)", "wall (s)", "packing fraction", "bulk", "coordination",
        "coordination (gap 0.01 d)"] + [f"α_final {b} T" for b in fields]
print("| protocol | seed | " + " | ".join(cols) + " |")
print("|---|---|" + "---|" * len(cols))
rows = {}
for protocol in ["paper", "fast"]:
    for seed in seeds:
        bed = json.load(open(f"{out}/{protocol}-s{seed}/bed/summary.json"))
        vals = [bed["steps_packing"], bed["packing_time_s"] * 1e3, bed["time_packing"]["total_s"],
                bed["packing_fraction_bed"], bed["packing_fraction_bulk"], bed["coordination_packed"],
                bed["coordination_packed_gap"]]
        vals += [json.load(open(f"{out}/{protocol}-s{seed}/B{b}/summary.json"))["alpha_final"] for b in fields]
        rows.setdefault(protocol, []).append(vals)
        fmt = ["%d", "%.3f", "%.1f", "%.4f", "%.4f", "%.2f", "%.2f", "%.4f", "%.5f", "%.5f"]
        print(f"| {protocol} | {seed} | " + " | ".join(f % v for f, v in zip(fmt, vals)) + " |")
print()
print("| protocol | " + " | ".join(cols) + " |")
print("|---|" + "---|" * len(cols))
for protocol, vals in rows.items():
    cells = []
    for c in zip(*vals):
        m, sd = statistics.mean(c), statistics.stdev(c)
        cells.append(f"{m:.4g} ± {sd:.2g}")
    print(f"| {protocol} (mean ± sd) | " + " | ".join(cells) + " |")
PY
