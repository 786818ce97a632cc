"""The detection table of a sweep: per fault profile and controller, false alarms, misses and delays.

Run: .venv/bin/python tools/detection_table.py runs/detection   (a folder ``ftc_arm sweep`` wrote;
config/campaigns/detection.yaml and false_alarms.yaml are the shipped campaigns). Rows come from
results.csv. An actuator is faulted in a run when its onset is within the run; it is missed when
it is faulted and never declared; a false alarm is a run with a declaration before an onset or
on a healthy actuator. Delays are the median, p95 and worst over the declared faults, in ms.
One column per actuator of the campaign's arm (its results.csv's ``fault_onset_s_<j>``). Runs
without detection results (a URDF arm's: the fault detector is the paper arm's) are left out,
and a sweep with none is refused.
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


def actuators(columns: list[str]) -> int:
    """The arm's actuator count of a results.csv header: its ``fault_onset_s_1`` .. ``fault_onset_s_<n>``."""
    n = 0
    while f"fault_onset_s_{n + 1}" in columns:
        n += 1
    return n


def rows(folder: Path) -> tuple[int, list[dict[str, str]]]:
    """The actuator count and the finished runs with detection results of a sweep.

    A run that stopped has no detection; nor has a run without a fault detector (``false_alarm`` blank).
    """
    with (folder / "results.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        n = actuators(list(reader.fieldnames or []))
        done = [r for r in reader if r["diverged"] == "false" and not r["reason"]]
    judged = [r for r in done if r["false_alarm"]]
    if done and not judged:
        raise SystemExit(f"detection_table.py: {folder}/results.csv has no detection results (its runs' "
                         "detection columns are blank: written by an engine without the fault detector)")
    return n, judged


def _delays(values: list[float]) -> str:
    if not values:
        return "-"
    ms = np.array(values) * 1e3
    return f"{np.median(ms):.0f} / {np.percentile(ms, 95):.0f} / {ms.max():.0f}"


def table(folder: Path) -> str:
    """The markdown table, one row per (profile, controller)."""
    groups: dict[tuple[str, str], list[dict[str, str]]] = defaultdict(list)
    n, judged = rows(folder)
    for r in judged:
        groups[(r.get(PROFILE, "step"), r["controller"])].append(r)
    delay_heads = [f"delay act. {i + 1}, ms" + (" (median / p95 / worst)" if i == 0 else "") for i in range(n)]
    head = ["profile", "controller", "runs", "false alarms",
            "missed (act. " + " / ".join(str(i + 1) for i in range(n)) + ")", *delay_heads]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (profile, controller), rs in groups.items():
        alarms = sum(r["false_alarm"] == "true" for r in rs)
        missed, faulted = [0] * n, [0] * n
        delays: list[list[float]] = [[] for _ in range(n)]
        for r in rs:
            for i in range(n):
                onset, delay = _number(r[f"fault_onset_s_{i + 1}"]), _number(r[f"detection_delay_s_{i + 1}"])
                if onset is None:
                    continue
                faulted[i] += 1
                if delay is not None:
                    delays[i].append(delay)
                elif _number(r[f"detected_at_s_{i + 1}"]) is None:
                    missed[i] += 1
        miss = " / ".join(f"{m} of {n}" if n else "-" for m, n in zip(missed, faulted, strict=True))
        cells = [profile, f"`{controller}`", str(len(rs)), str(alarms), miss, *(_delays(d) for d in delays)]
        lines.append("| " + " | ".join(cells) + " |")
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
