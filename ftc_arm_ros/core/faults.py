"""Actuator faults as a timeline (eq. 5-6 and the profiles beyond the paper), and the disturbance d.

One :class:`FaultTimeline` says, for any sim time, each actuator's effectiveness alpha_i, a
torque bias b_i and whether it is stuck. The core simulation, ``arm_plant``, the
fault-compensated laws and the analysis of a bag all ask the same object, so a profile is
written once. Times are whole nanoseconds (the resolution of a ROS stamp): every node
compares "has the fault happened" at the same step whatever float rounding its clock had.

A stuck actuator no longer follows its command: its effectiveness is 0, and it keeps
delivering the output it had when it stuck (:class:`ftc_arm_ros.core.plant.Plant` holds that
value). A fault-compensated law can rescale a command by 1 / alpha but cannot revive a stuck
actuator, so :meth:`FaultTimeline.compensation` gives it 1 there.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError
from .noise import NoiseStream
from .stamps import to_ns
from .trajectory import phase_angle
from .types import BoolArray, FloatArray, IntArray, Joints, Pair

PROFILES: tuple[str, ...] = ("step", "ramp", "intermittent", "sequence", "bias", "stuck")
"""The fault profiles, in the order the docs list them."""

HEALTHY: Pair = (1.0, 1.0)
"""Every actuator of the paper's 2-joint arm healthy (:func:`healthy` for n joints)."""
NO_BIAS: Pair = (0.0, 0.0)
"""No torque bias on the paper's 2-joint arm (:func:`no_bias` for n joints)."""
MAX_TIME_S = 1e9
"""Fault times and durations stay below this (about 31 years of sim time), so whole nanoseconds hold them."""

Event = tuple[int, *tuple[float, ...]]
"""One event of a sequence: ``(t_ns, alpha_1, ..., alpha_n)``."""


def healthy(joints: int) -> Joints:
    """Effectiveness 1 on each of ``joints`` actuators."""
    return HEALTHY if joints == 2 else (1.0,) * joints


def no_bias(joints: int) -> Joints:
    """A torque bias of 0 on each of ``joints`` actuators."""
    return NO_BIAS if joints == 2 else (0.0,) * joints


def _listed(name: str, joints: int) -> str:
    """``alpha1, alpha2`` for 2 joints, ``alpha1, ..., alpha7`` for 7: one name per joint."""
    if joints <= 3:
        return ", ".join(f"{name}{i + 1}" for i in range(joints))
    return f"{name}1, ..., {name}{joints}"


def _seconds(value: object, key: str, what: str) -> float:
    """A time in s as a float that whole nanoseconds can hold; :class:`ConfigError` naming ``key``."""
    t = float(value)  # type: ignore[arg-type]
    if not (math.isfinite(t) and abs(t) < MAX_TIME_S):
        raise ConfigError(f"{key}: {t:g} s; {what} must be finite and below {MAX_TIME_S:g} s in size")
    return t


@dataclass(frozen=True)
class FaultTimeline:
    """What happens to the arm's n actuators over time; every time in whole nanoseconds.

    ``fault_time_ns < 0`` means no fault at all. ``on_ns`` is the faulted part of each
    intermittent period (``duty * period`` rounded to the nanosecond). ``events`` (sequence)
    are ``(t_ns, alpha_1, ..., alpha_n)`` with increasing times, none before the fault time.

    n is ``len(alpha_fault)`` (:attr:`joints`); ``bias`` and ``stuck_joints`` hold one value per
    actuator too. Their defaults are the paper arm's "none" (two zeros, two False): a "none" of
    another length is taken as none for n actuators, any other length is refused.
    """

    profile: str = "step"
    fault_time_ns: int = 4_000_000_000
    alpha_fault: Joints = (0.5, 0.7)
    ramp_duration_ns: int = 0
    period_ns: int = 0
    on_ns: int = 0
    events: tuple[Event, ...] = ()
    bias: Joints = (0.0, 0.0)
    stuck_joints: tuple[bool, ...] = (False, False)

    def __post_init__(self) -> None:
        n = len(self.alpha_fault)
        if n < 1:
            raise ConfigError("FaultTimeline.alpha_fault: () has no actuator; expected one value per joint")
        if len(self.bias) != n and not any(self.bias):
            object.__setattr__(self, "bias", no_bias(n))
        if len(self.stuck_joints) != n and not any(self.stuck_joints):
            object.__setattr__(self, "stuck_joints", (False,) * n)
        for name, value in (("bias", self.bias), ("stuck_joints", self.stuck_joints)):
            if len(value) != n:
                raise ConfigError(f"FaultTimeline.{name}: {list(value)} has {len(value)} values for the {n} "
                                  f"actuators of alpha_fault {list(self.alpha_fault)}; expected one per joint")
        for i, event in enumerate(self.events):
            if len(event) != n + 1:
                raise ConfigError(f"FaultTimeline.events: event {i} {list(event)} has {len(event)} values; "
                                  f"expected (t_ns, {_listed('alpha', n)}) for the {n} actuators")

    @property
    def joints(self) -> int:
        """Number of actuators n (the arm's joint count)."""
        return len(self.alpha_fault)

    @property
    def fault_time(self) -> float:
        """The fault time in seconds (< 0: none), where the metrics' post-fault window starts."""
        return self.fault_time_ns * 1e-9 if self.fault_time_ns >= 0 else -1.0

    def active(self, t_ns: int) -> bool:
        """True from the first instant t >= fault_time (a faulted profile may still be at alpha 1)."""
        return 0 <= self.fault_time_ns <= t_ns

    @functools.cached_property
    def _arrays(self) -> BatchTimeline:
        return BatchTimeline([self])

    def _state(self, t_ns: int) -> tuple[Joints, Joints, tuple[bool, ...]]:
        """(alpha, bias, stuck) at ``t_ns``, reused while :meth:`BatchTimeline.holds_until` says they hold.

        A plant asks at every step; most profiles change a few times a run, so one evaluation of
        the arrays serves the steps until the next change.
        """
        held = self.__dict__.get("_held")
        if held is not None and held[0] <= t_ns < held[1]:
            return held[2]  # type: ignore[no-any-return]
        arrays, at = self._arrays, np.array([t_ns], dtype=np.int64)
        value = (tuple(arrays.alpha(at)[0, 0].tolist()), tuple(arrays.bias_at(at)[0, 0].tolist()),
                 tuple(arrays.stuck_at(at)[0, 0].tolist()))
        self.__dict__["_held"] = (t_ns, int(arrays.holds_until(at)[0, 0]), value)  # a frozen record's cache
        return value

    def alpha(self, t_ns: int) -> Joints:
        """The true effectiveness at ``t_ns`` (0 for a stuck actuator), one per actuator."""
        return healthy(self.joints) if not self.active(t_ns) else self._state(t_ns)[0]

    def bias_at(self, t_ns: int) -> Joints:
        """The torque bias b(t) in N m, one per actuator."""
        return no_bias(self.joints) if not self.active(t_ns) else self._state(t_ns)[1]

    def stuck_at(self, t_ns: int) -> tuple[bool, ...]:
        """Which actuators are stuck at ``t_ns``."""
        return (False,) * self.joints if not self.active(t_ns) else self._state(t_ns)[2]

    def compensation(self, t_ns: int) -> Joints:
        """The alpha a fault-compensated law divides by: the truth, and 1 where nothing can be done."""
        return tuple(compensation(np.array(self.alpha(t_ns))).tolist())

    def alpha_series(self, t_ns: Sequence[int] | np.ndarray) -> np.ndarray:
        """Alpha at each of ``t_ns``, shape (N, n)."""
        return self._arrays.alpha(np.asarray(t_ns, dtype=np.int64).reshape(-1))[:, 0]

    # --- the /fault_injector/schedule message ----------------------------------------------

    def to_message(self) -> tuple[str, list[float]]:
        """(label, data) of the schedule message: ``[t_f, a_1, ..., a_n, *the profile's values]``.

        The label names the profile; the profile's values are: ramp ``[duration]``, intermittent
        ``[period, duty]``, sequence ``[t, a_1, ..., a_n]`` per event, bias ``[b_1, ..., b_n]``,
        stuck ``[s_1, ..., s_n]`` (0 or 1), step none. For the paper's arm (n = 2) this is the
        layout the message always had (a step is three values).
        """
        head = [self.fault_time, *self.alpha_fault]
        if self.profile == "ramp":
            return self.profile, [*head, self.ramp_duration_ns * 1e-09]
        if self.profile == "intermittent":
            return self.profile, [*head, self.period_ns * 1e-09, self.on_ns / self.period_ns]
        if self.profile == "sequence":
            return self.profile, head + [v for e in self.events for v in (e[0] * 1e-9, *e[1:])]
        if self.profile == "bias":
            return self.profile, head + list(self.bias)
        if self.profile == "stuck":
            return self.profile, head + [float(s) for s in self.stuck_joints]
        return "step", head

    @classmethod
    def from_message(cls, label: str, data: Sequence[float], joints: int = 2) -> FaultTimeline:
        """The timeline a schedule message for ``joints`` actuators carries; :class:`ConfigError` naming what is wrong.

        An empty label is ``step`` (bags recorded before the profiles). Intermittent carries
        the duty as a fraction: ``on_ns`` is rounded from it exactly as the parameters are.
        The message does not say n (a sequence's length fits several), so the reader gives it.
        """
        profile = label or "step"
        values = [float(v) for v in data]
        n = joints
        if profile not in PROFILES:
            raise ConfigError(f"schedule: unknown profile {profile!r}; expected one of {', '.join(PROFILES)}")
        if len(values) < 1 + n:
            raise ConfigError(f"schedule: expected [t_f, {_listed('alpha', n)}, ...] for {n} joints, "
                              f"got {len(values)} values")
        extra = values[1 + n:]
        expected = {"step": 0, "ramp": 1, "intermittent": 2, "bias": n, "stuck": n}
        if profile in expected and len(extra) != expected[profile]:
            raise ConfigError(f"schedule: a {profile} schedule has {1 + n + expected[profile]} values, "
                              f"got {len(values)}" + ("" if n == 2 else f" (for {n} joints)"))
        params: dict[str, Any] = {"profile": profile, "fault_time": values[0], "alpha_fault": values[1:1 + n]}
        if profile == "ramp":
            params["ramp_duration"] = extra[0]
        elif profile == "intermittent":
            params["period"], params["duty"] = extra
        elif profile == "sequence":
            params["events"] = extra
        elif profile == "bias":
            params["bias"] = extra
        elif profile == "stuck":
            if not all(v in (0.0, 1.0) for v in extra):
                raise ConfigError(f"schedule: stuck joints {extra} are not 0 or 1")
            params["stuck_joints"] = [int(v) for v in extra]
        return timeline_from(params, where="schedule.", joints=n)


def compensation(alpha: FloatArray) -> FloatArray:
    """What a fault-compensated law divides by: alpha, and 1 where an actuator is stuck (alpha 0)."""
    return np.where(alpha > 0.0, alpha, 1.0)


# --- the rule itself, over times and runs ---------------------------------------------------


class BatchTimeline:
    """B :class:`FaultTimeline` evaluated on a grid of times, profile by profile: the profiles' one rule.

    Each method takes whole-nanosecond times ``t_ns`` (S,) and returns (S, B, n). A
    FaultTimeline's own methods are this with S = B = 1, the batch engine's a segment of
    steps of B runs, so a plant node, a batch run and the analysis of a bag apply the same
    code.
    """

    def __init__(self, timelines: Sequence[FaultTimeline]) -> None:
        self.size = len(timelines)
        self.profile = np.array([PROFILES.index(tl.profile) for tl in timelines], dtype=np.int64)
        self.fault_ns = np.array([tl.fault_time_ns for tl in timelines], dtype=np.int64)
        self.alpha_fault = np.array([tl.alpha_fault for tl in timelines], dtype=np.float64)
        n = self.alpha_fault.shape[1]
        # a profile's own values; 1 where unused, so that no lane divides by 0
        self.ramp_ns = np.array([max(tl.ramp_duration_ns, 1) for tl in timelines], dtype=np.int64)
        self.period_ns = np.array([max(tl.period_ns, 1) for tl in timelines], dtype=np.int64)
        self.on_ns = np.array([tl.on_ns for tl in timelines], dtype=np.int64)
        self.bias_value = np.array([tl.bias for tl in timelines], dtype=np.float64)
        self.stuck_joints = np.array([[bool(s) for s in tl.stuck_joints] for tl in timelines], dtype=np.bool_)
        width = max(1, max((len(tl.events) for tl in timelines), default=0))
        self.event_ns = np.full((self.size, width), np.iinfo(np.int64).max, dtype=np.int64)
        self.event_alpha = np.ones((self.size, width, n))
        for i, tl in enumerate(timelines):
            for e, (t_e, *alphas) in enumerate(tl.events):
                self.event_ns[i, e] = t_e
                self.event_alpha[i, e] = alphas
        lanes = {p: np.flatnonzero(self.profile == PROFILES.index(p)) for p in PROFILES}
        self.lanes = {p: ln for p, ln in lanes.items() if ln.size}
        """The lanes of each profile that has any."""
        self.has_bias = "bias" in self.lanes
        self.has_stuck = "stuck" in self.lanes

    def active(self, t_ns: IntArray) -> BoolArray:
        """(S, B): from the first instant t >= fault_time on (never without a fault)."""
        return (self.fault_ns >= 0) & (t_ns[:, None] >= self.fault_ns)

    def alpha(self, t_ns: IntArray) -> FloatArray:
        """The true effectiveness (0 for a stuck actuator), (S, B, n)."""
        out = np.empty((t_ns.size, *self.alpha_fault.shape))
        active = self.active(t_ns)
        since = t_ns[:, None] - self.fault_ns
        for profile, lanes in self.lanes.items():
            sel: slice | IntArray = slice(None) if lanes.size == self.size else lanes  # a view when all lanes
            af = self.alpha_fault[sel]
            a: FloatArray
            if profile == "ramp":
                frac = np.minimum(since[:, sel] / self.ramp_ns[sel], 1.0)
                a = 1.0 + (af - 1.0) * frac[:, :, None]
            elif profile == "intermittent":
                on = since[:, sel] % self.period_ns[sel] < self.on_ns[sel]
                a = np.where(on[:, :, None], af, 1.0)
            elif profile == "sequence":
                taken = (self.event_ns[sel] <= t_ns[:, None, None]).sum(axis=2)  # events at or before t, (S, b)
                latest = self.event_alpha[sel][np.arange(lanes.size)[None, :], np.maximum(taken - 1, 0)]
                a = np.where(taken[:, :, None] > 0, latest, 1.0)
            else:  # step, bias, stuck: alpha_fault from the fault on
                a = af[None]  # (1, b, n): broadcast over the times below
            if profile == "stuck":
                a = np.where(self.stuck_joints[sel], 0.0, a)
            out[:, sel] = np.where(active[:, sel][:, :, None], a, 1.0)
        return out

    def holds_until(self, t_ns: IntArray) -> IntArray:
        """(S, B): a time after ``t_ns`` up to which (exclusive) alpha, bias and stuck keep their values at ``t_ns``.

        Never later than the next change: the fault time before the fault, the next edge of an
        intermittent period, the next event of a sequence, ``t_ns + 1`` during a ramp, and never
        (the int64 maximum) once a value holds for good.
        """
        never = np.iinfo(np.int64).max
        t = t_ns[:, None]
        out = np.full((t_ns.size, self.size), never, dtype=np.int64)
        faulted = self.fault_ns >= 0
        before = faulted & (t < self.fault_ns)
        out = np.where(before, self.fault_ns, out)
        after = faulted & ~before
        since = t - self.fault_ns
        for profile, lanes in self.lanes.items():
            changes: IntArray
            if profile == "ramp":
                changes = np.where(since[:, lanes] < self.ramp_ns[lanes], t + 1, never)
            elif profile == "intermittent":
                phase = since[:, lanes] % self.period_ns[lanes]
                start = t - phase  # this period's first instant
                changes = np.where(phase < self.on_ns[lanes], start + self.on_ns[lanes], start + self.period_ns[lanes])
            elif profile == "sequence":
                events = self.event_ns[lanes][None]  # (1, b, E), unused slots at the int64 maximum
                changes = np.where(events > t[:, :, None], events, never).min(axis=2)
            else:  # step, bias, stuck: alpha_fault from the fault on, for good
                continue
            out[:, lanes] = np.where(after[:, lanes], changes, out[:, lanes])
        return out

    def bias_at(self, t_ns: IntArray) -> FloatArray:
        """The torque bias b(t) in N m, (S, B, n)."""
        on = self.active(t_ns) & (self.profile == PROFILES.index("bias"))
        return np.where(on[:, :, None], self.bias_value, 0.0)

    def stuck_at(self, t_ns: IntArray) -> BoolArray:
        """Which actuators are stuck, (S, B, n)."""
        on = self.active(t_ns) & (self.profile == PROFILES.index("stuck"))
        return np.asarray(on[:, :, None] & self.stuck_joints, dtype=np.bool_)


def timeline_from(values: Mapping[str, Any], where: str = "fault_injector.", joints: int = 2) -> FaultTimeline:
    """Check a fault_injector parameter set for ``joints`` actuators and build its timeline.

    :class:`ConfigError` says what is wrong. Keys: ``profile``, ``fault_time``, ``alpha_fault``
    and the profile's own (``ramp_duration``; ``period``, ``duty``; ``events``; ``bias``;
    ``stuck_joints``); keys another profile uses are ignored. Ranges of single values are the
    schema's; this checks what only the combination decides, and the lengths against n.
    """
    n = joints
    profile = str(values.get("profile", "step"))
    if profile not in PROFILES:
        raise ConfigError(f"{where}profile: unknown profile {profile!r}; expected one of {', '.join(PROFILES)}")
    t_f = _seconds(values["fault_time"], f"{where}fault_time", "a fault time (< 0 = no fault)")
    alpha_fault = tuple(float(v) for v in values["alpha_fault"])
    if len(alpha_fault) != n or not all(0.0 < v <= 1.0 for v in alpha_fault):
        raise ConfigError(f"{where}alpha_fault: {list(alpha_fault)}; expected {n} values each in (0, 1], "
                          "one per joint of the arm")
    fault_ns = to_ns(t_f) if t_f >= 0.0 else -1
    out: dict[str, Any] = {"profile": profile, "fault_time_ns": fault_ns, "alpha_fault": alpha_fault}
    if profile == "ramp":
        d = _seconds(values.get("ramp_duration", 0.0), f"{where}ramp_duration", "a ramp duration")
        if not d > 0.0 or to_ns(d) <= 0:
            raise ConfigError(f"{where}ramp_duration: {d:g} s; a ramp needs a duration > 0 (at least 1 ns)")
        out["ramp_duration_ns"] = to_ns(d)
    elif profile == "intermittent":
        period = _seconds(values.get("period", 0.0), f"{where}period", "a period")
        duty = float(values.get("duty", 0.0))
        if not period > 0.0 or to_ns(period) <= 0:
            raise ConfigError(f"{where}period: {period:g} s; an intermittent fault needs a period > 0")
        if not (0.0 < duty < 1.0):
            raise ConfigError(f"{where}duty: {duty:g}; the faulted fraction of each period must be in (0, 1) "
                              "(0 is no fault, 1 is a step)")
        period_ns = to_ns(period)
        on_ns = round(duty * period_ns)
        if not 0 < on_ns < period_ns:
            raise ConfigError(f"{where}duty: {duty:g} of {period:g} s rounds to {on_ns} ns; choose a duty or "
                              "period with a faulted and a healthy part")
        out["period_ns"], out["on_ns"] = period_ns, on_ns
    elif profile == "sequence":
        out["events"] = _events(values.get("events", ()), fault_ns, where, n)
    elif profile == "bias":
        b = tuple(float(v) for v in values.get("bias", no_bias(n)))
        if len(b) != n or not all(math.isfinite(v) for v in b):
            raise ConfigError(f"{where}bias: {list(b)}; expected {n} finite torques in N m, one per joint")
        out["bias"] = b
    elif profile == "stuck":
        s = list(values.get("stuck_joints", (0,) * n))
        if len(s) != n or not all(isinstance(v, int) and not isinstance(v, bool) and v in (0, 1) for v in s):
            raise ConfigError(f"{where}stuck_joints: {s}; expected one flag per joint [{_listed('joint', n)}], "
                              f"each 0 (free) or 1 (stuck); there are {'two' if n == 2 else n} joints")
        if not any(s):
            raise ConfigError(f"{where}stuck_joints: {s}; a stuck fault needs at least one joint set to 1")
        out["stuck_joints"] = tuple(bool(v) for v in s)
    if "bias" not in out:
        out["bias"] = no_bias(n)
    if "stuck_joints" not in out:
        out["stuck_joints"] = (False,) * n
    return FaultTimeline(**out)


def _events(raw: Sequence[Any], fault_ns: int, where: str, joints: int) -> tuple[Event, ...]:
    flat = [float(v) for v in raw]
    key = f"{where}events"
    width = joints + 1
    if not flat or len(flat) % width:
        names = _listed("alpha", joints)
        raise ConfigError(f"{key}: {len(flat)} values; a sequence is [t, {names}, t, {names}, ...] "
                          "with at least one event" + ("" if joints == 2 else f" ({width} values per event "
                                                                              f"for {joints} joints)"))
    events: list[Event] = []
    for i in range(0, len(flat), width):
        t, alphas = flat[i], tuple(flat[i + 1:i + width])
        n = i // width
        if not (math.isfinite(t) and 0.0 <= t < MAX_TIME_S):
            raise ConfigError(f"{key}: event {n} at t = {t:g} s; event times are sim times >= 0 "
                              f"and below {MAX_TIME_S:g} s")
        if not all(0.0 < a <= 1.0 for a in alphas):
            raise ConfigError(f"{key}: event {n} sets alpha [{', '.join(f'{a:g}' for a in alphas)}]; "
                              "each must be in (0, 1]")
        t_ns = to_ns(t)
        if events and t_ns <= events[-1][0]:
            raise ConfigError(f"{key}: event {n} at t = {t:g} s is not after event {n - 1} "
                              f"({events[-1][0] * 1e-9:g} s); times must increase")
        if fault_ns >= 0 and t_ns < fault_ns:
            raise ConfigError(f"{key}: event {n} at t = {t:g} s is before fault_time "
                              f"{fault_ns * 1e-9:g} s; a sequence starts at its fault")
        events.append((t_ns, *alphas))
    return tuple(events)


def step_fault(alpha_fault: Joints = (0.5, 0.7), fault_time: float = 4.0) -> FaultTimeline:
    """The paper's fault (eq. 6): alpha_fault from fault_time on (< 0: never), one alpha per actuator."""
    return timeline_from({"profile": "step", "fault_time": fault_time, "alpha_fault": alpha_fault},
                         joints=len(alpha_fault))


def describe(timeline: FaultTimeline) -> str:
    """The timeline in words, for logs and ``ftc_arm fault status``."""
    if timeline.fault_time_ns < 0:
        return f"no fault scheduled (profile {timeline.profile})"
    at = f"at t = {timeline.fault_time:g} s"
    a = list(timeline.alpha_fault)
    if timeline.profile == "ramp":
        return f"ramp to alpha = {a} over {timeline.ramp_duration_ns * 1e-9:g} s {at}"
    if timeline.profile == "intermittent":
        return (f"intermittent alpha = {a} for {timeline.on_ns * 1e-9:g} s of every "
                f"{timeline.period_ns * 1e-9:g} s {at}")
    if timeline.profile == "sequence":
        steps = ", ".join(f"{list(e[1:])} at {e[0] * 1e-9:g} s" for e in timeline.events)
        return f"sequence of alpha {steps}"
    if timeline.profile == "bias":
        return f"bias {list(timeline.bias)} N m with alpha = {a} {at}"
    if timeline.profile == "stuck":
        joints = [f"joint{i + 1}" for i, s in enumerate(timeline.stuck_joints) if s]
        return f"{' and '.join(joints)} stuck (others alpha = {a}) {at}"
    return f"fault alpha = {a} {at}"


NO_FAULT = FaultTimeline(fault_time_ns=-1)
"""A timeline without a fault for the paper's 2-joint arm (what ``clear`` sets)."""


FaultChange = FaultTimeline | Joints
"""What can arrive mid-run: a new timeline (the schedule) or an effectiveness set at run time."""


class FaultState:
    """The faults in force, and what has arrived to take effect from the next step.

    The rule the plant applies to its inputs and the analysis replays from a bag: a change
    takes effect at the first step started after it arrived, in the order changes arrived. A
    new timeline replaces the one in force and ends any run-time effectiveness; a run-time
    effectiveness replaces the timeline's alpha (not its bias, nor a stuck actuator) until the
    next timeline. A timeline equal to the latest one is an announcement again (a restarted
    injector) and changes nothing.
    """

    def __init__(self, timeline: FaultTimeline) -> None:
        self.timeline = timeline
        self.override: Joints | None = None
        self._latest = timeline
        self._pending: list[FaultChange] = []

    def receive(self, change: FaultChange) -> bool:
        """Queue ``change`` for the next step; False if it is a timeline announced again."""
        if isinstance(change, FaultTimeline):
            if change == self._latest:
                return False
            self._latest = change
        self._pending.append(change)
        return True

    def take(self) -> None:
        """At the start of a step: what arrived takes effect."""
        if not self._pending:
            return
        for change in self._pending:
            if isinstance(change, FaultTimeline):
                self.timeline, self.override = change, None
            else:
                self.override = change
        self._pending.clear()

    @property
    def pending(self) -> tuple[FaultChange, ...]:
        """What arrived and takes effect from the next step."""
        return tuple(self._pending)

    def applied(self, t_ns: int) -> tuple[Joints, Joints, tuple[bool, ...] | None]:
        """(alpha, bias, stuck or None) at ``t_ns``: the same as :meth:`alpha`, ``bias_at``, ``stuck_at``.

        In one call, with the healthy arm answered at once: the plant asks at every step.
        """
        timeline = self.timeline
        if not timeline.active(t_ns):
            n = timeline.joints
            return (healthy(n) if self.override is None else self.override), no_bias(n), None
        stuck = timeline.stuck_at(t_ns)
        return self.alpha(t_ns), timeline.bias_at(t_ns), (stuck if any(stuck) else None)

    def alpha(self, t_ns: int) -> Joints:
        """The effectiveness at ``t_ns`` (0 where stuck)."""
        stuck = self.timeline.stuck_at(t_ns)
        a = self.timeline.alpha(t_ns) if self.override is None else self.override
        if not any(stuck):
            return a
        return tuple(0.0 if s else x for s, x in zip(stuck, a, strict=True))

    def snapshot(self) -> dict[str, Any]:
        """JSON-able: the timeline in force, the override and the pending changes."""
        def enc(c: FaultChange) -> dict[str, Any]:
            if isinstance(c, FaultTimeline):
                label, data = c.to_message()
                return {"timeline": label, "data": data}
            return {"alpha": list(c)}
        latest_label, latest_data = self._latest.to_message()
        return {"timeline": enc(self.timeline), "override": None if self.override is None else list(self.override),
                "latest": {"timeline": latest_label, "data": latest_data},
                "pending": [enc(c) for c in self._pending]}

    @classmethod
    def restore(cls, state: Mapping[str, Any], joints: int = 2) -> FaultState:
        """The state a :meth:`snapshot` of ``joints`` actuators describes."""
        def dec(d: Mapping[str, Any]) -> FaultChange:
            if "alpha" in d:
                return tuple(float(a) for a in d["alpha"])
            return FaultTimeline.from_message(str(d["timeline"]), d["data"], joints)
        timeline = dec(state["timeline"])
        assert isinstance(timeline, FaultTimeline)
        out = cls(timeline)
        o = state["override"]
        out.override = None if o is None else tuple(float(a) for a in o)
        latest = dec(state["latest"])
        assert isinstance(latest, FaultTimeline)
        out._latest = latest
        out._pending = [dec(c) for c in state["pending"]]
        return out


def replay(step_ns: Sequence[int] | np.ndarray, initial: FaultTimeline,
           changes: Sequence[tuple[int, FaultChange]]) -> np.ndarray:
    """Alpha at each step of a recorded run, shape (N, n), by :class:`FaultState`'s rule.

    ``changes`` are (time received, change) in the order received; a change received at or
    before a step's time is in force at that step. (The analysis knows only when the recorder
    got a message, not which step the plant took it at: exact for a schedule sent before the
    run, to within a few steps for a change made at run time.)
    """
    state = FaultState(initial)
    out = np.ones((len(step_ns), initial.joints))
    i = 0
    for k, t in enumerate(step_ns):
        while i < len(changes) and changes[i][0] <= t:
            state.receive(changes[i][1])
            i += 1
        state.take()
        out[k] = state.alpha(int(t))
    return out


@dataclass(frozen=True)
class DisturbanceParams:
    """d_i(t) = amplitude_i sin(frequency_i t + phase_i) + N(0, noise_std_i^2) per step."""

    amplitude: Joints = (0.0, 0.0)
    frequency: Joints = (0.0, 0.0)
    phase: Joints = (0.0, 0.0)
    noise_std: Joints = (0.0, 0.0)
    seed: int = 0


class Disturbance:
    """Deterministic given its parameters: the noise stream (:mod:`.noise`) restarts from ``seed``.

    One draw per *taken* step: :meth:`at` draws for a step only once, however often it is
    asked, and :meth:`commit` moves on to the next. A refused step (the plant kept its state)
    therefore retries with the same noise, and a plant reproduces the offline run exactly.
    """

    def __init__(self, params: DisturbanceParams) -> None:
        self.params = params
        self.noisy = any(s > 0.0 for s in params.noise_std)
        """True when noise is drawn: the generator then moves at every step."""
        self._amplitude, self._frequency, self._phase, std = (
            np.array(v, dtype=np.float64) for v in (params.amplitude, params.frequency, params.phase, params.noise_std))
        self._stream = NoiseStream([params.seed], std.size, std.reshape(1, -1), steps=1)
        self._pending: FloatArray | None = None

    def snapshot(self) -> dict[str, Any]:
        """The noise generator's position and a draw not yet used (JSON-able), for a resumed plant."""
        return {"generator": self._stream.state, "pending": None if self._pending is None else self._pending.tolist()}

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue the noise stream from a :meth:`snapshot`."""
        self._stream.state = dict(state["generator"])
        pending = state["pending"]
        self._pending = None if pending is None else np.array([float(v) for v in pending])

    def at(self, t: float) -> Joints:
        """Disturbance torque for the step starting at time t (the same until :meth:`commit`), one per joint."""
        d = self._amplitude * np.sin(phase_angle(self._frequency, self._phase, t))
        if self.noisy:
            if self._pending is None:
                self._pending = self._stream.draws(1)[0, 0].copy()
            d = d + self._stream.scale[0] * self._pending
        return tuple(d.tolist())

    def commit(self) -> None:
        """The step was taken: the next :meth:`at` draws afresh."""
        self._pending = None
