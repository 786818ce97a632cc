"""From a bag to its metrics and run record, for ``ftc_arm metrics`` and ``ftc_arm run``.

No rclpy, no matplotlib.

Which controller ran is not in the bag, so it comes from the caller or from ``run.json``,
which ``ftc_arm run`` writes beside the bag. The fault time comes from the bag's
/fault_injector/schedule when it has one (that is what the plant applied), otherwise from the
scenario. A bag folder without a usable metadata.yaml (a recorder killed with SIGKILL) is
first recovered into ``<bag>.recovered``; the original is never changed.

A report from a bag also says how much of the run its data covers (:func:`coverage`): a bag
cut short (a killed run, recovered) or with missing steps still gives metrics, but of that
part only, and ``complete`` is false.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core import FtcArmError, MetricsError, Scenario, law_names, load_scenario
from ..core.lawplugin import LAW_NAME
from ..core.types import IntArray
from .bag import BagData, read_bag
from .errors import BagError
from .recover import Recovery, needs_recovery, recover_bag
from .report import bag_report
from .runs import RunSeries, series_from_bag

RUN_INFO = "run.json"
"""Written by ``ftc_arm run`` beside ``bag/``: controller, layout, configuration file."""


@dataclass(frozen=True)
class BagAnalysis:
    """The metrics (the keys of docs/analysis.md) and the run record of one bag."""

    bag: Path
    read_from: Path
    controller: str
    fault_time: float
    report: dict[str, Any]
    run: RunSeries
    recovery: Recovery | None
    warnings: tuple[str, ...] = ()
    """Doubts the caller should show (e.g. weak evidence against the controller given)."""


GAP_STEPS = 1.5
"""Consecutive control steps further apart than this many plant steps dt: a step is missing."""

MIN_FAULTED_STEPS = 50
"""Steps with the true alpha away from a constant alpha_hat that rule out an ftc run (see
:func:`check_controller`)."""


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
    """The fault time of the first timeline in the bag with a fault (t_f >= 0), else ``default``."""
    for timeline in data.schedules.timelines:
        if timeline.fault_time_ns >= 0:
            return timeline.fault_time
    return default


def scenario_of_run(bag: Path) -> tuple[Scenario | None, str | None]:
    """The scenario of the config that ``run.json`` beside the bag names (what the run loaded).

    Returns (scenario, None), (None, why it cannot be loaded) or (None, None) without one.
    """
    info = bag.parent / RUN_INFO
    try:
        config = json.loads(info.read_text()).get("config") if info.is_file() else None
    except (OSError, ValueError, AttributeError):
        config = None
    if not isinstance(config, str):
        return None, None
    try:
        return load_scenario(config), None
    except FtcArmError as exc:
        return None, f"{info} names the config {config}, which does not load ({exc})"


def coverage(steps_ns: IntArray, duration: float | None, dt: float | None) -> dict[str, Any]:
    """The report keys that say how much of the run the control steps cover.

    ``span_s``: [first, last] step time in s. ``gaps``: [before, after] step times around each
    stretch of missing steps (consecutive steps more than :data:`GAP_STEPS` dt apart; every
    step has its /joint_states sample, so a gap there is one here too). ``duration_s``: the
    scenario duration checked against (None: unknown, the end is not checked). ``complete``:
    no gap, the first step within one dt of 0 and the last within one dt of the duration.
    Without ``dt`` the median step interval stands in for it.
    """
    t = np.asarray(steps_ns, dtype=np.int64)
    diffs = np.diff(t)
    step_s = dt if dt is not None else (float(np.median(diffs)) * 1e-9 if diffs.size else 0.0)
    first, last = float(t[0]) * 1e-9, float(t[-1]) * 1e-9
    gaps = [[float(t[i]) * 1e-9, float(t[i + 1]) * 1e-9]
            for i in np.flatnonzero(diffs > GAP_STEPS * step_s * 1e9).tolist()]
    slack = step_s + 1e-9
    complete = not gaps and first <= slack and (duration is None or last >= duration - slack)
    return {"span_s": [first, last], "duration_s": duration, "gaps": gaps, "complete": bool(complete)}


def check_controller(data: BagData, run: RunSeries, name: str) -> str | None:
    """Refuse a controller name the bag's own alpha_hat rules out; a warning when it only doubts it.

    What each law publishes as alpha_hat (core/laws.py): ctc the
    constant [1, 1]; pid_fc and ftsmc_fc [1, 1] and then the known alpha_f (no estimate);
    mrac_pid 1/theta, adapted; ftc its estimate, which moves by eq. (14),
    d(alpha_hat^2)/dt = 2 gamma s tau_des with gamma > 0, whenever there is a tracking error
    (and is only held at the bound 1 while s tau_des > 0). Hence:

    - ctc with any alpha_hat value other than 1: impossible, refused.
    - ftc with alpha_hat the same at every step while the true alpha differed from it on at
      least :data:`MIN_FAULTED_STEPS` steps: a fault acted and the estimate never answered,
      refused (in the paper scenario the estimate moves at the first faulted step).
    - ftc with a constant alpha_hat and no such fault: weak (an exact tracker might hold it),
      a warning. Other names are not checked.

    Only used when the name comes from the caller and no ``run.json`` records it.
    """
    values = data.alpha_hat.values
    if name == "ctc":
        off = np.flatnonzero(np.any(values != 1.0, axis=1))
        if off.size:
            raise BagError(f"{data.path}: --controller ctc, but alpha_hat is {values[off[0]].tolist()} in message "
                           f"{int(off[0])}, and ctc publishes a constant [1, 1]; give the controller that recorded it")
        return None
    if name != "ftc" or values.shape[0] < 2 or not np.all(values == values[0]):
        return None
    const = values[0].tolist()
    assert run.alpha_true is not None  # series_from_bag always replays the true alpha
    faulted = int(np.count_nonzero(np.any(run.alpha_true != values[0], axis=1)))
    if faulted >= MIN_FAULTED_STEPS:
        raise BagError(f"{data.path}: --controller ftc, but alpha_hat stays {const} at all {values.shape[0]} "
                       f"messages while the true alpha differed from it on {faulted} steps: an ftc estimate "
                       "would have moved; this is a law without an estimate (ctc?); give the controller that "
                       "recorded it")
    return (f"{data.path}: alpha_hat stays {const} at all {values.shape[0]} messages; an ftc estimate usually "
            "moves with the tracking error, so this may not be an ftc run (ctc publishes a constant [1, 1]); "
            "check --controller")


def analyse_bag(bag: Path, controller: str | None, default_fault_time: float,
                namespace: str | None = None, *, scenario: Scenario | None = None,
                on_recovery: Callable[[Recovery], None] | None = None) -> BagAnalysis:
    """Recover if needed, read, align and compute the metrics of one bag.

    ``namespace``: the arm whose topics to read (None: the one arm the bag holds).
    ``scenario``: what the data must cover (duration, dt; see :func:`coverage`); None: the
    config named in ``run.json`` beside the bag, else the end is not checked.
    ``on_recovery`` is called as soon as the bag was recovered, before anything can fail on
    the recovered data, so the caller can say what was salvaged even if the analysis fails.
    A ``controller`` given while ``run.json`` records another is refused; given without a
    ``run.json``, it is checked against the bag (:func:`check_controller`).

    Raises :class:`BagError` naming the bag: not a bag, a needed topic missing, a controller
    that cannot be told or contradicts the record, too little data for the metrics.
    """
    bag = Path(bag)
    if not bag.exists():
        raise BagError(f"{bag}: no such bag (expected a rosbag2 folder or a .mcap / .db3 file)")
    recorded = controller_of(bag)
    if controller is not None and recorded is not None and controller != recorded:
        raise BagError(f"{bag}: --controller {controller}, but {bag.parent / RUN_INFO} says the run used "
                       f"{recorded}; drop --controller or give {recorded}")
    name = controller or recorded
    if name is None:
        raise BagError(f"{bag}: cannot tell which controller recorded it (no {RUN_INFO} beside it); "
                       f"pass --controller with one of {', '.join(law_names())} per bag")
    if not LAW_NAME.match(name):
        raise BagError(f"{bag}: controller {name!r} is not a law name; expected one of {', '.join(law_names())}")
    warnings: list[str] = []
    if scenario is None:
        scenario, problem = scenario_of_run(bag)
        if problem is not None:
            warnings.append(f"{problem}; the end of the data is not checked")
    recovery = None
    read_from = bag
    if bag.is_dir() and needs_recovery(bag) is not None:
        recovery = recover_bag(bag)
        read_from = recovery.recovered
        if on_recovery is not None:
            on_recovery(recovery)
    data = read_bag(read_from, namespace=namespace)
    fault_time = fault_time_of(data, default_fault_time)
    run = series_from_bag(data, name, fault_time)
    if recorded is None:
        doubt = check_controller(data, run, name)
        if doubt is not None:
            warnings.append(doubt)
    covered = coverage(data.reference.t_ns, scenario.duration if scenario else None,
                       scenario.plant.dt if scenario else None)
    try:
        rep = bag_report(data, name, fault_time)
    except MetricsError as exc:
        raise BagError(f"{bag}: {exc}; the data covers {covered['span_s'][0]:.3f}-{covered['span_s'][1]:.3f} s "
                       f"with the fault at {fault_time:g} s") from None
    rep.update(covered)
    return BagAnalysis(bag, read_from, name, fault_time, rep, run, recovery, tuple(warnings))


def recovery_line(rec: Recovery) -> str:
    """One line for the user about a recovered bag."""
    how = "reused the recovered copy" if rec.reused else "recovered"
    topics = ", ".join(f"{t} {n}" for t, n in rec.per_topic.items())
    return (f"{rec.source}: metadata {rec.metadata} ({rec.reason}); {how} {rec.messages} messages "
            f"into {rec.recovered}: {topics}")
