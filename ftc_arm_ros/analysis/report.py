"""Tables 2 and 3 from a recorded run: the bag's run record (analysis.runs) through the metrics."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.arm import ArmModel, ArmParams
from ..core.detector import DetectorParams, detect_series, detection_metrics, detector_coverage
from ..core.faults import NO_FAULT
from ..core.metrics import report
from .bag import BagData
from .runs import RunSeries, series_from_bag


def bag_report(data: BagData, controller: str, fault_time: float) -> dict[str, Any]:
    """The metrics of one run (the keys of docs/analysis.md).

    Samples are the control steps (/ftc_controller/reference stamps); q and qdot are the plant
    state with the same stamp, the true one (/arm_plant/ground_truth) when the bag has it, else
    /joint_states. alpha_hat is one message per step, in step order. The true alpha per step
    is :func:`analysis.runs.true_alpha` of the bag's schedule and actuator_effectiveness.
    """
    run = series_from_bag(data, controller, fault_time, estimates=True)
    assert run.alpha_hat is not None and run.alpha_true is not None  # estimates=True
    out = report(controller, run.t, run.q, run.q_d, run.qdot, run.qdot_d,
                 run.alpha_hat, run.alpha_true, fault_time, None)
    return {**out, **bag_detection(data, run)}


def bag_detection(data: BagData, run: RunSeries) -> dict[str, Any]:
    """``detection_delay_s``, ``false_alarm`` and ``detector_coverage`` of a bag (its first fault schedule).

    The detections are fault_detector's own (its last status in the bag), and the coverage is
    the share of the bag's control intervals it did not say it missed (0 if it never gave a
    count: it took no state pair). A bag without its statuses (``ros2 bag record`` of a graph
    without the detector) gets the core detector's, default tuning and Table 1 model, over the
    states the controller saw and the commands it sent: that replay takes every interval the
    bag holds, coverage 1.
    """
    t_ns = np.rint(run.t * 1e9).astype(np.int64).tolist()
    coverage = 1.0
    if data.detections is not None:
        detected: tuple[float | None, ...] = data.detections
        missed = data.detector_missed_intervals
        intervals = len(t_ns) - 1
        coverage = 0.0 if missed is None else detector_coverage(missed, intervals)
    else:
        q = run.q if run.q_measured is None else run.q_measured
        qdot = run.qdot if run.qdot_measured is None else run.qdot_measured
        dt = float(np.median(np.diff(run.t)))
        detected = detect_series(t_ns, q, qdot, run.u, ArmModel(ArmParams()), DetectorParams(), dt)
    timeline = data.schedules.timelines[0] if len(data.schedules) else NO_FAULT
    return {**detection_metrics(detected, timeline, t_ns).report_keys(), "detector_coverage": coverage}
