"""A markdown table of a sweep folder's points: the summary figures, mean +- sample standard
deviation over the seeds of each group, from each point's spec.json and summary.json (points
not completed are left out). Used by the part 3 table scripts."""
import json
import statistics
from collections import defaultdict
from pathlib import Path


def print_table(folder, group_of, group_names, keys):
    """group_of(spec) -> the group's cells (named by group_names; numbers sort as numbers and
    print as %g); keys: the summary figures."""
    rows = defaultdict(lambda: defaultdict(list))
    for point in sorted(Path(folder).glob("point-*")):
        summary, spec = point / "summary.json", point / "spec.json"
        if not summary.exists() or not spec.exists():
            continue
        s, p = json.loads(summary.read_text()), json.loads(spec.read_text())
        if s.get("status") != "completed":
            continue
        group = group_of(p)
        for k in keys:
            rows[group][k].append(s[k])

    def cell(v):
        sd = statistics.stdev(v) if len(v) > 1 else 0.0
        return f"{statistics.mean(v):.3f} ± {sd:.3f}"

    print("| " + " | ".join(list(group_names) + list(keys)) + " | seeds |")
    print("|---" * (len(group_names) + len(keys) + 1) + "|")
    for group, vals in sorted(rows.items()):
        cells = [f"{g:g}" if isinstance(g, float) else str(g) for g in group]
        print("| " + " | ".join(cells + [cell(vals[k]) for k in keys]) + f" | {len(vals[keys[0]])} |")
