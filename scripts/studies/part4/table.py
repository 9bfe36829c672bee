#!/usr/bin/env python3
"""A Markdown table of a `magalign sweep` folder, one row per point with the seed left out:
mean +- sample standard deviation over the seeds of alpha_final, the packed bed's bulk
packing fraction and coordination, the coordination at the end of stage 2, and alpha of the three size classes (smallest first)
where the bed has them.

    scripts/studies/part4/table.py runs/p4/sizes-quick particles.size_distribution.kind alignment.field_T
"""
import json
import pathlib
import statistics
import sys


def get(spec, dotted):
    for key in dotted.split("."):
        spec = spec[key]
    return spec


def cell(values):
    if not values:
        return "–"
    if len(values) == 1:
        return f"{values[0]:.3f}"
    return f"{statistics.mean(values):.3f} ± {statistics.stdev(values):.3f}"


def main():
    folder, keys = pathlib.Path(sys.argv[1]), sys.argv[2:]
    rows = {}
    for point in sorted(folder.glob("point-*")):
        summary_file = point / "summary.json"
        if not summary_file.exists():
            continue
        spec = json.loads((point / "spec.json").read_text())
        s = json.loads(summary_file.read_text())
        if s.get("status") != "completed":
            continue
        row = rows.setdefault(tuple(str(get(spec, k)) for k in keys), {"alpha": [], "phi": [], "z": [], "z2": [], "classes": []})
        row["alpha"].append(s["alpha_final"])
        row["phi"].append(s["packing_fraction_bulk"])
        row["z"].append(s["coordination_packed"])
        row["z2"].append(s["coordination_final"])
        if s.get("alpha_by_size_class"):
            row["classes"].append(s["alpha_by_size_class"])
    print("| " + " | ".join(keys) + " | alpha_final | packing_fraction_bulk | coordination_packed | coordination_final | "
          "alpha small / middle / large third | seeds |")
    print("|" + "---|" * (len(keys) + 6))
    for key, r in rows.items():
        classes = "–"
        if r["classes"]:
            classes = " / ".join(cell([c[k] for c in r["classes"]]) for k in range(3))
        print("| " + " | ".join(key) + f" | {cell(r['alpha'])} | {cell(r['phi'])} | {cell(r['z'])} | {cell(r['z2'])} | {classes} | "
              f"{len(r['alpha'])} |")


if __name__ == "__main__":
    main()
