"""results.csv (one row per run, appended and flushed per batch), its reading back, and summary.json.

Cells: floats as Python's ``repr`` (they read back to the same float), integers as written,
booleans ``true``/``false``, None (a settling time never reached, a diverged run's metrics) empty.
Per-joint lists have one column per joint of the campaign's arm (:attr:`Campaign.joints`):
``rmse_q_joint_1`` .. ``rmse_q_joint_<n>``; the paper's 2-joint arm gives ``_1``, ``_2``.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import json
import math
import os
import signal
import threading
from array import array
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..core.params import PAPER_JOINTS
from .campaign import RUN_ID, Campaign
from .errors import ResumeError, SweepError

RESULTS_CSV = "results.csv"
SUMMARY_JSON = "summary.json"
CAMPAIGN_JSON = "campaign.json"

SCALAR_METRICS = ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q")
JOINT_METRICS = ("rmse_q_joint", "rmse_qdot_joint", "peak_q_joint", "ss_mae_q_joint")
TIME_METRICS = ("exec_time_s",)
ESTIMATION_METRICS = ("alpha_settling_s", "alpha_mae", "alpha_rel_mae_pct")
DETECTION_METRICS = ("detection_delay_s", "false_alarm")
METRIC_KEYS = (*SCALAR_METRICS, *JOINT_METRICS, *TIME_METRICS, *ESTIMATION_METRICS, *DETECTION_METRICS)
"""The keys of ``core.simulation.result_report`` (but ``controller``, a column of its own), in its order,
then those of ``core.simulation.detection_report``."""
LIST_METRICS = frozenset((*JOINT_METRICS, *ESTIMATION_METRICS, "detection_delay_s"))
"""Per-joint lists: a column per joint, ``_1`` .. ``_<n>`` (:func:`key_columns`)."""
FLAG_METRICS = frozenset(("false_alarm",))
"""Booleans (``true``/``false``): read back as 1.0 / 0.0, summarised as a rate, not as statistics."""
DETECTION_TIMES = ("detected_at_s", "fault_onset_s")
"""Per joint, a :class:`~ftc_arm_ros.core.batch.BatchResult`'s detection and fault onset times (not
report keys): what tells a missed fault (an onset, no detection) from an early detection."""
DETECTED_FLAG = "false_alarm"
"""The detection key every run with detection results has: a completed run without it had no
fault detector (so far the detector is the paper arm's; a URDF arm's runs leave the detection
cells blank), and is neither a miss nor a missing value of the detection statistics."""


def joint_columns(key: str, joints: int) -> list[str]:
    """The columns of a per-joint list: ``key_1`` .. ``key_<joints>``."""
    return [f"{key}_{j + 1}" for j in range(joints)]


def key_columns(key: str, joints: int = PAPER_JOINTS) -> list[str]:
    """The columns of one metric key: one for a scalar, :func:`joint_columns` for a per-joint list."""
    return joint_columns(key, joints) if key in LIST_METRICS else [key]


def metric_columns(joints: int = PAPER_JOINTS) -> list[str]:
    """The metric columns of results.csv for an arm of ``joints`` (the paper arm's 2 by default)."""
    return [c for key in METRIC_KEYS for c in key_columns(key, joints)]


def detection_columns(joints: int = PAPER_JOINTS) -> list[str]:
    """The detection-time columns of results.csv, after the metrics: ``detected_at_s_1`` .. ``fault_onset_s_<n>``."""
    return [c for key in DETECTION_TIMES for c in joint_columns(key, joints)]


def summary_columns(joints: int = PAPER_JOINTS) -> list[str]:
    """The metric columns summary.json gives statistics of: every one but the flags."""
    return [c for c in metric_columns(joints) if c not in FLAG_METRICS]


def detection_metric_columns(joints: int = PAPER_JOINTS) -> frozenset[str]:
    """The metric columns a fault detector gives: their statistics are over the runs that had one."""
    return frozenset(c for key in DETECTION_METRICS for c in key_columns(key, joints))


TAIL_COLUMNS = ("diverged", "stopped_at_s", "reason")


def header(campaign: Campaign) -> list[str]:
    """results.csv's columns: run_id, controller, the varied parameters, the metrics, detection times, the outcome."""
    return ["run_id", "controller", *(c for v in campaign.varied for c in v.columns()),
            *metric_columns(campaign.joints), *detection_columns(campaign.joints), *TAIL_COLUMNS]


def cell(value: Any) -> str:
    """One value as a CSV cell (floats round-trip)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def value_cells(value: Any, width: int) -> list[str]:
    """A parameter's cells: one for a single value, ``width`` for a list (blank past its end)."""
    if width == 0:
        return [cell(value)]
    items = list(value) if isinstance(value, (list, tuple)) else []
    return [cell(items[i]) if i < len(items) else "" for i in range(width)]


def joint_cells(key: str, value: Any, joints: int) -> list[str]:
    """A per-joint list's cells (all blank for None); :class:`SweepError` if it has not one value per joint."""
    if value is None:
        return [""] * joints
    if not isinstance(value, (list, tuple)) or len(value) != joints:
        size = f"{len(value)} values" if isinstance(value, (list, tuple)) else f"{type(value).__name__} {value!r}"
        raise SweepError(f"the engine's {key} has {size}; the campaign's arm has {joints} joints (one value each)")
    return [cell(v) for v in value]


def metric_cells(report: Mapping[str, Any] | None, joints: int) -> list[str]:
    """The metric cells of a report (all blank without one); keys beyond METRIC_KEYS are not written.

    A key the report does not have is blank (a URDF arm's run has no detection keys).
    """
    out: list[str] = []
    for key in METRIC_KEYS:
        value = None if report is None else report.get(key)
        if key in LIST_METRICS:
            out.extend(joint_cells(key, value, joints))
        else:
            out.append(cell(value))
    return out


def detection_cells(detected_at_s: Sequence[float | None] | None, fault_onset_s: Sequence[float | None] | None,
                    joints: int) -> list[str]:
    """The cells of :func:`detection_columns` (blank where the engine gave none)."""
    return [*joint_cells("detected_at_s", detected_at_s, joints), *joint_cells("fault_onset_s", fault_onset_s, joints)]


def _number(text: str) -> float:
    """A metric cell as a float: blank is NaN, ``true``/``false`` are 1.0 / 0.0."""
    if not text:
        return math.nan
    if text in ("true", "false"):
        return 1.0 if text == "true" else 0.0
    return float(text)


_HANDLED = (signal.SIGTERM, signal.SIGHUP)
"""Signals held like Ctrl-C while they have a Python handler (``ftc_arm sweep`` makes them a KeyboardInterrupt)."""


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold a Ctrl-C (or a handled SIGTERM, SIGHUP) arriving inside the block until it ends (main thread only).

    Its handler raises, and a raise between write and flush would leave part of a batch.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[signal.Signals] = []
    held = [signal.SIGINT, *(s for s in _HANDLED if callable(signal.getsignal(s)))]
    previous = {s: signal.signal(s, lambda signum, frame: caught.append(signal.Signals(signum))) for s in held}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if caught:
            first = previous[caught[0]]
            if callable(first):
                first(caught[0], None)
            elif first != signal.SIG_IGN:
                raise KeyboardInterrupt


class ResultsFile:
    """results.csv of an output folder, open for appending; holds a lock so two sweeps cannot mix rows."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = path
        self.columns = list(columns)
        self.done: set[str] = set()
        self._file: IO[str] | None = None

    def open(self) -> ResultsFile:
        """Open (creating it with its header), lock, and read the ids already done.

        An unfinished last line (a write cut by a kill) is cut off; a header that differs is refused.
        """
        handle = self.path.open("a", newline="", encoding="utf-8")  # O_APPEND: every write lands at the end
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            raise ResumeError(f"{self.path}: another ftc_arm sweep is writing it (locked); wait for it to end, "
                              "or choose another --out") from None
        self._file = handle
        data = self.path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end < len(data):
            os.truncate(self.path, end)
        if end == 0:
            handle.write(",".join(self.columns) + "\n")
            handle.flush()
            return self
        reader = csv.reader(io.StringIO(data[:end].decode("utf-8")))
        if next(reader, None) != self.columns:
            self.close()
            raise ResumeError(f"{self.path}: its columns are not this campaign's; choose another --out")
        self.done = {row[0] for row in reader if row}
        return self

    def append(self, rows: Iterable[Sequence[str]]) -> int:
        """Write rows in one go and flush; returns how many."""
        assert self._file is not None, "open() first"
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        count = 0
        for row in rows:
            writer.writerow(row)
            self.done.add(row[0])
            count += 1
        with _sigint_deferred():  # a batch's rows are all in the file or none of them
            self._file.write(buf.getvalue())
            self._file.flush()
        return count

    def close(self) -> None:
        """Unlock and close."""
        if self._file is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._file.fileno(), fcntl.LOCK_UN)
            self._file.close()
            self._file = None


STATUS_COMPLETED, STATUS_DIVERGED, STATUS_REFUSED = 0, 1, 2


@dataclass
class ControllerColumns:
    """One controller's rows of results.csv, column by column (bounded: 8 bytes a number; a flag 1.0 / 0.0)."""

    points: array[int] = field(default_factory=lambda: array("q"))
    status: array[int] = field(default_factory=lambda: array("b"))
    metrics: dict[str, array[float]] = field(default_factory=dict)

    def values(self, column: str) -> np.ndarray[Any, np.dtype[np.float64]]:
        """A metric over the completed runs (NaN where the run has none, e.g. never settled)."""
        data = np.frombuffer(self.metrics[column], dtype=np.float64)
        keep = np.frombuffer(self.status, dtype=np.int8) == STATUS_COMPLETED
        return np.asarray(data[keep], dtype=np.float64)

    def judged(self) -> np.ndarray[Any, np.dtype[np.bool_]]:
        """Over the completed runs: those with detection results (see :data:`DETECTED_FLAG`)."""
        return np.asarray(~np.isnan(self.values(DETECTED_FLAG)), dtype=np.bool_)

    def detection_values(self, column: str) -> np.ndarray[Any, np.dtype[np.float64]]:
        """A column over the completed runs with detection results (a run without a detector is left out)."""
        return np.asarray(self.values(column)[self.judged()], dtype=np.float64)

    def statistic_values(self, column: str, joints: int) -> np.ndarray[Any, np.dtype[np.float64]]:
        """A metric's values as summary.json's statistics take them (``missing`` counts their NaNs).

        :meth:`detection_values` for a detector's metric (:func:`detection_metric_columns`), else :meth:`values`.
        """
        return self.detection_values(column) if column in detection_metric_columns(joints) else self.values(column)


def read_results(path: Path, joints: int) -> dict[str, ControllerColumns]:
    """results.csv of a campaign on an arm of ``joints`` back, per controller (in order of first appearance), streamed.

    A header without the campaign's columns is a :class:`ResumeError` naming the first missing one.
    """
    columns = [*metric_columns(joints), *detection_columns(joints)]
    out: dict[str, ControllerColumns] = {}
    with path.open(newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        head = next(reader, None) or []
        at = {name: i for i, name in enumerate(head)}
        lacking = [c for c in (*columns, "diverged", "reason") if c not in at]
        if lacking:
            raise ResumeError(f"{path}: no column {lacking[0]!r}; not the results.csv of a campaign on an arm of "
                              f"{joints} joints")
        index = [at[c] for c in columns]
        i_div, i_reason = at["diverged"], at["reason"]
        for row in _complete_rows(reader, len(head)):
            match = RUN_ID.fullmatch(row[0])
            if match is None:
                continue
            data = out.setdefault(row[1], ControllerColumns(metrics={c: array("d") for c in columns}))
            data.points.append(int(match[1]))
            if row[i_div] == "true":
                status = STATUS_DIVERGED
            elif row[i_reason]:
                status = STATUS_REFUSED
            else:
                status = STATUS_COMPLETED
            data.status.append(status)
            for c, i in zip(columns, index, strict=True):
                data.metrics[c].append(_number(row[i]))
    return out


def _complete_rows(reader: Iterator[list[str]], width: int) -> Iterator[list[str]]:
    for row in reader:
        if len(row) == width:
            yield row


def _stats(values: np.ndarray[Any, np.dtype[np.float64]]) -> dict[str, Any]:
    have = values[~np.isnan(values)]
    if have.size == 0:
        return {"median": None, "p95": None, "worst": None, "n": 0, "missing": int(values.size)}
    return {"median": float(np.median(have)), "p95": float(np.percentile(have, 95)), "worst": float(np.max(have)),
            "n": int(have.size), "missing": int(values.size - have.size)}


def _rate(count: int, of: int) -> float | None:
    return count / of if of else None


def detection_summary(cols: ControllerColumns, joints: int) -> dict[str, Any]:
    """summary.json's ``detection`` of one controller, over its completed runs that have detection results.

    ``runs``: how many (0 when none had a fault detector, e.g. a URDF arm's: then every rate is
    None and nothing counts as missed). ``false_alarm_rate``: the share of those runs with a false
    alarm. An actuator is *faulted* when its fault onset lies within the run; ``missed_rate``: the
    share of faulted actuators never detected (all joints; ``missed_rate_joint`` per joint).
    ``detection_delay_s``: per joint, the median, p95 and worst delay of the detections that came
    after the onset (as in ``metrics``). Per-joint lists have ``joints`` entries.
    """
    flag = cols.detection_values(DETECTED_FLAG)
    runs = int(flag.size)
    false_alarms = int(np.count_nonzero(flag == 1.0))
    faulted, missed = [], []
    for onset_column, detected_column in zip(joint_columns("fault_onset_s", joints),
                                             joint_columns("detected_at_s", joints), strict=True):
        onset = ~np.isnan(cols.detection_values(onset_column))
        faulted.append(int(np.count_nonzero(onset)))
        missed.append(int(np.count_nonzero(onset & np.isnan(cols.detection_values(detected_column)))))
    return {
        "runs": runs, "false_alarms": false_alarms, "false_alarm_rate": _rate(false_alarms, runs),
        "faulted": faulted, "missed": missed, "missed_rate": _rate(sum(missed), sum(faulted)),
        "missed_rate_joint": [_rate(m, f) for m, f in zip(missed, faulted, strict=True)],
        "detection_delay_s": [_stats(cols.detection_values(c)) for c in joint_columns("detection_delay_s", joints)],
    }


WORST = "max: every metric is an error or a time, lower is better (docs/campaigns.md)"


def summary(campaign: Campaign, data: Mapping[str, ControllerColumns]) -> dict[str, Any]:
    """summary.json: per controller the run counts, the failure rate, each metric's median, p95 and worst.

    Statistics are over the completed runs that have the value; ``missing`` counts completed runs
    without it (a settling time never reached, a relative error of a stuck joint, a fault never
    detected); a detector's metrics are over the completed runs that had a detector
    (:meth:`ControllerColumns.statistic_values`). ``failure_rate`` = diverged / (runs - refused):
    of the runs that ran, those that diverged. ``detection``: the detector's false-alarm and
    missed rates (:func:`detection_summary`). Per-joint entries: one per joint of the campaign's arm.
    """
    joints = campaign.joints
    per: dict[str, Any] = {}
    for controller in campaign.controllers:
        cols = data.get(controller)
        if cols is None:
            per[controller] = {"runs": 0, "completed": 0, "diverged": 0, "refused": 0, "failure_rate": None,
                               "metrics": {}, "detection": None}
            continue
        status = np.frombuffer(cols.status, dtype=np.int8)
        runs = int(status.size)
        diverged = int(np.count_nonzero(status == STATUS_DIVERGED))
        refused = int(np.count_nonzero(status == STATUS_REFUSED))
        ran = runs - refused
        per[controller] = {
            "runs": runs, "completed": runs - diverged - refused, "diverged": diverged, "refused": refused,
            "failure_rate": diverged / ran if ran else None,
            "metrics": {c: _stats(cols.statistic_values(c, joints)) for c in summary_columns(joints)},
            "detection": detection_summary(cols, joints),
        }
    done = sum(v["runs"] for v in per.values())
    return {"fingerprint": campaign.fingerprint, "runs": campaign.runs, "done": done,
            "complete": done == campaign.runs, "worst": WORST, "controllers": per}


def write_json(path: Path, data: object) -> None:
    """Write a JSON file whole or not at all."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)
