#!/usr/bin/env python3
"""The magnetisation-model table of docs/RESULTS.md (part 3) from the points of a sweep folder:
mean +- sample standard deviation over the seeds of each (model, field), from each point's
spec.json and summary.json (points still running or not run are left out and counted).

    python3 scripts/studies/part3/magnetization_table.py runs/p3/magnetization-field
"""
import sys

from sweep_table import print_table

KEYS = ["alpha_final", "alpha_mean_last10", "alpha_moment_final", "magnetization_final"]


def model_name(p):
    m = p["magnetization"]
    sw = p.get("anisotropy_field_T")
    return m if sw is None else f"{m} + SW ({sw:g} T)"


def group(p):
    return (model_name(p["particles"]), p["alignment"]["field_T"])


if __name__ == "__main__":
    print_table(sys.argv[1], group, ["model", "field_T"], KEYS)
