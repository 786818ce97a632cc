"""Plain, typed run records for the figures, from a core Trace or from a recorded bag.

No matplotlib here (and no rclpy): :mod:`ftc_arm_ros.analysis.plots` draws these records, and
anything else (tables, notebooks) may use them without loading a plotting library.

A :class:`RunSeries` holds one run sampled at its control steps: time, the true state (what
the metrics use), reference, commanded torque and, optionally, the state the controller
measured, the effectiveness estimate and the true effectiveness. Its arrays are read-only
float64 copies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..core import FloatArray
from ..core.faults import NO_FAULT, FaultChange, replay
from ..core.registry import registry
from .errors import BagError, PlotError
from .paper import method_label

if TYPE_CHECKING:  # only for the annotations: this module must not need rosbags at import
    from ..core.simulation import Trace
    from ..core.types import IntArray
    from .bag import BagData, JointStates, Schedules, Series


_LABELS = {"ftc": "FTC (proposed)", "ctc": "no FTC (CTC)"}


def default_label(controller: str) -> str:
    """The legend label of a controller: ours for ftc/ctc, the paper's method name otherwise."""
    return _LABELS.get(controller) or method_label(controller)


def _columns(name: str, value: ArrayLike, samples: int, joints: int | None) -> FloatArray:
    """``value`` as a read-only (samples, joints) float64 copy; ``joints`` None: any n >= 1 (``q`` sets it)."""
    arr = np.array(value, dtype=np.float64)
    if joints is None:
        if arr.ndim != 2 or arr.shape[1] < 1:
            raise PlotError(f"RunSeries.{name}: expected shape (N, n) with n >= 1 joints, got {arr.shape}")
    elif arr.ndim != 2 or arr.shape[1] != joints:
        raise PlotError(f"RunSeries.{name}: expected shape (N, {joints}), got {arr.shape}; q has {joints} joints")
    if arr.shape[0] != samples:
        raise PlotError(f"RunSeries.{name}: has {arr.shape[0]} samples, t has {samples}")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class RunSeries:
    """One run at its control steps; arrays have shape (N,) (``t``) or (N, n), read-only.

    n is the arm's joint count (2 for the paper's arm), set by ``q``; every other array has
    as many columns.

    ``q``, ``qdot`` are the true state (what the arm did); ``q_measured``, ``qdot_measured``
    what the controller saw (with sensor noise, if any; None when unknown). ``u`` is the
    commanded torque (before the actuators' effectiveness). ``alpha_hat`` is None for a
    controller that does not estimate; ``alpha_true`` is None when unknown.
    ``fault_time`` is in s; a negative value means the run has no fault.
    Raises :class:`PlotError` naming the field when the arrays do not fit together.
    """

    label: str
    controller: str
    t: FloatArray
    q: FloatArray
    qdot: FloatArray
    q_d: FloatArray
    qdot_d: FloatArray
    u: FloatArray
    alpha_hat: FloatArray | None = None
    alpha_true: FloatArray | None = None
    fault_time: float = -1.0
    q_measured: FloatArray | None = None
    qdot_measured: FloatArray | None = None

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=np.float64)
        if t.ndim != 1 or t.size < 2:
            raise PlotError(f"RunSeries.t: expected a 1-D array of at least 2 samples, got shape {t.shape}")
        if not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
            raise PlotError("RunSeries.t: must be finite and strictly increasing")
        t.flags.writeable = False
        object.__setattr__(self, "t", t)
        q = _columns("q", self.q, t.size, None)
        object.__setattr__(self, "q", q)
        joints = q.shape[1]
        for name in ("qdot", "q_d", "qdot_d", "u"):
            object.__setattr__(self, name, _columns(name, getattr(self, name), t.size, joints))
        for name in ("alpha_hat", "alpha_true", "q_measured", "qdot_measured"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _columns(name, value, t.size, joints))
        if not self.label:
            raise PlotError("RunSeries.label: must not be empty")
        try:
            fault_time = float(self.fault_time)
        except (TypeError, ValueError):
            raise PlotError(f"RunSeries.fault_time: expected a number of seconds, got {self.fault_time!r}") from None
        if not np.isfinite(fault_time):
            raise PlotError(f"RunSeries.fault_time: must be finite, got {fault_time}")
        object.__setattr__(self, "fault_time", fault_time)

    @property
    def joints(self) -> int:
        """n, the number of joints (columns of every array but ``t``)."""
        return int(self.q.shape[1])

    @property
    def has_fault(self) -> bool:
        """True if the run has a fault within its time span."""
        return self.fault_time >= 0.0 and self.fault_time <= float(self.t[-1])

    @property
    def e_q(self) -> FloatArray:
        """Position tracking error q - q_d, (N, n)."""
        err: FloatArray = self.q - self.q_d
        return err

    @property
    def e_qdot(self) -> FloatArray:
        """Velocity tracking error qdot - qdot_d, (N, n)."""
        err: FloatArray = self.qdot - self.qdot_d
        return err


def _estimates(controller: str, estimates: bool | None) -> bool:
    return registry().estimates(controller) if estimates is None else estimates


def series_from_trace(
    trace: Trace,
    controller: str,
    fault_time: float,
    *,
    label: str | None = None,
    estimates: bool | None = None,
) -> RunSeries:
    """The run record of a core simulation trace (``simulate(...).trace``), of any arm: n columns.

    ``alpha_hat`` is kept if ``estimates`` (default: the controller is one of
    :attr:`LawPlugin.estimates` of the installed law); the label defaults to :func:`default_label`.
    """
    return RunSeries(
        label=label or default_label(controller),
        controller=controller,
        t=trace.t,
        q=trace.q,
        qdot=trace.qdot,
        q_d=trace.q_ref,
        qdot_d=trace.qdot_ref,
        u=trace.u,
        alpha_hat=trace.alpha_hat if _estimates(controller, estimates) else None,
        alpha_true=trace.alpha,
        fault_time=fault_time,
        q_measured=trace.q_measured,
        qdot_measured=trace.qdot_measured,
    )


def true_alpha(step_ns: IntArray, schedules: Schedules, effectiveness: Series) -> FloatArray:
    """The effectiveness the plant applied at each control step (rows follow ``step_ns``; 0: stuck).

    This is the plant's own rule, :class:`ftc_arm_ros.core.faults.FaultState`, replayed by
    :func:`ftc_arm_ros.core.faults.replay` from [1, 1] (no fault) over the bag's fault inputs:
    the timelines on /fault_injector/schedule and the values on
    /fault_injector/actuator_effectiveness, merged into one list of changes in bag order
    (by time; at equal times as the bag was read, or, for series built by hand without read
    positions, the schedule first, as the injector publishes them). A change whose time (bag
    time, or derived: see :mod:`ftc_arm_ros.analysis.bag`) is at or before a step is in force
    at that step. A new timeline ends a run-time value; a timeline equal to the latest is an
    announcement again; an effectiveness value the plant would refuse (not two values in
    (0, 1]) is left out, as the plant drops it.

    How exact: a timeline sent ahead of its fault (the start-up schedule) is evaluated at
    every step, so the truth is exact whatever the delivery delay; the injector's own copy
    of a step fault on actuator_effectiveness, which can reach the bag a few steps after
    t_f, then only confirms it. A change made at run time (inject, clear, a parameter set
    mid-run) is in force from its recorded time, which is when the recorder got it, not the
    step at which the plant took it: right to within a few steps.
    """
    changes: list[tuple[int, int, FaultChange]] = [
        (t, -1 if schedules.seq is None else int(schedules.seq[i]), tl)
        for i, (t, tl) in enumerate(schedules.items())]
    eff_seq = effectiveness.seq
    for i, (t, row) in enumerate(zip(effectiveness.t_ns.tolist(), effectiveness.values, strict=True)):
        if row.size == 2 and bool(np.all(np.isfinite(row))) and bool(np.all((row > 0.0) & (row <= 1.0))):
            changes.append((int(t), -1 if eff_seq is None else int(eff_seq[i]), (float(row[0]), float(row[1]))))
    ordered = schedules.seq is not None and eff_seq is not None
    changes.sort(key=(lambda c: (c[0], c[1])) if ordered else (lambda c: c[0]))  # stable: schedule first
    return replay(step_ns, NO_FAULT, [(t, change) for t, _, change in changes])


def surplus_answer(values: FloatArray, times_ns: IntArray, answered_ns: IntArray, steps_ns: IntArray) -> int:
    """Index of the one alpha_hat message without a reference: a controller killed between the two.

    The controller publishes alpha_hat, the command, then the reference of each answer, so
    only a kill (or the stop of the run) can leave one alpha_hat over. Where, the structure
    says: killed after the command, the plant went on and that step has no reference (a step
    of /joint_states inside the answered span that ``answered_ns`` lacks); killed before it,
    the plant sent the state again and the restarted controller answered it again with the
    same alpha_hat (two equal messages in a row); at the end, the last one. The recorder's
    timestamps (the latest sim time it had seen, now and then a step early) only break ties:
    the candidate whose split makes the most of them equal to their reference's stamp wins.
    """
    n = int(answered_ns.size)
    candidates = {n}
    inside = steps_ns[(steps_ns > answered_ns[0]) & (steps_ns < answered_ns[-1])] if n else steps_ns[:0]
    lacking = np.setdiff1d(inside, answered_ns)
    candidates.update(int(np.searchsorted(answered_ns, t)) for t in lacking.tolist())
    same = np.flatnonzero(np.all(values[1:] == values[:-1], axis=1))
    candidates.update(int(i) for i in same.tolist() if i < n)
    if len(candidates) == 1:
        return n
    off_a = times_ns[:n] != answered_ns  # alpha_hat[j] with reference[j]
    off_b = times_ns[1:n + 1] != answered_ns  # alpha_hat[j + 1] with reference[j]
    before = np.concatenate([[0], np.cumsum(off_a)])
    after = np.concatenate([np.cumsum(off_b[::-1])[::-1], [0]])
    return min(sorted(candidates), key=lambda i: int(before[i] + after[i]))


def _alpha_hat_per_step(data: BagData) -> FloatArray:
    """One alpha_hat row per control step.

    The controller publishes one alpha_hat per answer, with the reference. So alpha_hat lines
    up with the references as recorded (a step answered again after a restart twice), and each
    step keeps the first. One message over (a controller killed between the two) is found by
    :func:`surplus_answer` and left out. Raises :class:`BagError` when nothing fits.
    """
    from .bag import first_per_stamp  # here: this module does not need rosbags otherwise

    ref = data.reference
    answered = ref.t_ns if ref.answered_ns is None else ref.answered_ns
    values = data.alpha_hat.values
    if values.shape[0] == answered.size + 1:
        drop = surplus_answer(values, data.alpha_hat.t_ns, answered, data.joint_states.t_ns)
        values = np.delete(values, drop, axis=0)
    if values.shape[0] == answered.size:
        return np.asarray(values[first_per_stamp(answered)])
    raise BagError(f"{data.path}: {data.alpha_hat.values.shape[0]} alpha_hat messages for {answered.size} "
                   "answered control steps; the bag lost messages")


def _rows_at(states: JointStates, steps_ns: IntArray, data: BagData, topic: str) -> IntArray:
    """The sample of ``states`` with each step's stamp; :class:`BagError` if a step has none."""
    index = {int(t): i for i, t in enumerate(states.t_ns)}
    missing = [int(t) for t in steps_ns if int(t) not in index]
    if missing:
        raise BagError(f"{data.path}: {len(missing)} control steps have no {topic} with the same stamp "
                       f"(first at {missing[0] * 1e-9:.3f} s)")
    return np.array([index[int(t)] for t in steps_ns], dtype=np.int64)


def series_from_bag(
    data: BagData,
    controller: str,
    fault_time: float,
    *,
    label: str | None = None,
    estimates: bool | None = None,
) -> RunSeries:
    """The run record of a recorded run, aligned as :func:`analysis.report.bag_report` does.

    Samples are the control steps (/ftc_controller/reference stamps, with q_d, qdot_d and the
    commanded u). The state is the sample with the same stamp: q and qdot from
    /arm_plant/ground_truth when the bag has it (a run with sensor noise), else from
    /joint_states; ``q_measured``, ``qdot_measured`` are always /joint_states (what the
    controller saw). alpha_hat is one message per step; the true alpha comes from
    :func:`true_alpha`. Raises :class:`BagError` naming the bag when the topics do not line up.
    """
    ref, js = data.reference, data.joint_states
    if ref.t_ns.size == 0:
        raise BagError(f"{data.path}: no message on /ftc_controller/reference")
    rows = _rows_at(js, ref.t_ns, data, "/joint_states")
    q_measured, qdot_measured = js.q[rows], js.qdot[rows]
    q, qdot = q_measured, qdot_measured
    if data.ground_truth is not None:
        truth = data.ground_truth
        true_rows = _rows_at(truth, ref.t_ns, data, "/arm_plant/ground_truth")
        q, qdot = truth.q[true_rows], truth.qdot[true_rows]
    eff = data.actuator_effectiveness
    if eff.t_ns.size and eff.values.shape[1] != 2:
        raise BagError(f"{data.path}: topic /fault_injector/actuator_effectiveness has {eff.values.shape[1]} "
                       "values per message, expected 2")
    alpha_hat: FloatArray | None = None
    if _estimates(controller, estimates):
        alpha_hat = _alpha_hat_per_step(data)
    return RunSeries(
        label=label or default_label(controller),
        controller=controller,
        t=ref.t,
        q=q,
        qdot=qdot,
        q_d=ref.q_d,
        qdot_d=ref.qdot_d,
        u=ref.u,
        alpha_hat=alpha_hat,
        alpha_true=true_alpha(ref.t_ns, data.schedules, eff),
        fault_time=fault_time,
        q_measured=q_measured,
        qdot_measured=qdot_measured,
    )
