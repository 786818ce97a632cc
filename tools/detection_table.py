"""The detection table of a sweep: per fault profile and controller, false alarms, misses and delays.

Run: .venv/bin/python tools/detection_table.py runs/detection   (a folder ``ftc_arm sweep`` wrote;
config/campaigns/detection.yaml and false_alarms.yaml are the shipped campaigns). Rows come from
results.csv. An actuator is faulted in a run when its onset is within the run; it is missed when
it is faulted and never declared; a false alarm is a run with a declaration before an onset or
on a healthy actuator. Delays are the median, p95 and worst over the declared faults, in ms.
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

PROFILE = "fault_injector.profile"


def _number(text: str) -> float | None:
    return float(text) if text not in ("", "None", "null") else None


def rows(folder: Path) -> list[dict[str, str]]:
    """The finished runs of a sweep (a run that stopped has no detection)."""
    with (folder / "results.csv").open(newline="") as f:
        return [r for r in csv.DictReader(f) if r["diverged"] == "false" and not r["reason"]]


def _delays(values: list[float]) -> str:
    if not values:
        return "-"
    ms = np.array(values) * 1e3
    return f"{np.median(ms):.0f} / {np.percentile(ms, 95):.0f} / {ms.max():.0f}"


def table(folder: Path) -> str:
    """The markdown table, one row per (profile, controller)."""
    groups: dict[tuple[str, str], list[dict[str, str]]] = defaultdict(list)
    for r in rows(folder):
        groups[(r.get(PROFILE, "step"), r["controller"])].append(r)
    lines = ["| profile | controller | runs | false alarms | missed (act. 1 / 2) "
             "| delay act. 1, ms (median / p95 / worst) | delay act. 2, ms |", "|---|---|---|---|---|---|---|"]
    for (profile, controller), rs in groups.items():
        alarms = sum(r["false_alarm"] == "true" for r in rs)
        missed, faulted = [0, 0], [0, 0]
        delays: list[list[float]] = [[], []]
        for r in rs:
            for i in range(2):
                onset, delay = _number(r[f"fault_onset_s_{i + 1}"]), _number(r[f"detection_delay_s_{i + 1}"])
                if onset is None:
                    continue
                faulted[i] += 1
                if delay is not None:
                    delays[i].append(delay)
                elif _number(r[f"detected_at_s_{i + 1}"]) is None:
                    missed[i] += 1
        miss = " / ".join(f"{m} of {n}" if n else "-" for m, n in zip(missed, faulted, strict=True))
        lines.append(f"| {profile} | `{controller}` | {len(rs)} | {alarms} | {miss} | {_delays(delays[0])} "
                     f"| {_delays(delays[1])} |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Print the table of the sweep folder ``argv[0]``."""
    if len(argv) != 1:
        print("usage: detection_table.py SWEEP_DIR", file=sys.stderr)
        return 2
    print(table(Path(argv[0])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
