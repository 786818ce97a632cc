"""Per grid cell of a sweep, one law's median RMSE(q) over another's: the smallest and largest ratio.

Run: .venv/bin/python tools/cell_ratio.py DIR [LAW] [BASELINE]   (default: ftc against ctc). A cell is
one combination of the grid's values; its median is over the cell's completed runs (a run that
stopped has no RMSE), and how many of the law's runs stopped there is printed beside it.
"""

from __future__ import annotations

import csv
import json
import statistics
import sys
from collections import defaultdict
from pathlib import Path


def main(argv: list[str]) -> int:
    """Print the cells with the smallest and the largest ratio, and where the law's runs stopped."""
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    folder = Path(argv[0])
    law = argv[1] if len(argv) > 1 else "ftc"
    baseline = argv[2] if len(argv) > 2 else "ctc"
    campaign = json.loads((folder / "campaign.json").read_text())
    grid = [path for path, _ in campaign["grid"]]
    done: dict[tuple[str, ...], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    stopped: dict[tuple[str, ...], int] = defaultdict(int)
    with (folder / "results.csv").open(newline="") as f:
        for row in csv.DictReader(f):
            cell = tuple(v for k, v in row.items() if any(k == p or k.startswith(p + "_") for p in grid))
            if row["rmse_q"]:
                done[cell][row["controller"]].append(float(row["rmse_q"]))
            elif row["controller"] == law:
                stopped[cell] += 1
    ratios = sorted((statistics.median(d[baseline]) / statistics.median(d[law]), c) for c, d in done.items()
                    if d[law] and d[baseline])
    print(f"{baseline} / {law}, median RMSE(q) per cell of {', '.join(grid)} (completed runs):")
    for label, (ratio, cell) in (("smallest", ratios[0]), ("largest", ratios[-1])):
        print(f"  {label} {ratio:.1f} at {cell}")
    for cell, count in sorted(stopped.items()):
        print(f"  {law} stopped in {count} runs at {cell}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
