#!/usr/bin/env python3
"""The cutoff table of docs/RESULTS.md (part 3) from the points of a sweep folder: alpha_final
and alpha_mean_last10 by field, cutoff and mean field, mean +- sample standard deviation over
the seeds.

    python3 scripts/studies/part3/cutoff_table.py runs/p3/cutoff-quick-meanfield
"""
import sys

from sweep_table import print_table


def group(p):
    a = p["alignment"]
    return (a["field_T"], str(a["dipole_cutoff_d"]), a.get("mean_field", "none"))


if __name__ == "__main__":
    print_table(sys.argv[1], group, ["field_T", "dipole_cutoff_d", "mean_field"], ["alpha_final", "alpha_mean_last10"])
