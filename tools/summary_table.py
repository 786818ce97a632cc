"""The README's table of a campaign: per controller, failure rate, median and p95 of the main metrics.

Run: .venv/bin/python tools/summary_table.py runs/robustness                 (from summary.json)
     .venv/bin/python tools/summary_table.py runs/robustness --by fault_injector.profile
The second form groups the rows of results.csv by a varied parameter too (one table row per
value and controller); "failed" counts the runs that stopped (diverged or refused by the plant),
and the medians and p95 are over the runs that finished, as in summary.json.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

COLUMNS = (("rmse_q", "RMSE(q)"), ("peak_q", "Peak(q)"))


def from_summary(folder: Path) -> list[str]:
    """One row per controller from summary.json."""
    summary = json.loads((folder / "summary.json").read_text())
    out = []
    for name, s in summary["controllers"].items():
        cells = [f"`{name}`", str(s["runs"]), f"{100 * s['failure_rate']:.1f} %"]
        for key, _ in COLUMNS:
            m = s["metrics"][key]
            cells += [f"{m['median']:.2g}", f"{m['p95']:.2g}"]
        out.append("| " + " | ".join(cells) + " |")
    return out


def from_rows(folder: Path, by: str) -> list[str]:
    """One row per (value of ``by``, controller) from results.csv."""
    groups: dict[tuple[str, str], list[dict[str, str]]] = defaultdict(list)
    with (folder / "results.csv").open(newline="") as f:
        for r in csv.DictReader(f):
            if by not in r:
                raise SystemExit(f"summary_table.py: {folder}/results.csv has no column {by!r}")
            groups[(r[by], r["controller"])].append(r)
    out = []
    for (value, name), rs in sorted(groups.items()):
        done = [r for r in rs if r["diverged"] == "false" and r["rmse_q"]]
        cells = [value, f"`{name}`", str(len(rs)), f"{100 * (1 - len(done) / len(rs)):.1f} %"]
        for key, _ in COLUMNS:
            v = np.array([float(r[key]) for r in done])
            cells += [f"{np.median(v):.2g}", f"{np.percentile(v, 95):.2g}"] if v.size else ["-", "-"]
        out.append("| " + " | ".join(cells) + " |")
    return out


def main(argv: list[str]) -> int:
    """Print the markdown table of a sweep folder."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--by", metavar="PARAMETER", help="also group by this varied parameter (a results.csv column)")
    args = parser.parse_args(argv)
    head = ["controller", "runs", "failed"] + [f"{label} {q}" for _, label in COLUMNS for q in ("median", "p95")]
    if args.by:
        head = [args.by.rsplit(".", 1)[-1], *head]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for line in (from_rows(args.folder, args.by) if args.by else from_summary(args.folder)):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
