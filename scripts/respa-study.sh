#!/usr/bin/env bash
# How many steps the dipole forces may skip (numerics.dipole_every, r-RESPA) and what the
# stage 1 protocol of the defaults packs (docs/RESULTS.md, "Multiple time stepping" and
# "The packing protocol"): the paper bed at 0.1, 0.5 and 1.4 T, seeds 1, 2 and 3, the
# dipoles every 1, 10, 20 and 50 steps, all points of a seed from one packing; then the
# tables. A rerun keeps finished points.
#   bash scripts/respa-study.sh [OUT_DIR] [JOBS]     (default runs/respa, 2 at a time)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/respa}
jobs=${2:-2}
build/server/magalign sweep scripts/studies/respa.json --out "$out" --jobs "$jobs" --quiet
python3 - "$out" <<'PY'
import csv, json, statistics, sys
out = sys.argv[1]
sweep = json.load(open(f"{out}/sweep.json"))
times_ns = [20, 50, 100, 200, 400, 1000]
rows = {}  # (field, k) -> list over seeds of [alpha at times..., alpha_final]
beds = {}  # seed -> packing figures
for i, p in enumerate(sweep["points"]):
    v = p["values"]
    field, k, seed = v["alignment.field_T"], v["numerics.dipole_every"], v["seed"]
    d = f"{out}/point-{i:03d}"
    series = list(csv.DictReader(open(f"{d}/series.csv")))
    summary = json.load(open(f"{d}/summary.json"))
    def alpha_at(t_ns):
        return min(series, key=lambda r: abs(float(r["t_s"]) - t_ns * 1e-9))["alpha"]
    rows.setdefault((field, k), []).append([float(alpha_at(t)) for t in times_ns] + [summary["alpha_final"]])
    beds.setdefault(seed, summary)
print("| B (T) | k | " + " | ".join(f"α({t} ns)" for t in times_ns) + " | α_final | largest |Δ| to k = 1 |")
print("|---|---|" + "---|" * (len(times_ns) + 2))
for (field, k), vals in sorted(rows.items()):
    mean = [statistics.mean(c) for c in zip(*vals)]
    ref = [statistics.mean(c) for c in zip(*rows[(field, 1)])]
    dev = max(abs(a - b) for a, b in zip(mean, ref))
    print(f"| {field} | {k} | " + " | ".join(f"{m:.4f}" for m in mean) + f" | {dev:.4f} |")
print()
print("| seed | packing fraction (bed) | coordination | bed height (d) | stage 1 steps | stage 1 simulated (us) |")
print("|---|---|---|---|---|---|")
for seed, s in sorted(beds.items()):
    print(f"| {seed} | {s['packing_fraction_bed']:.3f} | {s['coordination_packed']:.2f} | {s['bed_height_d']:.2f} | "
          f"{s['steps_packing']} | {s['packing_time_s'] * 1e6:.1f} |")
print()
print("| B (T) | k | α_final mean ± sd over seeds |")
print("|---|---|---|")
for (field, k), vals in sorted(rows.items()):
    finals = [v[-1] for v in vals]
    print(f"| {field} | {k} | {statistics.mean(finals):.5f} ± {statistics.stdev(finals):.1g} |")
PY
