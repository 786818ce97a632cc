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

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError
from .stamps import to_ns
from .types import Pair

PROFILES: tuple[str, ...] = ("step", "ramp", "intermittent", "sequence", "bias", "stuck")
"""The fault profiles, in the order the docs list them."""

HEALTHY: Pair = (1.0, 1.0)
NO_BIAS: Pair = (0.0, 0.0)
MAX_TIME_S = 1e9
"""Fault times and durations stay below this (about 31 years of sim time), so whole nanoseconds hold them."""


def _seconds(value: object, key: str, what: str) -> float:
    """A time in s as a float that whole nanoseconds can hold; :class:`ConfigError` naming ``key``."""
    t = float(value)  # type: ignore[arg-type]
    if not (math.isfinite(t) and abs(t) < MAX_TIME_S):
        raise ConfigError(f"{key}: {t:g} s; {what} must be finite and below {MAX_TIME_S:g} s in size")
    return t


@dataclass(frozen=True)
class FaultTimeline:
    """What happens to the two actuators over time; every time in whole nanoseconds.

    ``fault_time_ns < 0`` means no fault at all. ``on_ns`` is the faulted part of each
    intermittent period (``duty * period`` rounded to the nanosecond). ``events`` (sequence)
    are ``(t_ns, alpha1, alpha2)`` with increasing times, none before the fault time.
    """

    profile: str = "step"
    fault_time_ns: int = 4_000_000_000
    alpha_fault: Pair = (0.5, 0.7)
    ramp_duration_ns: int = 0
    period_ns: int = 0
    on_ns: int = 0
    events: tuple[tuple[int, float, float], ...] = ()
    bias: Pair = (0.0, 0.0)
    stuck_joints: tuple[bool, bool] = (False, False)

    @property
    def fault_time(self) -> float:
        """The fault time in seconds (< 0: none), where the metrics' post-fault window starts."""
        return self.fault_time_ns * 1e-9 if self.fault_time_ns >= 0 else -1.0

    def active(self, t_ns: int) -> bool:
        """True from the first instant t >= fault_time (a faulted profile may still be at alpha 1)."""
        return 0 <= self.fault_time_ns <= t_ns

    def alpha(self, t_ns: int) -> Pair:
        """The true effectiveness at ``t_ns`` (0 for a stuck actuator)."""
        if not self.active(t_ns):
            return HEALTHY
        since = t_ns - self.fault_time_ns
        a: Pair
        if self.profile == "ramp":
            frac = min(since / self.ramp_duration_ns, 1.0)
            a = (1.0 + (self.alpha_fault[0] - 1.0) * frac, 1.0 + (self.alpha_fault[1] - 1.0) * frac)
        elif self.profile == "intermittent":
            a = self.alpha_fault if since % self.period_ns < self.on_ns else HEALTHY
        elif self.profile == "sequence":
            a = HEALTHY
            for t_e, a1, a2 in self.events:
                if t_e > t_ns:
                    break
                a = (a1, a2)
        else:  # step, bias, stuck: alpha_fault from the fault on
            a = self.alpha_fault
        if self.profile == "stuck":
            return (0.0 if self.stuck_joints[0] else a[0], 0.0 if self.stuck_joints[1] else a[1])
        return a

    def bias_at(self, t_ns: int) -> Pair:
        """The torque bias b(t) in N m."""
        return self.bias if self.profile == "bias" and self.active(t_ns) else (0.0, 0.0)

    def stuck_at(self, t_ns: int) -> tuple[bool, bool]:
        """Which actuators are stuck at ``t_ns``."""
        if self.profile == "stuck" and self.active(t_ns):
            return self.stuck_joints
        return (False, False)

    def compensation(self, t_ns: int) -> Pair:
        """The alpha a fault-compensated law divides by: the truth, and 1 where nothing can be done."""
        a = self.alpha(t_ns)
        return (a[0] if a[0] > 0.0 else 1.0, a[1] if a[1] > 0.0 else 1.0)

    def alpha_series(self, t_ns: Sequence[int] | np.ndarray) -> np.ndarray:
        """Alpha at each of ``t_ns``, shape (n, 2)."""
        return np.array([self.alpha(int(t)) for t in t_ns], dtype=float).reshape(-1, 2)

    # --- the /fault_injector/schedule message ----------------------------------------------

    def to_message(self) -> tuple[str, list[float]]:
        """(label, data) of the schedule message: ``[t_f, a1, a2, *the profile's values]``.

        The label names the profile; ``step`` is three values, as the message always had.
        """
        head = [self.fault_time, self.alpha_fault[0], self.alpha_fault[1]]
        if self.profile == "ramp":
            return self.profile, [*head, self.ramp_duration_ns * 1e-09]
        if self.profile == "intermittent":
            return self.profile, [*head, self.period_ns * 1e-09, self.on_ns / self.period_ns]
        if self.profile == "sequence":
            return self.profile, head + [v for t, a1, a2 in self.events for v in (t * 1e-9, a1, a2)]
        if self.profile == "bias":
            return self.profile, head + list(self.bias)
        if self.profile == "stuck":
            return self.profile, head + [float(s) for s in self.stuck_joints]
        return "step", head

    @classmethod
    def from_message(cls, label: str, data: Sequence[float]) -> FaultTimeline:
        """The timeline a schedule message carries; :class:`ConfigError` naming what is wrong.

        An empty label is ``step`` (bags recorded before the profiles). Intermittent carries
        the duty as a fraction: ``on_ns`` is rounded from it exactly as the parameters are.
        """
        profile = label or "step"
        values = [float(v) for v in data]
        if profile not in PROFILES:
            raise ConfigError(f"schedule: unknown profile {profile!r}; expected one of {', '.join(PROFILES)}")
        if len(values) < 3:
            raise ConfigError(f"schedule: expected [t_f, alpha1, alpha2, ...], got {len(values)} values")
        extra = values[3:]
        expected = {"step": 0, "ramp": 1, "intermittent": 2, "bias": 2, "stuck": 2}
        if profile in expected and len(extra) != expected[profile]:
            raise ConfigError(f"schedule: a {profile} schedule has {3 + expected[profile]} values, "
                              f"got {len(values)}")
        params: dict[str, Any] = {"profile": profile, "fault_time": values[0], "alpha_fault": values[1:3]}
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
        return timeline_from(params, where="schedule.")


def timeline_from(values: Mapping[str, Any], where: str = "fault_injector.") -> FaultTimeline:
    """Check a fault_injector parameter set and build its timeline; :class:`ConfigError` says what is wrong.

    Keys: ``profile``, ``fault_time``, ``alpha_fault`` and the profile's own (``ramp_duration``;
    ``period``, ``duty``; ``events``; ``bias``; ``stuck_joints``); keys another profile uses
    are ignored. Ranges of single values are the schema's; this checks what only the
    combination decides.
    """
    profile = str(values.get("profile", "step"))
    if profile not in PROFILES:
        raise ConfigError(f"{where}profile: unknown profile {profile!r}; expected one of {', '.join(PROFILES)}")
    t_f = _seconds(values["fault_time"], f"{where}fault_time", "a fault time (< 0 = no fault)")
    a = tuple(float(v) for v in values["alpha_fault"])
    if len(a) != 2 or not all(0.0 < v <= 1.0 for v in a):
        raise ConfigError(f"{where}alpha_fault: {list(a)}; expected 2 values each in (0, 1]")
    alpha_fault: Pair = (a[0], a[1])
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
        out["events"] = _events(values.get("events", ()), fault_ns, where)
    elif profile == "bias":
        b = tuple(float(v) for v in values.get("bias", (0.0, 0.0)))
        if len(b) != 2 or not all(math.isfinite(v) for v in b):
            raise ConfigError(f"{where}bias: {list(b)}; expected 2 finite torques in N m")
        out["bias"] = (b[0], b[1])
    elif profile == "stuck":
        s = list(values.get("stuck_joints", (0, 0)))
        if len(s) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) and v in (0, 1) for v in s):
            raise ConfigError(f"{where}stuck_joints: {s}; expected one flag per joint [joint1, joint2], "
                              "each 0 (free) or 1 (stuck); there are two joints")
        if not any(s):
            raise ConfigError(f"{where}stuck_joints: {s}; a stuck fault needs at least one joint set to 1")
        out["stuck_joints"] = (bool(s[0]), bool(s[1]))
    return FaultTimeline(**out)


def _events(raw: Sequence[Any], fault_ns: int, where: str) -> tuple[tuple[int, float, float], ...]:
    flat = [float(v) for v in raw]
    key = f"{where}events"
    if not flat or len(flat) % 3:
        raise ConfigError(f"{key}: {len(flat)} values; a sequence is [t, alpha1, alpha2, t, alpha1, alpha2, ...] "
                          "with at least one event")
    events: list[tuple[int, float, float]] = []
    for i in range(0, len(flat), 3):
        t, a1, a2 = flat[i:i + 3]
        n = i // 3
        if not (math.isfinite(t) and 0.0 <= t < MAX_TIME_S):
            raise ConfigError(f"{key}: event {n} at t = {t:g} s; event times are sim times >= 0 "
                              f"and below {MAX_TIME_S:g} s")
        if not (0.0 < a1 <= 1.0 and 0.0 < a2 <= 1.0):
            raise ConfigError(f"{key}: event {n} sets alpha [{a1:g}, {a2:g}]; each must be in (0, 1]")
        t_ns = to_ns(t)
        if events and t_ns <= events[-1][0]:
            raise ConfigError(f"{key}: event {n} at t = {t:g} s is not after event {n - 1} "
                              f"({events[-1][0] * 1e-9:g} s); times must increase")
        if fault_ns >= 0 and t_ns < fault_ns:
            raise ConfigError(f"{key}: event {n} at t = {t:g} s is before fault_time "
                              f"{fault_ns * 1e-9:g} s; a sequence starts at its fault")
        events.append((t_ns, a1, a2))
    return tuple(events)


def step_fault(alpha_fault: Pair = (0.5, 0.7), fault_time: float = 4.0) -> FaultTimeline:
    """The paper's fault (eq. 6): alpha_fault from fault_time on (< 0: never)."""
    return timeline_from({"profile": "step", "fault_time": fault_time, "alpha_fault": alpha_fault})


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
        steps = ", ".join(f"{list((a1, a2))} at {t * 1e-9:g} s" for t, a1, a2 in timeline.events)
        return f"sequence of alpha {steps}"
    if timeline.profile == "bias":
        return f"bias {list(timeline.bias)} N m with alpha = {a} {at}"
    if timeline.profile == "stuck":
        joints = [f"joint{i + 1}" for i, s in enumerate(timeline.stuck_joints) if s]
        return f"{' and '.join(joints)} stuck (others alpha = {a}) {at}"
    return f"fault alpha = {a} {at}"


NO_FAULT = FaultTimeline(fault_time_ns=-1)
"""A timeline without a fault (what ``clear`` sets)."""


FaultChange = FaultTimeline | Pair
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
        self.override: Pair | None = None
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

    def applied(self, t_ns: int) -> tuple[Pair, Pair, tuple[bool, bool] | None]:
        """(alpha, bias, stuck or None) at ``t_ns``: the same as :meth:`alpha`, ``bias_at``, ``stuck_at``.

        In one call, with the healthy arm answered at once: the plant asks at every step.
        """
        timeline = self.timeline
        if not timeline.active(t_ns):
            return (HEALTHY if self.override is None else self.override), NO_BIAS, None
        stuck = timeline.stuck_at(t_ns)
        return self.alpha(t_ns), timeline.bias_at(t_ns), (stuck if stuck[0] or stuck[1] else None)

    def alpha(self, t_ns: int) -> Pair:
        """The effectiveness at ``t_ns`` (0 where stuck)."""
        stuck = self.timeline.stuck_at(t_ns)
        a = self.timeline.alpha(t_ns) if self.override is None else self.override
        return (0.0 if stuck[0] else a[0], 0.0 if stuck[1] else a[1])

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
    def restore(cls, state: Mapping[str, Any]) -> FaultState:
        """The state a :meth:`snapshot` describes."""
        def dec(d: Mapping[str, Any]) -> FaultChange:
            if "alpha" in d:
                return (float(d["alpha"][0]), float(d["alpha"][1]))
            return FaultTimeline.from_message(str(d["timeline"]), d["data"])
        timeline = dec(state["timeline"])
        assert isinstance(timeline, FaultTimeline)
        out = cls(timeline)
        o = state["override"]
        out.override = None if o is None else (float(o[0]), float(o[1]))
        latest = dec(state["latest"])
        assert isinstance(latest, FaultTimeline)
        out._latest = latest
        out._pending = [dec(c) for c in state["pending"]]
        return out


def replay(step_ns: Sequence[int] | np.ndarray, initial: FaultTimeline,
           changes: Sequence[tuple[int, FaultChange]]) -> np.ndarray:
    """Alpha at each step of a recorded run, shape (n, 2), by :class:`FaultState`'s rule.

    ``changes`` are (time received, change) in the order received; a change received at or
    before a step's time is in force at that step. (The analysis knows only when the recorder
    got a message, not which step the plant took it at: exact for a schedule sent before the
    run, to within a few steps for a change made at run time.)
    """
    state = FaultState(initial)
    out = np.ones((len(step_ns), 2))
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

    amplitude: tuple[float, float] = (0.0, 0.0)
    frequency: tuple[float, float] = (0.0, 0.0)
    phase: tuple[float, float] = (0.0, 0.0)
    noise_std: tuple[float, float] = (0.0, 0.0)
    seed: int = 0


class Disturbance:
    """Deterministic given its parameters: the noise stream restarts from ``seed``.

    One draw per *taken* step: :meth:`at` draws for a step only once, however often it is
    asked, and :meth:`commit` moves on to the next. A refused step (the plant kept its state)
    therefore retries with the same noise, and a plant reproduces the offline run exactly.
    """

    def __init__(self, params: DisturbanceParams) -> None:
        self.params = params
        self.noisy = any(s > 0.0 for s in params.noise_std)
        """True when noise is drawn: the generator then moves at every step."""
        self._rng = np.random.default_rng(params.seed)
        self._pending: tuple[float, float] | None = None

    def snapshot(self) -> dict[str, Any]:
        """The noise generator's position and a draw not yet used (JSON-able), for a resumed plant."""
        return {"generator": dict(self._rng.bit_generator.state),
                "pending": None if self._pending is None else list(self._pending)}

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue the noise stream from a :meth:`snapshot`."""
        self._rng.bit_generator.state = dict(state["generator"])
        pending = state["pending"]
        self._pending = None if pending is None else (float(pending[0]), float(pending[1]))

    def at(self, t: float) -> tuple[float, float]:
        """Disturbance torque for the step starting at time t (the same until :meth:`commit`)."""
        p = self.params
        d1 = p.amplitude[0] * math.sin(p.frequency[0] * t + p.phase[0])
        d2 = p.amplitude[1] * math.sin(p.frequency[1] * t + p.phase[1])
        if self.noisy:
            if self._pending is None:
                n1, n2 = self._rng.standard_normal(2)
                self._pending = (float(n1), float(n2))
            d1 += p.noise_std[0] * self._pending[0]
            d2 += p.noise_std[1] * self._pending[1]
        return d1, d2

    def commit(self) -> None:
        """The step was taken: the next :meth:`at` draws afresh."""
        self._pending = None
