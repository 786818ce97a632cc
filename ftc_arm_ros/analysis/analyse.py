"""From a bag to its metrics and run record, for ``ftc_arm metrics`` and ``ftc_arm run``.

No rclpy, no matplotlib.

Which controller ran is not in the bag, so it comes from the caller or from ``run.json``,
which ``ftc_arm run`` writes beside the bag. The fault time comes from the bag's
/fault_injector/schedule when it has one (that is what the plant applied), otherwise from the
scenario. A bag folder without a usable metadata.yaml (a recorder killed with SIGKILL) is
first recovered into ``<bag>.recovered``; the original is never changed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.errors import BagError
from ..core.params import CONTROLLER_NAMES
from .bag import BagData, read_bag
from .recover import Recovery, needs_recovery, recover_bag
from .report import bag_report
from .runs import RunSeries, series_from_bag

RUN_INFO = "run.json"
"""Written by ``ftc_arm run`` beside ``bag/``: controller, layout, configuration file."""


@dataclass(frozen=True)
class BagAnalysis:
    """The metrics (DESIGN.md section 6 keys) and the run record of one bag."""

    bag: Path
    read_from: Path
    controller: str
    fault_time: float
    report: dict[str, Any]
    run: RunSeries
    recovery: Recovery | None


def controller_of(bag: Path) -> str | None:
    """The controller recorded in ``run.json`` beside the bag, if there is one."""
    info = bag.parent / RUN_INFO
    if not info.is_file():
        return None
    try:
        name = json.loads(info.read_text()).get("controller")
    except (OSError, ValueError, AttributeError):
        return None
    return name if isinstance(name, str) else None


def fault_time_of(data: BagData, default: float) -> float:
    """The first scheduled fault time in the bag (t_f >= 0), else ``default``."""
    for row in data.schedule.values:
        if row.size and row[0] >= 0:
            return float(row[0])
    return default


def analyse_bag(bag: Path, controller: str | None, default_fault_time: float,
                namespace: str | None = None) -> BagAnalysis:
    """Recover if needed, read, align and compute the metrics of one bag.

    ``namespace``: the arm whose topics to read (None: the one arm the bag holds).

    Raises :class:`BagError` naming the bag: not a bag, a needed topic missing, a controller
    that cannot be told.
    """
    bag = Path(bag)
    if not bag.exists():
        raise BagError(f"{bag}: no such bag (expected a rosbag2 folder or a .mcap / .db3 file)")
    name = controller or controller_of(bag)
    if name is None:
        raise BagError(f"{bag}: cannot tell which controller recorded it (no {RUN_INFO} beside it); "
                       f"pass --controller with one of {', '.join(CONTROLLER_NAMES)} per bag")
    if name not in CONTROLLER_NAMES:
        raise BagError(f"{bag}: unknown controller {name!r}; expected one of {', '.join(CONTROLLER_NAMES)}")
    recovery = None
    read_from = bag
    if bag.is_dir() and needs_recovery(bag) is not None:
        recovery = recover_bag(bag)
        read_from = recovery.recovered
    data = read_bag(read_from, namespace=namespace)
    fault_time = fault_time_of(data, default_fault_time)
    rep = bag_report(data, name, fault_time)
    rep["exec_time_s"] = None  # a recorded run has no single loop to time
    run = series_from_bag(data, name, fault_time)
    return BagAnalysis(bag, read_from, name, fault_time, rep, run, recovery)


def recovery_line(rec: Recovery) -> str:
    """One line for the user about a recovered bag."""
    how = "reused the recovered copy" if rec.reused else "recovered"
    topics = ", ".join(f"{t} {n}" for t, n in rec.per_topic.items())
    return (f"{rec.source}: metadata {rec.metadata} ({rec.reason}); {how} {rec.messages} messages "
            f"into {rec.recovered}: {topics}")
