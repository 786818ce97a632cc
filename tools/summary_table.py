"""The README's table of a campaign's summary.json: per controller, failure rate, median and p95 of the main metrics.

Run: .venv/bin/python tools/summary_table.py runs/campaigns/robustness
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

COLUMNS = (("rmse_q", "RMSE(q)"), ("peak_q", "Peak(q)"))


def main(argv: list[str]) -> int:
    """Print the markdown table of DIR/summary.json."""
    if len(argv) != 1:
        print("usage: summary_table.py SWEEP_DIR", file=sys.stderr)
        return 2
    summary = json.loads((Path(argv[0]) / "summary.json").read_text())
    head = ["controller", "runs", "failed"] + [f"{label} {q}" for _, label in COLUMNS for q in ("median", "p95")]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for name, s in summary["controllers"].items():
        cells = [f"`{name}`", str(s["runs"]), f"{100 * s['failure_rate']:.1f} %"]
        for key, _ in COLUMNS:
            m = s["metrics"][key]
            cells += [f"{m['median']:.2g}", f"{m['p95']:.2g}"]
        print("| " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
