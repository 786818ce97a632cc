"""Many scenarios at once: the pure core vectorised over a batch of runs.

Why. A campaign runs thousands of scenarios (gains, faults, model error, noise, seeds); one
:func:`~ftc_arm_ros.core.simulation.simulate` of the 10-s paper run costs about 0.14 s, almost
all of it Python overhead per step. :func:`simulate_batch` advances B runs together: every
quantity of the scalar core becomes an array over the batch axis ((B,) per joint, (2, B) per
pair of joints), and one Python loop over the steps moves all runs at once with numpy.

Equality guarantee. Each run's :attr:`BatchResult.report` equals
``result_report(simulate(scenario, controller), scenario.fault.fault_time)`` followed by
``detection_report(simulate(scenario, controller), scenario)`` (``detection_delay_s``,
``false_alarm``) for every key but ``exec_time_s`` (here the call's wall time divided by B) to a
relative 1e-9, the detection keys exactly (where the states are bit for bit, below)
(test/test_batch.py checks it on a seeded random sample: the six laws, ftc_rls's settings among
them, the six fault profiles, model error, sensor and disturbance noise, torque limits, two step
sizes, three detector tunings). In practice it is
closer: the arm model, RK4, the fault timeline, the reference, the disturbance, the noise and
every law repeat the scalar arithmetic operation for operation, with the scalar's grouping
(numpy's float64 ufuncs are the IEEE operations Python's floats use, and on this platform
np.sin, np.cos and np.power give the bits of math.sin, math.cos and ``**``; ftc_rls's exp and
expm1 of dt are math's own, per run), so the states are
the scalar ones bit for bit, and so are the peaks and settling times; only the means (RMSE,
MAE) move in their last bits, summed segment by segment rather than in numpy's order.

Fault detection. Each group runs :class:`~ftc_arm_ros.core.detector.FaultDetector` over its B
runs inside the step loop, one detector per distinct ``scenario.detector.params`` (usually one),
each run's lane with its own ``scenario.detector.arm``. At step k it takes what ``detect_trace``
takes from the scalar trace: t_ns = round(k dt 1e9), the measured state the law sees (true
state plus sensor noise) and, from k = 1 on, the command of step k - 1 (given before the law
runs again). The detector is elementwise over its batch, so a lane computes the floats of a
detector of that run alone, and the states and commands are the scalar ones bit for bit:
the detection times are the scalar ones, exactly. Each run's fault onsets (per actuator, the
first sample with alpha != 1, a bias or stuck) are read off the segments' timeline arrays, and
``detection_metrics`` scores the detections against the run's own ``scenario.fault`` on those
samples, the only ones its result depends on (scoring every sample again in Python would
cost ~10 ms per 10-s run, more than the batch itself). :attr:`BatchResult.detected_at_s` and
:attr:`BatchResult.fault_onset_s` keep the times it scored. A detector that cannot run at a
run's dt (what ``FaultDetector`` refuses: a filter above the Nyquist frequency) is a
:class:`ConfigError` before anything runs, as ``detection_report`` raises for it.

Stops. A run the scalar core stops with :class:`~ftc_arm_ros.core.errors.SimulationError` (a
non-finite command or state: diverged; a command beyond the plant's ``max_command``: unsafe)
gets the same stop time and the same message, and is frozen: reset to its initial state and its
law's start, its lanes ignored from then on, so it cannot poison the others, which carry on.
A stopped run has no report, hence no detection keys (``detected_at_s`` and ``fault_onset_s``
None too): the scalar core has no trace for it either. Its detector lane goes on with what the
frozen run feeds it (finite inputs, so nothing is refused; a lane whose sums went to inf or NaN
keeps them to itself, the detector being elementwise) and is ignored.

Noise. Each run has its own generators, seeded as the scalar ones. The scalar sensor draws 4
standard normals per step, the disturbance 2 per step (the last, untaken sample included); numpy's
Generator fills an array of shape (m, w) with the numbers of m draws of w, so each stream is
drawn ahead, a block of steps at a time (a test checks that assumption).

Memory. Nothing of size B x N is kept. The inputs that do not depend on the state (reference,
disturbance, fault timeline, noise) are computed for a segment of steps at a time
(``SEGMENT_LANE_STEPS`` run-steps, small enough to stay in cache), the states and estimates of a
segment are reduced at once into the sums ``metrics.report`` needs, noise is drawn
``NOISE_LANE_STEPS`` run-steps ahead, and runs are advanced ``chunk`` at a time: a batch of 1,000
noisy 10-s runs peaks at about 30 MB above the interpreter, whatever the number of steps (the
fault detector's state and temporaries add about 1.5 MB).

Restrictions. Runs of one call may differ in any parameter the schema allows, ``dt`` and
``duration`` included: runs are grouped by (dt, number of steps) and each group runs on its own.
One control law per call. A run whose metrics the scalar core cannot compute (a fault after the
end of the run: no post-fault window) gets ``report`` None and the MetricsError's message as
``reason``. A ramp longer than 2^53 ns (104 days) would round its fraction differently. Where
ftc_rls's scalar fit divides by zero (a forgetting factor exp(-dt / T) that underflows, T below
dt / 745; a weight below 1e-320; a zero denominator of its gain) the scalar run stops there on
"float division by zero", the batch one goes on in inf and NaN (and stops later, if at all). The
states are bit for bit the scalar ones only where numpy's sin/cos/pow are the platform libm's
(here, x86-64 without AVX-512; numpy's own AVX-512 ones differ by an ulp now and then).

Speed (10-s paper run, same process, side by side, a loaded 2-core machine; before the detector
was added): per run about 30-55x
cheaper than ``simulate`` for a batch of 1,000 (ftc 31-38x), 40-45x for 2,000, and only 8-11x
for 100, where numpy's per-call overhead dominates. Of the rest, half is libm's sin and cos: 16
evaluations per run and step for RK4 (4 more for the model-based laws when the sensor is noisy,
4 more for ftc_rls's torque balance at the midpoint state), about 15 ns each. ftc_rls costs about
1.3x ftc per run at 1,000 (its fit and that balance). Going further needs a compiled kernel with
a vectorised libm (numba with SVML, a C extension with SLEEF), at ulp-level rather than bit-level
equality. The fault detector adds about 3 ms per 10-s run at B = 1,000 (0.3 us per run and step,
all of it its own arithmetic on (B, 2, 5) and, while learning, (B, 2, 5, 5) arrays; alone it
costs the same): 1.3-1.5x the engine without it, side by side (ftc, ``ftc_arm_ros.bench.batch``:
7-8 ms per run before, 10-12 after, on that machine).
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, NamedTuple, Protocol, cast

import numpy as np
from numpy.typing import NDArray

from .arm import ArmModel, ArmParams
from .config import ControllerConfig, Scenario
from .detector import DetectorParams, FaultDetector, check_sample_period, detection_metrics
from .errors import ConfigError
from .faults import PROFILES, FaultTimeline
from .metrics import TIME_SLACK, EstimationMetrics, TrackingMetrics, estimation_metrics, tracking_metrics
from .params import CONTROLLER_NAMES
from .types import FloatArray

BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

DEFAULT_CHUNK = 2048
"""Runs advanced together at most: past about a thousand, numpy's per-call overhead no longer dominates."""
SEGMENT_LANE_STEPS = 1 << 15
"""Runs x steps whose state-independent inputs are computed at once (small enough to stay in cache)."""
NOISE_LANE_STEPS = 1 << 18
"""Runs x steps of noise drawn at once (2 MB per number drawn per step)."""

SS_WINDOW = float(inspect.signature(tracking_metrics).parameters["ss_window"].default)
MAE_WINDOW = float(inspect.signature(estimation_metrics).parameters["mae_window"].default)
BAND = float(inspect.signature(estimation_metrics).parameters["band"].default)
"""The windows and band ``metrics.report`` uses (its functions' defaults)."""


@dataclass(frozen=True)
class BatchResult:
    """One run of a batch: its metrics, or why it stopped."""

    controller: str
    report: dict[str, Any] | None
    """``result_report(simulate(s, controller), s.fault.fault_time)`` and then the keys of
    ``detection_report(simulate(s, controller), s)``, with ``exec_time_s`` the batch's wall time
    divided by B; None for a run that stopped or whose metrics are undefined."""
    diverged: bool
    """The scalar core raises :class:`SimulationError` for this run (non-finite state or unsafe command)."""
    stopped_at_s: float | None
    """Sim time at which it stopped (the error's ``at``), None if it ran to the end."""
    reason: str = ""
    """The scalar error's message (or the metrics error's); empty if all is well."""
    unsafe: bool = False
    """It stopped on a command beyond the plant's ``max_command`` (the error's ``unsafe``)."""
    detected_at_s: list[float | None] | None = None
    """Per actuator, when the run's fault detector raised its error (s; None: never), for a run
    with a ``report``; None otherwise (or from an engine that does not say)."""
    fault_onset_s: list[float | None] | None = None
    """Per actuator, the first sample at which the fault timeline makes it unhealthy (s; None:
    never within the run), what ``detection_delay_s`` counts from; None as ``detected_at_s``."""


# --- columns of per-run parameters ----------------------------------------------------------


def _column(values: Sequence[float]) -> FloatArray:
    """One float per run, shape (B,)."""
    return np.array(values, dtype=np.float64).reshape(-1)


def _pairs(values: Sequence[Sequence[float]]) -> FloatArray:
    """One pair per run as shape (2, B): row i is joint i."""
    return np.ascontiguousarray(np.array(values, dtype=np.float64).reshape(-1, 2).T)


def _no_limit(limits: FloatArray) -> FloatArray:
    """A limit of 0 (none) as +inf, so that clipping to it changes nothing."""
    return np.where(limits > 0.0, limits, np.inf)


# --- the arm model (core/arm.py), vectorised -------------------------------------------------


class Trig(NamedTuple):
    """What the arm model needs of the angles: cos q1, cos q2 (rows of ``cos``), sin q2, cos(q1 + q2)."""

    cos: FloatArray
    sin2: FloatArray
    cos12: FloatArray


def trig_of(q: FloatArray) -> Trig:
    """The trig functions of joint angles ``q`` (2, B)."""
    return Trig(np.cos(q), np.sin(q[1]), np.cos(q[0] + q[1]))


class Terms(NamedTuple):
    """M, C qdot and G of :meth:`ArmModel.terms` for B states, as pairs for ``M r = diag * r + m12 * r[::-1]``."""

    diag: FloatArray
    """(2, B): M11, M22."""
    m12: FloatArray
    """(B,): M12 = M21."""
    cq: FloatArray
    """(2, B): C qdot."""
    g: FloatArray
    """(2, B): G."""

    def times(self, r: FloatArray) -> FloatArray:
        """M r (2, B): M11 r1 + M12 r2 and M12 r1 + M22 r2, each the scalar's sum of two products."""
        out = self.diag * r
        out += self.m12 * r[::-1]
        return out


class BatchArm:
    """:class:`~ftc_arm_ros.core.arm.ArmModel` for B arms: the same folded constants and the same operations.

    Pairs of joints are (2, B) arrays; numpy's call overhead, not the arithmetic, is the cost
    at a thousand runs, so the code below works on pairs and in place where the scalar
    formulas allow it without changing a single rounding (a + b = b + a and -(x y) = (-x) y
    exactly in IEEE arithmetic; the grouping of every sum and product is the scalar's).
    """

    def __init__(self, params: Sequence[ArmParams]) -> None:
        models = [ArmModel(p) for p in params]
        # The scalar model's own constants (one source of truth for the model).
        self.a = _column([m._a for m in models])
        self.b = _column([m._b for m in models])
        self.d = _column([m._d for m in models])
        self.h = _column([m._h for m in models])
        self.g1 = _column([m._g1 for m in models])
        self.g2 = _column([m._g2 for m in models])
        self.half_b = 0.5 * self.b  # the scalar's 0.5 * self._b * c2 is (0.5 * b) * c2
        self.size = len(models)
        # M11 = a + b c2 and M12 = d + (b/2) c2 as one pair; M22 = d
        self._mass_coef = np.vstack([self.b, self.half_b])
        self._mass_base = np.vstack([self.a, self.d])
        # work space of acceleration(): rows M22, M11, M12 (M22 fixed), the right-hand side r
        self._mass = np.empty((3, self.size))
        self._mass[0] = self.d
        self._m22_m11, self._m11_m12 = self._mass[0:2], self._mass[1:3]
        self._m11, self._m12 = self._mass[1], self._mass[2]
        self._r = np.empty((2, self.size))
        self._r1, self._r2, self._r_swapped = self._r[0], self._r[1], self._r[::-1]
        self._w = np.empty(self.size)

    def terms(self, tr: Trig, v: FloatArray) -> Terms:
        """M, C qdot and G at angles with trig ``tr`` and velocities ``v`` (2, B)."""
        c2 = tr.cos[1]
        diag = np.empty((2, self.size))
        np.multiply(self.b, c2, out=diag[0])
        diag[0] += self.a  # M11 = a + b c2
        diag[1] = self.d  # M22
        m12 = self.half_b * c2
        m12 += self.d
        hv = (self.h * tr.sin2) * v  # hs v1, hs v2
        w = 2.0 * v[0]
        w += v[1]  # 2 v1 + v2
        cq = np.empty((2, self.size))
        np.multiply(hv[1], w, out=cq[0])
        np.negative(cq[0], out=cq[0])  # -hs v2 (2 v1 + v2)
        np.multiply(hv[0], v[0], out=cq[1])  # hs v1 v1
        g = np.empty((2, self.size))
        np.multiply(self.g2, tr.cos12, out=g[1])  # g12 = G2
        np.multiply(self.g1, tr.cos[0], out=g[0])
        g[0] += g[1]  # G1 = g1 cos q1 + g12
        return Terms(diag, m12, cq, g)

    def acceleration(self, q: FloatArray, v: FloatArray, tau: FloatArray, tr: Trig | None = None,
                     out: FloatArray | None = None) -> FloatArray:
        """Qddot (2, B) = M^-1 (tau - C qdot - G) by Cramer's rule; ``tr``: the trig of ``q`` if known."""
        if tr is None:
            tr = trig_of(q)
        np.multiply(self._mass_coef, tr.cos[1], out=self._m11_m12)
        self._m11_m12 += self._mass_base  # M11, M12
        hs = self.h * tr.sin2
        g12 = self.g2 * tr.cos12
        hv = hs * v  # hs v1, hs v2
        w = np.multiply(2.0, v[0], out=self._w)
        w += v[1]  # 2 v1 + v2
        r1, r2 = self._r1, self._r2
        np.multiply(hv[1], w, out=r1)
        r1 += tau[0]  # r1 = tau1 + hs v2 (2 v1 + v2) ...
        r1 -= self.g1 * tr.cos[0]  # ... - g1 cos q1 ...
        np.multiply(hv[0], v[0], out=r2)
        np.subtract(tau[1], r2, out=r2)  # r2 = tau2 - hs v1 v1 ...
        self._r -= g12  # ... - g12, both
        m12 = self._m12
        det = self._m11 * self.d
        det -= m12 * m12
        out = np.multiply(self._m22_m11, self._r, out=out)  # M22 r1, M11 r2
        out -= m12 * self._r_swapped  # - M12 r2, - M12 r1
        out /= det
        return out

    def rk4_step(self, x: FloatArray, tau: FloatArray, dt: float, tr: Trig | None = None) -> FloatArray:
        """One classical RK4 step of states ``x`` (4, B) with the torque held; ``tr``: the trig of x's angles.

        On the state as a whole: with f_i = (velocity, acceleration) of stage i, stage i + 1
        starts at x + h f_i, which is the scalar's (q + h v, v + h a1), (q + h k2q, v + h a2), ...
        """
        h = 0.5 * dt
        acc = self.acceleration
        f1 = np.empty_like(x)
        f1[0:2] = x[2:4]
        acc(x[0:2], x[2:4], tau, tr, out=f1[2:4])
        x2 = h * f1
        x2 += x  # q + h v, k2q = v + h a1
        f2 = np.empty_like(x)
        f2[0:2] = x2[2:4]
        acc(x2[0:2], x2[2:4], tau, out=f2[2:4])
        x3 = h * f2
        x3 += x  # q + h k2q, k3q
        f3 = np.empty_like(x)
        f3[0:2] = x3[2:4]
        acc(x3[0:2], x3[2:4], tau, out=f3[2:4])
        x4 = dt * f3
        x4 += x  # q + dt k3q, k4q
        f4 = np.empty_like(x)
        f4[0:2] = x4[2:4]
        acc(x4[0:2], x4[2:4], tau, out=f4[2:4])
        step = f2 + f3
        step *= 2.0
        step += f1
        step += f4  # f1 + 2 (f2 + f3) + f4
        step *= dt / 6.0
        step += x
        return step


# --- the fault timeline (core/faults.py), vectorised -----------------------------------------


class BatchTimeline:
    """B :class:`~ftc_arm_ros.core.faults.FaultTimeline` evaluated on a grid of times, profile by profile.

    Each method takes whole-nanosecond times ``t_ns`` (S,) and returns (S, 2, B): row s is what
    the scalar method returns for every run at ``t_ns[s]`` (test/test_batch.py checks it).
    """

    def __init__(self, timelines: Sequence[FaultTimeline]) -> None:
        self.size = len(timelines)
        self.profile = np.array([PROFILES.index(tl.profile) for tl in timelines], dtype=np.int64)
        self.fault_ns = np.array([tl.fault_time_ns for tl in timelines], dtype=np.int64)
        self.alpha_fault = _pairs([tl.alpha_fault for tl in timelines])
        # a profile's own values; 1 where unused, so that no lane divides by 0
        self.ramp_ns = np.array([max(tl.ramp_duration_ns, 1) for tl in timelines], dtype=np.int64)
        self.period_ns = np.array([max(tl.period_ns, 1) for tl in timelines], dtype=np.int64)
        self.on_ns = np.array([tl.on_ns for tl in timelines], dtype=np.int64)
        self.bias_value = _pairs([tl.bias for tl in timelines])
        self.stuck_joints = _pairs([tuple(float(s) for s in tl.stuck_joints) for tl in timelines]) > 0.0
        width = max((len(tl.events) for tl in timelines), default=0)
        self.event_ns = np.full((self.size, max(width, 1)), np.iinfo(np.int64).max, dtype=np.int64)
        self.event_alpha = np.ones((2, self.size, max(width, 1)))
        for i, tl in enumerate(timelines):
            for e, (t_e, a1, a2) in enumerate(tl.events):
                self.event_ns[i, e] = t_e
                self.event_alpha[:, i, e] = (a1, a2)
        self.lanes = {p: np.flatnonzero(self.profile == PROFILES.index(p)) for p in PROFILES}
        self.has_bias = self.lanes["bias"].size > 0
        self.has_stuck = self.lanes["stuck"].size > 0

    def active(self, t_ns: IntArray) -> BoolArray:
        """(S, B): from the first instant t >= fault_time on (never without a fault)."""
        return (self.fault_ns >= 0) & (t_ns[:, None] >= self.fault_ns)

    def alpha(self, t_ns: IntArray) -> FloatArray:
        """The true effectiveness (0 for a stuck actuator), (S, 2, B)."""
        steps = t_ns.size
        out = np.empty((steps, 2, self.size))
        active = self.active(t_ns)
        since = t_ns[:, None] - self.fault_ns
        for profile, lanes in self.lanes.items():
            if lanes.size == 0:
                continue
            sel: slice | IntArray = slice(None) if lanes.size == self.size else lanes  # a view when all lanes
            af = self.alpha_fault[:, sel]
            a: FloatArray
            if profile == "ramp":
                frac = np.minimum(since[:, sel] / self.ramp_ns[sel], 1.0)
                a = 1.0 + (af - 1.0) * frac[:, None, :]
            elif profile == "intermittent":
                on = since[:, sel] % self.period_ns[sel] < self.on_ns[sel]
                a = np.where(on[:, None, :], af, 1.0)
            elif profile == "sequence":
                taken = (self.event_ns[sel] <= t_ns[:, None, None]).sum(axis=2)  # events at or before t
                latest = self.event_alpha[:, sel, :][:, np.arange(lanes.size), np.maximum(taken - 1, 0)]
                a = np.where(taken[:, None, :] > 0, latest.transpose(1, 0, 2), 1.0)
            else:  # step, bias, stuck: alpha_fault from the fault on
                a = af
            if profile == "stuck":
                a = np.where(self.stuck_joints[:, sel], 0.0, a)
            out[:, :, sel] = np.where(active[:, sel][:, None, :], a, 1.0)
        return out

    def bias_at(self, t_ns: IntArray) -> FloatArray:
        """The torque bias b(t) in N m, (S, 2, B)."""
        on = self.active(t_ns) & (self.profile == PROFILES.index("bias"))
        return np.where(on[:, None, :], self.bias_value, 0.0)

    def stuck_at(self, t_ns: IntArray) -> BoolArray:
        """Which actuators are stuck, (S, 2, B)."""
        on = self.active(t_ns) & (self.profile == PROFILES.index("stuck"))
        return np.asarray(on[:, None, :] & self.stuck_joints, dtype=np.bool_)


def to_ns(t: FloatArray) -> IntArray:
    """:func:`ftc_arm_ros.core.stamps.to_ns` of an array: round half to even, as Python's round."""
    return np.rint(t * 1e9).astype(np.int64)


# --- the state-independent inputs, a segment of steps at a time ------------------------------


class _Sines:
    """sin and cos of frequency * t + phase for (2, B) pairs, each distinct pair computed once."""

    def __init__(self, frequency: FloatArray, phase: FloatArray) -> None:
        keys = np.stack([frequency.ravel(), phase.ravel()], axis=1)
        _, first, inverse = np.unique(keys.view(np.int64), axis=0, return_index=True, return_inverse=True)
        self.shape = frequency.shape
        self.frequency = frequency.ravel()[first]
        self.phase = phase.ravel()[first]
        self.inverse: IntArray | None = None if first.size == keys.shape[0] and np.all(first == np.arange(first.size)) \
            else inverse.reshape(-1)

    def _spread(self, values: FloatArray) -> FloatArray:
        if self.inverse is not None:
            values = np.take(values, self.inverse, axis=1)
        return values.reshape(values.shape[0], *self.shape)

    def sin_cos(self, t: FloatArray, want_cos: bool) -> tuple[FloatArray, FloatArray | None]:
        """(S, 2, B) sin and (if ``want_cos``) cos at times ``t`` (S,)."""
        arg = self.frequency * t[:, None] + self.phase  # w t + phase, as the scalar groups it
        return self._spread(np.sin(arg)), self._spread(np.cos(arg)) if want_cos else None


class Segment(NamedTuple):
    """The inputs of steps k0 .. k0 + S - 1 that do not depend on the state, each (S, ..., B)."""

    q_ref: FloatArray
    qdot_ref: FloatArray
    qddot_ref: FloatArray
    disturbance: FloatArray
    alpha: FloatArray
    compensation: FloatArray
    """alpha, 1 where stuck: what the FC laws divide by (FaultTimeline.compensation)."""
    bias: FloatArray | None
    stuck: BoolArray | None
    sensor_noise: FloatArray | None
    """What the sensor adds to the true state (S, 4, B); -0.0 (adds nothing) on noise-free runs."""
    t_ns: IntArray
    """(S,): the samples' whole-ns times, round(k dt 1e9) (what the timeline and the detector use)."""


class _NoiseStream:
    """Standard normals of several runs' generators, ``width`` per step, in order, drawn a block at a time.

    Numpy's Generator gives the same numbers for one draw of shape (m, width) as for m draws of
    ``width`` (test/test_batch.py checks it), so drawing ahead changes nothing.
    """

    def __init__(self, seeds: Sequence[int], width: int, scale: FloatArray, steps: int) -> None:
        self.generators = [np.random.default_rng(seed) for seed in seeds]
        self.width = width
        self.scale = scale  # (width, G)
        self.block = max(1, min(steps, NOISE_LANE_STEPS // max(1, len(seeds))))
        self._buffer = np.empty((len(seeds), self.block, width))  # generator, step, number
        self._at = self.block  # used up: the first take draws

    def take(self, steps: int) -> FloatArray:
        """The next ``steps`` draws times the scale, shape (steps, width, G)."""
        parts = []
        while steps > 0:
            if self._at == self.block:  # draw the next block of every stream in place
                for i, rng in enumerate(self.generators):
                    rng.standard_normal((self.block, self.width), out=self._buffer[i])
                self._at = 0
            m = min(steps, self.block - self._at)
            parts.append(self.scale * self._buffer[:, self._at:self._at + m].transpose(1, 2, 0))
            self._at += m
            steps -= m
        return parts[0] if len(parts) == 1 else np.concatenate(parts)


class _Inputs:
    """Reference, disturbance, fault timeline and noise of B runs, segment by segment."""

    def __init__(self, scenarios: Sequence[Scenario], dt: float, steps: int) -> None:
        self.dt = dt
        traj = [s.trajectory for s in scenarios]
        amplitude = _pairs([tr.amplitude for tr in traj])
        frequency = _pairs([tr.frequency for tr in traj])
        self.offset = _pairs([tr.offset for tr in traj])
        self.amplitude = amplitude
        self.amp_w = amplitude * frequency  # a w c: (a w) c
        self.amp_ww = -amplitude * frequency * frequency  # -a w w s: ((-a) w w) s
        self.reference = _Sines(frequency, _pairs([tr.phase for tr in traj]))
        dist = [s.plant.disturbance for s in scenarios]
        self.dist_amplitude = _pairs([p.amplitude for p in dist])
        self.dist = _Sines(_pairs([p.frequency for p in dist]), _pairs([p.phase for p in dist]))
        self.dist_noisy = np.flatnonzero([any(v > 0.0 for v in p.noise_std) for p in dist])
        self.dist_noise = _NoiseStream([dist[i].seed for i in self.dist_noisy], 2,
                                       _pairs([p.noise_std for p in dist])[:, self.dist_noisy], steps + 1)
        sensor = [s.plant.sensor_noise for s in scenarios]
        self.sensor_noisy = np.flatnonzero([p.noisy for p in sensor])
        std = np.vstack([_pairs([p.position_std for p in sensor]), _pairs([p.velocity_std for p in sensor])])
        self.sensor_noise = _NoiseStream([sensor[i].seed for i in self.sensor_noisy], 4,
                                         std[:, self.sensor_noisy], steps + 1)
        self.timeline = BatchTimeline([s.fault for s in scenarios])
        self.size = len(scenarios)

    def segment(self, k0: int, k1: int) -> Segment:
        """The inputs of steps k0 .. k1 - 1."""
        t = np.arange(k0, k1, dtype=np.float64) * self.dt  # k dt, as the scalar loop
        t_ns = to_ns(t)
        s, c = self.reference.sin_cos(t, want_cos=True)
        assert c is not None
        ds, _ = self.dist.sin_cos(t, want_cos=False)
        disturbance = self.dist_amplitude * ds
        if self.dist_noisy.size:
            lanes = self.dist_noisy
            disturbance[:, :, lanes] += self.dist_noise.take(k1 - k0)
        noise: FloatArray | None = None
        if self.sensor_noisy.size:
            noise = np.full((k1 - k0, 4, self.size), -0.0)
            noise[:, :, self.sensor_noisy] = self.sensor_noise.take(k1 - k0)
        tl = self.timeline
        alpha = tl.alpha(t_ns)
        return Segment(
            q_ref=self.offset + self.amplitude * s,
            qdot_ref=self.amp_w * c,
            qddot_ref=self.amp_ww * s,
            disturbance=disturbance,
            alpha=alpha,
            compensation=np.where(alpha > 0.0, alpha, 1.0) if tl.has_stuck else alpha,  # only stuck is 0
            bias=tl.bias_at(t_ns) if tl.has_bias else None,
            stuck=tl.stuck_at(t_ns) if tl.has_stuck else None,
            sensor_noise=noise,
            t_ns=t_ns,
        )


# --- the control laws (core/controllers.py, core/comparison.py), vectorised ------------------


class Sample(NamedTuple):
    """What a law sees at one step besides the measured state: all (2, B) but the times."""

    t: float
    dt: float
    """Time since the previous sample (0 at the first)."""
    q_ref: FloatArray
    qdot_ref: FloatArray
    qddot_ref: FloatArray
    compensation: FloatArray
    """The known fault's alpha, 1 where stuck (what the FC laws divide by)."""


class BatchLaw(Protocol):
    """A control law for B runs: :class:`~ftc_arm_ros.core.controllers.ControlLaw` over the batch axis."""

    name: str
    uses_model: bool
    """It evaluates the arm model at the measured state (and takes that state's :class:`Trig`)."""

    @property
    def alpha_hat(self) -> FloatArray:
        """The effectiveness the law assumes at its latest sample, (2, B)."""
        ...

    def command(self, q: FloatArray, v: FloatArray, ref: Sample, tr: Trig | None) -> FloatArray:
        """Commanded torques u (2, B) for the measured angles ``q`` and velocities ``v``."""
        ...

    def reset(self, lanes: BoolArray) -> None:
        """Forget the internal state of the runs ``lanes`` (they stopped)."""
        ...


class BatchCtc:
    """:class:`~ftc_arm_ros.core.controllers.CtcController`: u = tau_des."""

    name = "ctc"
    uses_model = True

    def __init__(self, configs: Sequence[ControllerConfig]) -> None:
        self.model = BatchArm([c.arm for c in configs])
        self.lam = _pairs([c.gains.lam for c in configs])
        self.ks = _pairs([c.gains.ks for c in configs])
        self._ones = np.ones((2, len(configs)))

    @property
    def alpha_hat(self) -> FloatArray:
        """Always 1."""
        return self._ones

    def desired_torque(self, q: FloatArray, v: FloatArray, ref: Sample, tr: Trig) -> tuple[FloatArray, FloatArray]:
        """tau_des (eq. 10-11) and the filtered error s (eq. 8), each (2, B)."""
        de = v - ref.qdot_ref
        s = self.lam * (q - ref.q_ref)
        s += de  # de + lam e
        r = ref.qddot_ref - self.lam * de
        m = self.model.terms(tr, v)
        tau = m.times(r)
        tau += m.cq
        tau += m.g
        tau -= self.ks * s  # M r + C qdot + G - Ks s
        return tau, s

    def command(self, q: FloatArray, v: FloatArray, ref: Sample, tr: Trig | None) -> FloatArray:
        """The command u = tau_des."""
        assert tr is not None
        return self.desired_torque(q, v, ref, tr)[0]

    def reset(self, lanes: BoolArray) -> None:
        """No internal state."""


class BatchFtc(BatchCtc):
    """:class:`~ftc_arm_ros.core.controllers.FtcController`: the sqrt update of alpha_hat, projection, anti-windup."""

    name = "ftc"

    def __init__(self, configs: Sequence[ControllerConfig]) -> None:
        super().__init__(configs)
        self.gamma = _pairs([c.adaptation.gamma for c in configs])
        bounds = _pairs([c.adaptation.bounds for c in configs])
        self.lo, self.hi = bounds[0], bounds[1]
        self.lo2 = self.lo * self.lo
        self.initial = _pairs([c.adaptation.initial for c in configs])
        self.limit = _no_limit(_pairs([c.torque_limit for c in configs]))
        self.limited = bool(np.isfinite(self.limit).any())
        self._alpha = self.initial.copy()

    @property
    def alpha_hat(self) -> FloatArray:
        """Current estimate (2, B)."""
        return self._alpha

    def command(self, q: FloatArray, v: FloatArray, ref: Sample, tr: Trig | None) -> FloatArray:
        """alpha_k = sqrt(alpha_{k-1}^2 + 2 dt gamma s tau_des) projected; u = tau_des / alpha_k."""
        assert tr is not None
        tau, s = self.desired_torque(q, v, ref, tr)
        old = self._alpha
        w = ref.dt * self.gamma * tau * s
        sq = old * old + 2.0 * w
        new = np.where(sq <= self.lo2, self.lo, np.minimum(np.sqrt(sq), self.hi))  # _adapt
        u: FloatArray = tau / new
        if self.limited:  # _limited: beyond the limit, keep the old estimate and clip
            over = np.abs(u) > self.limit
            if over.any():
                new = np.where(over, old, new)
                u = np.where(over, np.copysign(np.minimum(np.abs(tau / old), self.limit), u), u)
        self._alpha = new
        return u

    def reset(self, lanes: BoolArray) -> None:
        """Back to ``adaptation.initial``."""
        self._alpha[:, lanes] = self.initial[:, lanes]


class BatchPidFc:
    """:class:`~ftc_arm_ros.core.comparison.PidFcController`: PID, divided by the known alpha from t_f on."""

    name = "pid_fc"
    uses_model = False

    def __init__(self, configs: Sequence[ControllerConfig]) -> None:
        self.kp = _pairs([c.pid.kp for c in configs])
        self.ki = _pairs([c.pid.ki for c in configs])
        self.kd = _pairs([c.pid.kd for c in configs])
        self._integral = np.zeros((2, len(configs)))
        self._alpha_hat = np.ones((2, len(configs)))

    @property
    def alpha_hat(self) -> FloatArray:
        """The known fault's compensation at the latest sample."""
        return self._alpha_hat

    def pid(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """u_pid (advances the integral over the time since the last sample)."""
        e = q - ref.q_ref
        self._integral = self._integral + e * ref.dt
        return -(self.kp * e + self.ki * self._integral + self.kd * (v - ref.qdot_ref))

    def command(self, q: FloatArray, v: FloatArray, ref: Sample, tr: Trig | None) -> FloatArray:
        """The command u = u_pid / alpha_f."""
        u = self.pid(q, v, ref)
        self._alpha_hat = ref.compensation
        return u / ref.compensation

    def reset(self, lanes: BoolArray) -> None:
        """Forget the integral."""
        self._integral[:, lanes] = 0.0


class BatchMracPid(BatchPidFc):
    """:class:`~ftc_arm_ros.core.comparison.MracPidController`: theta o u_pid, reference model, projection."""

    name = "mrac_pid"

    def __init__(self, configs: Sequence[ControllerConfig]) -> None:
        super().__init__(configs)
        self.lam = _pairs([c.mrac.lam for c in configs])
        self.gamma = _pairs([c.mrac.gamma for c in configs])
        self.theta_max = _column([c.mrac.theta_max for c in configs])
        w = _column([c.mrac.model_frequency for c in configs])
        self.two_w, self.w_w = 2.0 * w, w * w  # 2.0 * w * (.) and w * w * (.) as the scalar groups them
        self.limit = _no_limit(_pairs([c.torque_limit for c in configs]))
        self.limited = bool(np.isfinite(self.limit).any())
        self._theta = np.ones((2, len(configs)))
        self._model: FloatArray | None = None  # (4, B): q_m, qdot_m

    @property
    def alpha_hat(self) -> FloatArray:
        """1/theta."""
        return np.asarray(1.0 / self._theta, dtype=np.float64)

    def command(self, q: FloatArray, v: FloatArray, ref: Sample, tr: Trig | None) -> FloatArray:
        """The command u = theta o u_pid, theta first updated over the time since the last sample."""
        u = self.pid(q, v, ref)
        dt = ref.dt
        if self._model is None:  # the model starts at the measured state
            self._model = np.concatenate([q, v])
        else:
            qm, vm = self._model[0:2], self._model[2:4]
            am = ref.qddot_ref + self.two_w * (ref.qdot_ref - vm) + self.w_w * (ref.q_ref - qm)
            vm = vm + dt * am
            self._model = np.concatenate([qm + dt * vm, vm])
        qm, vm = self._model[0:2], self._model[2:4]
        s = (v - vm) + self.lam * (q - qm)
        old = self._theta
        new = np.minimum(np.maximum(old - dt * self.gamma * s * u, 1.0), self.theta_max)
        out = new * u
        if self.limited:  # anti-windup: a command beyond the limit keeps theta and is clipped
            over = np.abs(out) > self.limit
            if over.any():
                new = np.where(over, old, new)
                out = np.where(over, np.maximum(-self.limit, np.minimum(self.limit, old * u)), out)
        self._theta = new
        return out

    def reset(self, lanes: BoolArray) -> None:
        """Back to theta = 1, the model re-started at the state."""
        super().reset(lanes)
        self._theta[:, lanes] = 1.0
        if self._model is not None:
            self._model[:, lanes] = 0.0


class BatchFtsmcFc:
    """:class:`~ftc_arm_ros.core.comparison.FtsmcFcController`: fast terminal sliding mode, fault-compensated."""

    name = "ftsmc_fc"
    uses_model = True

    def __init__(self, configs: Sequence[ControllerConfig]) -> None:
        self.model = BatchArm([c.arm for c in configs])
        self.lam = _pairs([c.ftsmc.lam for c in configs])
        self.k1 = _pairs([c.ftsmc.k1 for c in configs])
        self.k2 = _pairs([c.ftsmc.k2 for c in configs])
        self.power = _column([c.ftsmc.power for c in configs])
        self.boundary = _column([c.ftsmc.boundary for c in configs])
        self._alpha_hat = np.ones((2, len(configs)))

    @property
    def alpha_hat(self) -> FloatArray:
        """The known fault's compensation at the latest sample."""
        return self._alpha_hat

    def command(self, q: FloatArray, v: FloatArray, ref: Sample, tr: Trig | None) -> FloatArray:
        """The command u = [M (qddot_d - Lambda edot - reach(sigma)) + C qdot + G] / alpha_f."""
        assert tr is not None
        de = v - ref.qdot_ref
        sigma = de + self.lam * (q - ref.q_ref)
        sat = np.minimum(np.maximum(sigma / self.boundary, -1.0), 1.0)
        reach = self.k1 * sigma + self.k2 * np.power(np.abs(sigma), self.power) * sat
        r = ref.qddot_ref - self.lam * de - reach
        m = self.model.terms(tr, v)
        u = m.times(r)
        u += m.cq
        u += m.g  # M r + C qdot + G
        self._alpha_hat = ref.compensation
        return u / ref.compensation

    def reset(self, lanes: BoolArray) -> None:
        """No state but the time base."""


class BatchFtcRls(BatchCtc):
    """:class:`~ftc_arm_ros.core.rls_ftc.RlsFtcController`: the reset least-squares fit, the integral, anti-windup.

    Both joints at once (the scalar's two ``_fit`` calls do not interact), and what the scalar
    updates alike stacked on a leading axis, since numpy's call overhead is the cost: the
    estimate [alpha, b] as (2, 2, B), the covariance [P_aa, P_ab, P_bb] as (3, 2, B), the
    filtered [y, u] as (4, B). The history the scalar keeps as None (no previous sample yet,
    filter not started) is the same for every run of a group, so it is one flag for all. The
    counters ``resets`` and ``frozen_steps`` change nothing downstream and no batch law reports
    its counters: not kept.
    """

    name = "ftc_rls"

    def __init__(self, configs: Sequence[ControllerConfig]) -> None:
        super().__init__(configs)
        rls = [c.rls for c in configs]
        bounds = _pairs([c.adaptation.bounds for c in configs])
        self.lo, self.hi = bounds[0], bounds[1]
        self.initial = _pairs([c.adaptation.initial for c in configs])
        self.limit = _no_limit(_pairs([c.torque_limit for c in configs]))
        self.limited = bool(np.isfinite(self.limit).any())
        self.ki = _pairs([r.integral_gain for r in rls])
        self.ratio = _column([r.reset_ratio for r in rls])
        self.floor = _column([r.reset_floor for r in rls])
        self.reset_steps = np.array([r.reset_steps for r in rls], dtype=np.int64)
        self._rls = rls
        size = len(configs)
        # the start covariance of both joints: diag(gamma_i, bias_variance)
        variance = np.vstack([_column([r.bias_variance for r in rls])] * 2)
        self.cov0 = np.stack([_pairs([c.adaptation.gamma for c in configs]), np.zeros((2, size)), variance])
        self.cov0_diag = self.cov0[0::2].copy()  # what the cap divides P_aa and P_bb by
        self.fits_bias = bool((variance > 0.0).all())  # else b's cap ratio is 0 where its variance is
        self._per_dt: dict[float, tuple[FloatArray, FloatArray, FloatArray]] = {}
        self._theta: FloatArray = np.stack([self.initial, np.zeros((2, size))])  # alpha_hat (projected), b_hat
        self._cov = self.cov0.copy()
        self._dhat = np.zeros((2, size))
        self._over = np.zeros((2, size), dtype=np.int64)
        self._prev: FloatArray | None = None  # (4, B): the last measured q, qdot
        self._u_prev = np.zeros((2, size))
        self._filtered: FloatArray | None = None  # (4, B): y_f, u_f

    @property
    def alpha_hat(self) -> FloatArray:
        """Current estimate (2, B)."""
        return cast(FloatArray, self._theta[0])

    def _step_constants(self, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The filter's beta, the forgetting factor and 1 / (weight dt) of each run, by math's expm1 and exp.

        Computed per run with the scalar's own functions (so the bits do not rest on numpy's
        exp, which has its own AVX-512 kernels) and kept per dt: t_k - t_{k-1} takes a dozen
        values over a run.
        """
        got = self._per_dt.get(dt)
        if got is None:
            wdt = [r.weight * dt for r in self._rls]
            got = (_column([-math.expm1(-r.bandwidth * dt) for r in self._rls]),
                   _column([math.exp(-dt / r.forgetting_time) for r in self._rls]),
                   _column([1.0 / w if w > 0.0 else math.inf for w in wdt]))  # 0: the scalar stops (docstring)
            self._per_dt[dt] = got
        return got

    def _observe(self, dt: float, x: FloatArray, beta: FloatArray) -> None:
        """Filter the torque the nominal arm received over the last step (at the midpoint state) and its command."""
        if self._prev is None:
            return
        mid = x + self._prev
        mid *= 0.5  # 0.5 (q + q_prev), 0.5 (qdot + qdot_prev)
        acc = (x[2:4] - self._prev[2:4]) / dt
        m = self.model.terms(trig_of(mid[0:2]), mid[2:4])
        raw = np.empty((4, x.shape[1]))
        y = raw[0:2]
        np.multiply(m.diag, acc, out=y)
        y += m.m12 * acc[::-1]  # M acc, as Terms.times
        y += m.cq
        y += m.g  # ... + C qdot + G at the midpoint
        raw[2:4] = self._u_prev
        if self._filtered is None:
            self._filtered = raw
            return
        raw -= self._filtered
        raw *= beta
        raw += self._filtered  # f + beta (raw - f)
        self._filtered = raw

    def _fit(self, forget: FloatArray, inv_wdt: FloatArray) -> None:
        """One least-squares update of [alpha, b] of both joints, with the reset, the cap of P and the projection."""
        assert self._filtered is not None
        y, phi = self._filtered[0:2], self._filtered[2:4]
        theta, cov = self._theta, self._cov
        error = y - theta[0] * phi
        error -= theta[1]  # y - a phi - b
        big = np.abs(error) > self.ratio * np.abs(phi) + self.floor
        over = np.where(big, self._over + 1, 0)
        self._over = over
        hit = over == self.reset_steps
        if hit.any():  # reset_steps samples in a row beyond the threshold: back to the start covariance
            cov = np.where(hit, self.cov0, cov)
        pw = cov[0:2] * phi
        pw += cov[1:3]  # P_aa phi + P_ab, P_ab phi + P_bb
        den = phi * pw[0]
        den += inv_wdt
        den += pw[1]  # 1 / (weight dt) + phi pw_a + pw_b
        k = pw * (1.0 / den)  # pw_a gain, pw_b gain
        theta = theta + k * error  # a + k_a e, b + k_b e
        kp = np.empty_like(cov)
        np.multiply(k[0], pw, out=kp[0:2])  # k_a pw_a, k_a pw_b
        np.multiply(k[1], pw[1], out=kp[2])  # k_b pw_b
        cov = cov - kp
        cov /= forget
        if self.fits_bias:
            ratio = cov[0::2] / self.cov0_diag
        else:
            ratio = np.where(self.cov0_diag > 0.0, cov[0::2] / self.cov0_diag, 0.0)
        cap = np.where(ratio[1] > ratio[0], ratio[1], ratio[0])  # Python's max(ra, rb), NaN included
        wound = cap > 1.0
        if wound.any():  # no excitation: forgetting alone would wind P up without bound
            cov = np.where(wound, cov / cap, cov)
        self._cov = cov
        np.minimum(np.maximum(theta[0], self.lo), self.hi, out=theta[0])
        self._theta = theta

    def command(self, q: FloatArray, v: FloatArray, ref: Sample, tr: Trig | None) -> FloatArray:
        """Fit alpha_hat on the step that just ended, integrate d_hat, then u = (tau_des - d_hat) / alpha_hat."""
        assert tr is not None
        tau, s = self.desired_torque(q, v, ref, tr)
        dt = ref.dt
        x = np.concatenate([q, v])
        if dt > 0.0:
            beta, forget, inv_wdt = self._step_constants(dt)
            self._observe(dt, x, beta)
            if self._filtered is not None:
                self._fit(forget, inv_wdt)
        old = self._dhat
        new = old + dt * self.ki * s  # d + (dt K_I) s
        alpha = self._theta[0]
        u: FloatArray = (tau - new) / alpha
        if self.limited:  # _limited: beyond the limit, clip and hold d_hat
            over = np.abs(u) > self.limit
            if over.any():
                new = np.where(over, old, new)
                u = np.where(over, np.copysign(np.minimum(np.abs((tau - old) / alpha), self.limit), u), u)
        self._dhat = new
        self._prev = x
        self._u_prev = u
        return u

    def reset(self, lanes: BoolArray) -> None:
        """Back to the start estimate and covariance, no integral; the history made finite (its values are ignored)."""
        self._theta[0][:, lanes] = self.initial[:, lanes]
        self._theta[1][:, lanes] = 0.0
        self._cov[:, :, lanes] = self.cov0[:, :, lanes]
        self._dhat[:, lanes] = 0.0
        self._over[:, lanes] = 0
        self._u_prev = np.where(lanes, 0.0, self._u_prev)  # not in place: it is the command just returned
        if self._prev is not None:
            self._prev[:, lanes] = 0.0
        if self._filtered is not None:
            self._filtered[:, lanes] = 0.0


LAWS: dict[str, type[BatchCtc] | type[BatchPidFc] | type[BatchFtsmcFc]] = {
    "ftc": BatchFtc, "ctc": BatchCtc, "pid_fc": BatchPidFc, "mrac_pid": BatchMracPid, "ftsmc_fc": BatchFtsmcFc,
    "ftc_rls": BatchFtcRls,
}
"""The vectorised law of each controller name (:func:`~ftc_arm_ros.core.simulation.make_controller`)."""


# --- metrics (core/metrics.py), accumulated segment by segment -------------------------------


class _Metrics:
    """The sums ``metrics.report`` reduces the trace to, accumulated over segments of steps."""

    def __init__(self, fault_times: FloatArray, t: FloatArray) -> None:
        self.t = t
        self.fault_time = fault_times
        size = fault_times.size
        last = float(t[-1])
        start = np.maximum(fault_times, float(t[0]))  # tracking: t >= max(t_f, t_0)
        self.k_post = np.searchsorted(t, start - TIME_SLACK, side="left")  # first t >= start - slack
        self.k_post_min, self.k_post_max = int(self.k_post.min()), int(self.k_post.max())
        self.post_error = [
            "" if k < t.size else f"no samples in the post-fault window (t >= {s:g} s; last t = {last:g} s)"
            for k, s in zip(self.k_post.tolist(), start.tolist(), strict=True)
        ]
        self.k_ss = int(np.searchsorted(t, last - SS_WINDOW - TIME_SLACK, side="left"))
        self.k_mae = int(np.searchsorted(t, last - MAE_WINDOW - TIME_SLACK, side="left"))
        zeros = np.zeros((2, size))
        self.e2, self.ev2, self.peak, self.ss_abs = zeros.copy(), zeros.copy(), zeros.copy(), zeros.copy()
        self.err, self.rel = zeros.copy(), zeros.copy()
        self.zero_truth = np.zeros((2, size), dtype=bool)
        self.last_outside = np.full((2, size), -1, dtype=np.int64)

    def add(self, k0: int, x: FloatArray, alpha_hat: FloatArray, seg: Segment) -> None:
        """Steps k0 .. k0 + S - 1: true states ``x`` (S, 4, B) and estimates ``alpha_hat`` (S, 2, B)."""
        steps = x.shape[0]
        first = max(self.k_post_min - k0, 0)  # rows before it are before every run's post-fault window
        if first < steps:
            rows = slice(first, steps)
            e = x[rows, 0:2] - seg.q_ref[rows]
            ev = x[rows, 2:4] - seg.qdot_ref[rows]
            e2, ev2, ae = e**2, ev**2, np.abs(e)
            outside = ~(np.abs(alpha_hat[rows] - seg.alpha[rows]) <= BAND)
            if k0 + first < self.k_post_max:  # the segment straddles some run's window start: mask
                post = (np.arange(k0 + first, k0 + steps)[:, None] >= self.k_post)[:, None, :]
                e2, ev2, ae = np.where(post, e2, 0.0), np.where(post, ev2, 0.0), np.where(post, ae, 0.0)
                outside &= post
            self.e2 += e2.sum(axis=0)
            self.ev2 += ev2.sum(axis=0)
            np.maximum(self.peak, ae.max(axis=0), out=self.peak)
            seen = outside.any(axis=0)
            if seen.any():
                last = k0 + steps - 1 - outside[::-1].argmax(axis=0)
                self.last_outside = np.where(seen, last, self.last_outside)
        ss = slice(max(self.k_ss - k0, 0), steps)
        if ss.start < steps:
            self.ss_abs += np.abs(x[ss, 0:2] - seg.q_ref[ss]).sum(axis=0)
        mae = slice(max(self.k_mae - k0, 0), steps)
        if mae.start < steps:
            truth = seg.alpha[mae]
            err = np.abs(alpha_hat[mae] - truth)
            self.err += err.sum(axis=0)
            defined = truth != 0.0
            if defined.all():
                self.rel += (err / truth).sum(axis=0)
            else:
                self.zero_truth |= ~defined.all(axis=0)
                self.rel += np.where(defined, err / np.where(defined, truth, 1.0), 0.0).sum(axis=0)

    def report(self, i: int, controller: str) -> dict[str, Any]:
        """Run ``i``'s ``metrics.report`` dict (``exec_time_s`` None, for the caller to set)."""
        n_post = self.t.size - int(self.k_post[i])
        n_ss = self.t.size - self.k_ss
        n_mae = self.t.size - self.k_mae
        e2, ev2, peak, ss = self.e2[:, i], self.ev2[:, i], self.peak[:, i], self.ss_abs[:, i]
        tracking = TrackingMetrics(
            rmse_q=float(np.sqrt((e2[0] + e2[1]) / (2 * n_post))),
            rmse_qdot=float(np.sqrt((ev2[0] + ev2[1]) / (2 * n_post))),
            peak_q=float(max(peak[0], peak[1])),
            ss_mae_q=float((ss[0] + ss[1]) / (2 * n_ss)),
            rmse_q_joint=np.sqrt(e2 / n_post).tolist(),
            rmse_qdot_joint=np.sqrt(ev2 / n_post).tolist(),
            peak_q_joint=peak.tolist(),
            ss_mae_q_joint=(ss / n_ss).tolist(),
        )
        fault_time = float(self.fault_time[i])
        settling: list[float | None] = [None, None]
        if fault_time >= 0:
            for j in range(2):
                last = int(self.last_outside[j, i])
                if last < 0:
                    settling[j] = float(self.t[self.k_post[i]] - fault_time)
                elif last < self.t.size - 1:
                    settling[j] = float(self.t[last + 1] - fault_time)
        rel: list[float | None] = [
            None if self.zero_truth[j, i] else float(100.0 * (self.rel[j, i] / n_mae)) for j in range(2)
        ]
        estimation = EstimationMetrics(
            alpha_settling_s=settling,
            alpha_mae=(self.err[:, i] / n_mae).tolist(),
            alpha_rel_mae_pct=rel,
        )
        return {"controller": controller, **tracking._asdict(), "exec_time_s": None, **estimation._asdict()}


# --- fault detection (core/detector.py) over the batch ---------------------------------------


class _Detection:
    """The runs' fault detectors, stepped with the batch, and each run's fault onset on its samples.

    One :class:`~ftc_arm_ros.core.detector.FaultDetector` per distinct ``scenario.detector.params``
    (one for the whole group in the usual case), each over its runs' nominal arms: the detector
    is elementwise over its batch axis, so a run's lane computes the floats of a detector of
    that run alone, which is what ``detect_trace`` runs on the scalar trace.
    """

    def __init__(self, scenarios: Sequence[Scenario], dt: float) -> None:
        self.size = len(scenarios)
        lanes: dict[DetectorParams, list[int]] = {}
        for i, s in enumerate(scenarios):
            lanes.setdefault(s.detector.params, []).append(i)
        self.parts: list[tuple[FaultDetector, IntArray | None]] = [
            (FaultDetector([ArmModel(scenarios[i].detector.arm) for i in runs], params, dt),
             None if len(runs) == self.size else np.array(runs, dtype=np.int64))
            for params, runs in lanes.items()
        ]
        self.onset_ns = np.full((2, self.size), -1, dtype=np.int64)
        """Per actuator and run, the first sample time (ns) the timeline makes it unhealthy; -1: not yet."""
        self._pending = np.array([s.fault.fault_time_ns >= 0 for s in scenarios], dtype=bool)
        """Runs with a fault whose onsets are not both found yet."""

    def update(self, t_ns: int, y: FloatArray, u_prev: FloatArray | None) -> None:
        """Sample ``t_ns``: the measured states ``y`` (4, B) and the commands held since the last sample (2, B)."""
        for detector, runs in self.parts:
            yr = y if runs is None else y[:, runs]
            ur = None if u_prev is None else u_prev if runs is None else u_prev[:, runs]
            detector.update(t_ns, yr[0:2].T, yr[2:4].T, None if ur is None else ur.T)

    def add(self, seg: Segment) -> None:
        """The onsets within a segment: alpha != 1, a bias != 0 or stuck (as ``detection_metrics`` judges)."""
        if not self._pending.any():
            return
        unhealthy = seg.alpha != 1.0  # (S, 2, B); a stuck actuator's alpha is 0
        if seg.bias is not None:
            unhealthy |= seg.bias != 0.0
        if seg.stuck is not None:
            unhealthy |= seg.stuck
        seen = unhealthy.any(axis=0)
        new = seen & (self.onset_ns < 0)
        if new.any():
            self.onset_ns = np.where(new, seg.t_ns[unhealthy.argmax(axis=0)], self.onset_ns)
            self._pending &= (self.onset_ns < 0).any(axis=0)

    def detected_at_ns(self) -> IntArray:
        """(B, 2): each run's detection times in ns, -1 where none."""
        out = np.full((self.size, 2), -1, dtype=np.int64)
        for detector, runs in self.parts:
            out[slice(None) if runs is None else runs] = detector.detected_at_ns
        return out

    def scored(self, i: int, timeline: FaultTimeline, at_ns: IntArray) -> tuple[dict[str, Any], list[float | None],
                                                                             list[float | None]]:
        """Run ``i``'s ``detection_report`` keys, its detection times and its onsets, all in s.

        ``detection_metrics`` is handed the run's onset samples only: its result depends on the
        first unhealthy sample of each actuator alone, which these are (found on the timeline
        arrays the plant used, the scalar timeline's values), so it gives what it gives over the
        whole run, without evaluating the timeline at every sample again in Python.
        """
        detected: list[float | None] = [a / 1e9 if a >= 0 else None for a in at_ns.tolist()]
        samples = sorted({t for t in self.onset_ns[:, i].tolist() if t >= 0})
        score = detection_metrics(detected, timeline, samples)
        return score.report_keys(), detected, score.onset_s


# --- the batch loop --------------------------------------------------------------------------


@dataclass
class _Stop:
    at: float
    reason: str
    unsafe: bool


def _state(x: FloatArray, i: int) -> tuple[float, ...]:
    return tuple(float(v) for v in x[:, i])


def _run_group(scenarios: Sequence[Scenario], controller: str, dt: float, n: int) -> list[BatchResult]:
    """Runs with the same dt and number of steps, advanced together."""
    size = len(scenarios)
    law = cast(BatchLaw, LAWS[controller]([s.controller for s in scenarios]))
    plant = BatchArm([s.plant.arm for s in scenarios])
    inputs = _Inputs(scenarios, dt, n)
    x0 = np.ascontiguousarray(np.array([s.plant.initial_state for s in scenarios], dtype=np.float64).T)
    max_command = _column([s.plant.max_command for s in scenarios])
    least_max_command = float(max_command.min())
    limit = _no_limit(_pairs([s.plant.torque_limit for s in scenarios]))
    saturating = bool(np.isfinite(limit).any())
    metrics = _Metrics(_column([s.fault.fault_time for s in scenarios]), np.arange(n + 1, dtype=np.float64) * dt)
    detection = _Detection(scenarios, dt)
    u_prev: FloatArray | None = None  # the command held since the previous sample: what the detector is handed
    stops: dict[int, _Stop] = {}
    alive = np.ones(size, dtype=bool)
    x = x0.copy()
    output = np.zeros((2, size))  # the actuators' output over the last step: what a stuck one keeps
    all_noisy = inputs.sensor_noisy.size == size
    noisy = inputs.sensor_noisy
    span = max(1, min(n + 1, SEGMENT_LANE_STEPS // size))
    prev_t: float | None = None

    def stop(lanes: BoolArray, k: int, u: FloatArray | None = None, unsafe: bool = False) -> None:
        """Mark the live ones of ``lanes`` stopped at step k, as simulate() words it; reset all of them.

        ``u``: the command that stopped them (unsafe: beyond max_command; else non-finite).
        The reset (initial state, law forgotten) keeps a frozen run finite; its values are ignored.
        """
        t = k * dt
        for i in np.flatnonzero(lanes & alive).tolist():
            command = None if u is None else [float(u[0, i]), float(u[1, i])]
            if unsafe:
                reason = (f"{law.name}: the run stopped at t = {t:g} s: the plant refuses its command {command} "
                          f"beyond max_command {max_command[i]:g} N m; last state {_state(x, i)}")
            else:
                problem = "" if command is None else f" (command {command})"
                reason = f"{law.name}: the state diverged at t = {t:g} s{problem}; last state {_state(x, i)}"
            stops[i] = _Stop(t, reason, unsafe)
        alive[lanes] = False
        law.reset(lanes)

    for k0 in range(0, n + 1, span):
        k1 = min(n + 1, k0 + span)
        seg = inputs.segment(k0, k1)
        xs = np.empty((k1 - k0, 4, size))
        alpha_hats = np.empty((k1 - k0, 2, size))
        seg_ns = seg.t_ns.tolist()
        for j in range(k1 - k0):
            k = k0 + j
            t = k * dt
            ref = Sample(t, 0.0 if prev_t is None else t - prev_t, seg.q_ref[j], seg.qdot_ref[j],
                         seg.qddot_ref[j], seg.compensation[j])
            prev_t = t
            y = x if seg.sensor_noise is None else x + seg.sensor_noise[j]
            # the detector sees what detect_trace sees: this sample's measured state, the previous command
            # (taken before the law runs again, so that no law can have reused the array it returned)
            detection.update(seg_ns[j], y, u_prev)
            tr = trig_of(y[0:2]) if law.uses_model else None
            u = law.command(y[0:2], y[2:4], ref, tr)
            xs[j] = x
            alpha_hats[j] = law.alpha_hat
            if not np.abs(u).max() <= least_max_command:  # some command may be refused or non-finite: look closer
                runaway = np.asarray(~np.isfinite(u).all(axis=0), dtype=np.bool_)  # the law ran away with the state
                refused = np.asarray((np.abs(u) > max_command).any(axis=0) & ~runaway, dtype=np.bool_)  # dropped
                if runaway.any():
                    stop(runaway, k, u)
                if refused.any():
                    stop(refused, k, u, unsafe=True)
                u = np.where(runaway | refused, 0.0, u)
            u_prev = u
            if k == n:
                break
            out = seg.alpha[j] * u
            if seg.bias is not None:
                out += seg.bias[j]
            if seg.stuck is not None:
                out = np.where(seg.stuck[j], output, out)
            tau = out + seg.disturbance[j]
            if saturating:
                tau = np.minimum(np.maximum(tau, -limit), limit)
            tr0 = tr  # the plant's first RK4 stage is at the true state: the law's trig if it saw the truth
            if tr is not None and noisy.size:
                if all_noisy:
                    tr0 = None
                else:
                    own = trig_of(x[0:2, noisy])
                    tr0 = Trig(tr.cos.copy(), tr.sin2.copy(), tr.cos12.copy())
                    tr0.cos[:, noisy], tr0.sin2[noisy], tr0.cos12[noisy] = own
            xn = plant.rk4_step(x, tau, dt, tr0)
            if not math.isfinite(xn.sum()):  # some state may be non-finite (or the sum overflowed): look closer
                bad = np.asarray(~np.isfinite(xn).all(axis=0), dtype=np.bool_)
                if bad.any():
                    stop(bad, k)
                    xn[:, bad] = x0[:, bad]
                    out[:, bad] = 0.0
            x, output = xn, out
        metrics.add(k0, xs, alpha_hats, seg)
        detection.add(seg)
        if not alive.any():
            break

    results = []
    detected_ns = detection.detected_at_ns()
    for i in range(size):
        if i in stops:
            s = stops[i]
            results.append(BatchResult(controller, None, True, s.at, s.reason, s.unsafe))
        elif metrics.post_error[i]:
            results.append(BatchResult(controller, None, False, None, metrics.post_error[i]))
        else:
            keys, detected, onset = detection.scored(i, scenarios[i].fault, detected_ns[i])
            results.append(BatchResult(controller, {**metrics.report(i, controller), **keys}, False, None,
                                       detected_at_s=detected, fault_onset_s=onset))
    return results


def simulate_batch(scenarios: Sequence[Scenario], controller: str, *,
                   chunk: int = DEFAULT_CHUNK) -> list[BatchResult]:
    """Run every scenario with the named controller, vectorised over the runs; results in the input order.

    What ``result_report(simulate(s, controller), s.fault.fault_time)`` and ``detection_report``
    give for each, or where and why ``simulate`` stops it (see the module docstring). Runs are
    grouped by (dt, number of steps) and advanced at most ``chunk`` at a time, each group with
    one fault detector per distinct detector tuning; :class:`ConfigError` for an unknown
    controller, a chunk below 1, or a detector that cannot run at its run's dt.
    """
    if controller not in CONTROLLER_NAMES:
        raise ConfigError(f"controller: unknown name {controller!r}; expected one of {', '.join(CONTROLLER_NAMES)}")
    if chunk < 1:
        raise ConfigError(f"chunk: {chunk}; expected at least 1 run per chunk")
    start = time.perf_counter()
    for params, dt in {(s.detector.params, s.plant.dt) for s in scenarios}:
        check_sample_period(params, dt)  # a detector that cannot run at its dt: ConfigError before any run
    groups: dict[tuple[float, int], list[int]] = {}
    for i, s in enumerate(scenarios):
        groups.setdefault((s.plant.dt, s.steps), []).append(i)
    results: list[BatchResult | None] = [None] * len(scenarios)
    for (dt, n), members in groups.items():
        members.sort(key=lambda i: scenarios[i].plant.sensor_noise.noisy)  # noise-free runs share the law's trig
        for c in range(0, len(members), chunk):
            part = members[c:c + chunk]
            with np.errstate(all="ignore"):  # a diverging run's inf and nan are caught, not warned about
                done = _run_group([scenarios[i] for i in part], controller, dt, n)
            for i, result in zip(part, done, strict=True):
                results[i] = result
    per_run = (time.perf_counter() - start) / max(1, len(scenarios))
    out = []
    for r in results:
        assert r is not None
        out.append(r if r.report is None else replace(r, report={**r.report, "exec_time_s": per_run}))
    return out
