#!/usr/bin/env python3
"""The magnetisation-model table of docs/RESULTS.md (part 3) from the points of a sweep folder:
mean +- sample standard deviation over the seeds of each (model, field), from each point's
spec.json and summary.json (points still running or not run are left out and counted).

    python3 scripts/studies/part3/magnetization_table.py runs/p3/magnetization-field
"""
import json
import statistics
import sys
from collections import defaultdict
from pathlib import Path

KEYS = ["alpha_final", "alpha_mean_last10", "alpha_moment_final", "magnetization_final"]


def model_name(p):
    m = p["magnetization"]
    sw = p.get("anisotropy_field_T")
    return m if sw is None else f"{m} + SW ({sw:g} T)"


def main(folder):
    rows = defaultdict(lambda: defaultdict(list))
    for point in sorted(Path(folder).glob("point-*")):
        summary, spec = point / "summary.json", point / "spec.json"
        if not summary.exists() or not spec.exists():
            continue
        s, p = json.loads(summary.read_text()), json.loads(spec.read_text())
        if s.get("status") != "completed":
            continue
        key = (model_name(p["particles"]), p["alignment"]["field_T"])
        for k in KEYS:
            rows[key][k].append(s[k])

    def cell(v):
        sd = statistics.stdev(v) if len(v) > 1 else 0.0
        return f"{statistics.mean(v):.3f} ± {sd:.3f}"

    print("| model | field_T | " + " | ".join(KEYS) + " | seeds |")
    print("|---" * (len(KEYS) + 3) + "|")
    for (model, field), vals in sorted(rows.items()):
        print(f"| {model} | {field:g} | " + " | ".join(cell(vals[k]) for k in KEYS) + f" | {len(vals[KEYS[0]])} |")


if __name__ == "__main__":
    main(sys.argv[1])
