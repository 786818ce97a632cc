"""Many scenarios at once, for any arm: the run loop over a batch of B runs of an n-joint arm.

Why. A campaign runs thousands of scenarios (gains, faults, model error, noise, seeds), and one
run of the 10-s paper scenario is 10,001 steps of Python-level work. :func:`simulate_batch`
advances B runs together: every per-joint quantity is a (B, n) array, and one Python loop over
the steps moves all runs at once. One run is the same loop with B = 1 (:func:`simulate_one`,
which is what :func:`~ftc_arm_ros.core.simulation.simulate` runs).
The arm is an :class:`~ftc_arm_ros.core.arms.Arm`: the paper's analytic arm
(:class:`~ftc_arm_ros.core.arms.AnalyticArm`) or any URDF arm through pinocchio
(:class:`~ftc_arm_ros.core.urdf.UrdfArm`); the laws are :mod:`~ftc_arm_ros.core.laws`'s. What
this module holds is the batching: the fault timeline, reference, disturbance and noise of a
segment of steps at once, the metrics' running sums, the detector's lanes, the stops.

A run alone and in a batch. Each run's :attr:`BatchResult.report` equals what the run gives
alone, ``result_report(simulate(scenario, controller), scenario.fault.fault_time)`` followed by
``detection_report(simulate(scenario, controller), scenario)`` (``detection_delay_s``,
``false_alarm``: the detector then runs offline over the recorded trace), for every key but
``exec_time_s`` (here the call's wall time divided by B) to a relative 1e-9 and the detection
keys exactly (test/test_batch.py checks it on a seeded random sample: the six laws, the six fault
profiles, model error, sensor and disturbance noise, torque limits, two step sizes, three
detector tunings). Lanes do not interact, so a lane's states are the same bits whatever its
batch-mates; only the means (RMSE, MAE) move in their last bits, summed segment by segment. The
golden traces (test/test_golden.py) hold the paper arm's runs to the floats of the scalar core
the package had before this engine replaced it.

Any arm. Runs are grouped by (dt, number of steps, arm): the paper's arm, or a URDF arm's
joints. A URDF arm's run has the same report keys, per joint for its n joints; its detector
fits the arm's base parameters from pinocchio's joint torque regressor
(:class:`~ftc_arm_ros.core.urdf.BaseRegressor`) instead of the paper arm's five.

Fault detection. Each group runs :class:`~ftc_arm_ros.core.detector.FaultDetector` over its B
runs inside the step loop, one detector per distinct ``scenario.detector.params`` (usually one),
each run's lane with its own ``scenario.detector.arm``. At step k it takes what ``detect_trace``
takes from a recorded trace: t_ns = round(k dt 1e9), the measured state the law sees (true
state plus sensor noise) and, from k = 1 on, the command of step k - 1 (given before the law
runs again). The detector is elementwise over its batch, so the detection times are the
offline detector's, exactly. Each run's fault onsets (per actuator, the first sample with alpha != 1, a bias
or stuck) are read off the segments' timeline arrays, and ``detection_metrics`` scores the
detections against the run's own ``scenario.fault`` on those samples, the only ones its result
depends on. :attr:`BatchResult.detected_at_s` and :attr:`BatchResult.fault_onset_s` keep the
times it scored. A detector that cannot run at a run's dt (what ``FaultDetector`` refuses: a
filter above the Nyquist frequency) is a :class:`ConfigError` before anything runs, as
``detection_report`` raises for it.

Stops. A run stops where :func:`simulate_one` raises
:class:`~ftc_arm_ros.core.errors.SimulationError` for it (a non-finite command or state:
diverged; a command beyond the plant's ``max_command``: unsafe), with that time and message, and
is frozen: reset to its initial state and its
law's start, its lanes ignored from then on, so it cannot poison the others, which carry on.
A stopped run has no report, hence no detection keys.

Noise. Each run has its own generators, seeded as the plant node's
(:class:`~ftc_arm_ros.core.plant.SensorNoise`, :class:`~ftc_arm_ros.core.faults.Disturbance`).
The sensor draws 2n standard normals per step (n positions, then n velocities), the disturbance n per step (the last,
untaken sample included); numpy's Generator fills an array of shape (m, w) with the numbers of
m draws of w, so each stream is drawn ahead, a block of steps at a time (a test checks that).

Memory. Nothing of size B x N is kept. The inputs that do not depend on the state are computed
for a segment of steps at a time (``SEGMENT_LANE_STEPS`` run-steps), the states and estimates of
a segment are reduced at once into the sums ``metrics.report`` needs, noise is drawn
``noise.NOISE_LANE_STEPS`` run-steps ahead, and runs are advanced ``chunk`` at a time.

Restrictions. Runs of one call may differ in any parameter the schema allows, ``dt``,
``duration`` and the arm included. One control law per call. A run whose metrics are
undefined (a fault after the end of the run: no post-fault window) gets ``report`` None and the
MetricsError's message as ``reason``. A ramp longer than 2^53 ns (104 days) would round its
fraction differently from the scalar timeline. Where ftc_rls's fit divides by zero it goes on in
inf and NaN (and the run stops later, if at all).

Speed: docs/benchmarks.md ("Batch engine").
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np

from .arms import rk4_step
from .config import Scenario
from .detector import DetectorParams, FaultDetector, check_sample_period, detection_metrics, nominal_models
from .errors import ConfigError, SimulationError
from .faults import BatchTimeline, FaultTimeline, compensation
from .lawplugin import LawError, build_law, guarded_command
from .laws import Sample, rows
from .metrics import TIME_SLACK, EstimationMetrics, TrackingMetrics, estimation_metrics, tracking_metrics
from .noise import NoiseStream
from .plant import actuate, no_limit
from .registry import get_law
from .single import check_law
from .trace import SimulationResult, Trace
from .trajectory import phase_angle, reference_terms
from .types import BoolArray, FloatArray, IntArray
from .urdf import lane_arm

DEFAULT_CHUNK = 2048
"""Runs advanced together at most: past about a thousand, numpy's per-call overhead no longer dominates."""
SEGMENT_LANE_STEPS = 1 << 15
"""Runs x steps whose state-independent inputs are computed at once (small enough to stay in cache)."""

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
    """The run stopped: :func:`simulate_one` raises :class:`SimulationError` for it (non-finite state or
    unsafe command)."""
    stopped_at_s: float | None
    """Sim time at which it stopped (the error's ``at``), None if it ran to the end."""
    reason: str = ""
    """The stop's message (or the metrics error's); empty if all is well."""
    unsafe: bool = False
    """It stopped on a command beyond the plant's ``max_command`` (the error's ``unsafe``)."""
    detected_at_s: list[float | None] | None = None
    """Per actuator, when the run's fault detector raised its error (s; None: never), for a run
    with a ``report``; None otherwise (or from an engine that does not say)."""
    fault_onset_s: list[float | None] | None = None
    """Per actuator, the first sample at which the fault timeline makes it unhealthy (s; None:
    never within the run), what ``detection_delay_s`` counts from; None as ``detected_at_s``."""


# --- the arms of a group ----------------------------------------------------------------------


def _arm_kind(s: Scenario) -> tuple[object, ...]:
    """What must agree for runs to share a batch: the kind and joints of the plant's and the laws' arms."""
    return tuple(("analytic",) if r is None else ("urdf", r.joint_names) for r in (s.plant.robot, s.controller.robot))


def to_ns(t: FloatArray) -> IntArray:
    """:func:`ftc_arm_ros.core.stamps.to_ns` of an array: round half to even, as Python's round."""
    return np.rint(t * 1e9).astype(np.int64)


# --- the state-independent inputs, a segment of steps at a time ------------------------------


class _Sines:
    """sin and cos of frequency * t + phase for (B, n) values, each distinct pair computed once."""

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
        """(S, B, n) sin and (if ``want_cos``) cos at times ``t`` (S,)."""
        arg = phase_angle(self.frequency, self.phase, t[:, None])
        return self._spread(np.sin(arg)), self._spread(np.cos(arg)) if want_cos else None


class Segment(NamedTuple):
    """The inputs of steps k0 .. k0 + S - 1 that do not depend on the state, each (S, B, ...)."""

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
    """What the sensor adds to the true state [q, qdot] (S, B, 2n); -0.0 (adds nothing) on noise-free runs."""
    t_ns: IntArray
    """(S,): the samples' whole-ns times, round(k dt 1e9) (what the timeline and the detector use)."""


class _Inputs:
    """Reference, disturbance, fault timeline and noise of B runs, segment by segment."""

    def __init__(self, scenarios: Sequence[Scenario], dt: float, steps: int) -> None:
        self.dt = dt
        traj = [s.trajectory for s in scenarios]
        amplitude = rows([tr.amplitude for tr in traj])
        frequency = rows([tr.frequency for tr in traj])
        self.offset = rows([tr.offset for tr in traj])
        self.amplitude = amplitude
        self.frequency = frequency
        self.reference = _Sines(frequency, rows([tr.phase for tr in traj]))
        dist = [s.plant.disturbance for s in scenarios]
        self.dist_amplitude = rows([p.amplitude for p in dist])
        self.dist = _Sines(rows([p.frequency for p in dist]), rows([p.phase for p in dist]))
        n = amplitude.shape[1]
        self.dist_noisy = np.flatnonzero([any(v > 0.0 for v in p.noise_std) for p in dist])
        self.dist_noise = NoiseStream([dist[i].seed for i in self.dist_noisy], n,
                                       rows([p.noise_std for p in dist])[self.dist_noisy], steps + 1)
        sensor = [s.plant.sensor_noise for s in scenarios]
        self.sensor_noisy = np.flatnonzero([p.noisy for p in sensor])
        std = np.hstack([rows([p.position_std for p in sensor]), rows([p.velocity_std for p in sensor])])
        self.sensor_noise = NoiseStream([sensor[i].seed for i in self.sensor_noisy], 2 * n,
                                         std[self.sensor_noisy], steps + 1)
        self.timeline = BatchTimeline([s.fault for s in scenarios])
        self.size = len(scenarios)
        self.n = n

    def segment(self, k0: int, k1: int) -> Segment:
        """The inputs of steps k0 .. k1 - 1."""
        t = np.arange(k0, k1, dtype=np.float64) * self.dt  # k dt, as the scalar loop
        t_ns = to_ns(t)
        s, c = self.reference.sin_cos(t, want_cos=True)
        assert c is not None
        ds, _ = self.dist.sin_cos(t, want_cos=False)
        disturbance = self.dist_amplitude * ds
        if self.dist_noisy.size:
            disturbance[:, self.dist_noisy] += self.dist_noise.take(k1 - k0)
        noise: FloatArray | None = None
        if self.sensor_noisy.size:
            noise = np.full((k1 - k0, self.size, 2 * self.n), -0.0)
            noise[:, self.sensor_noisy] = self.sensor_noise.take(k1 - k0)
        tl = self.timeline
        alpha = tl.alpha(t_ns)
        q_ref, qdot_ref, qddot_ref = reference_terms(self.offset, self.amplitude, self.frequency, s, c)
        return Segment(
            q_ref=q_ref,
            qdot_ref=qdot_ref,
            qddot_ref=qddot_ref,
            disturbance=disturbance,
            alpha=alpha,
            compensation=compensation(alpha) if tl.has_stuck else alpha,  # only stuck is 0
            bias=tl.bias_at(t_ns) if tl.has_bias else None,
            stuck=tl.stuck_at(t_ns) if tl.has_stuck else None,
            sensor_noise=noise,
            t_ns=t_ns,
        )


# --- metrics (core/metrics.py), accumulated segment by segment -------------------------------


class _Metrics:
    """The sums ``metrics.report`` reduces the trace to, accumulated over segments of steps."""

    def __init__(self, fault_times: FloatArray, t: FloatArray, n: int) -> None:
        self.t = t
        self.n = n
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
        zeros = np.zeros((size, n))
        self.e2, self.ev2, self.peak, self.ss_abs = zeros.copy(), zeros.copy(), zeros.copy(), zeros.copy()
        self.err, self.rel = zeros.copy(), zeros.copy()
        self.zero_truth = np.zeros((size, n), dtype=bool)
        self.last_outside = np.full((size, n), -1, dtype=np.int64)

    def add(self, k0: int, x: FloatArray, alpha_hat: FloatArray, seg: Segment) -> None:
        """Steps k0 .. k0 + S - 1: true states ``x`` (S, B, 2n) and estimates ``alpha_hat`` (S, B, n)."""
        steps, n = x.shape[0], self.n
        first = max(self.k_post_min - k0, 0)  # rows before it are before every run's post-fault window
        if first < steps:
            part = slice(first, steps)
            e = x[part, :, :n] - seg.q_ref[part]
            ev = x[part, :, n:] - seg.qdot_ref[part]
            e2, ev2, ae = e**2, ev**2, np.abs(e)
            outside = ~(np.abs(alpha_hat[part] - seg.alpha[part]) <= BAND)
            if k0 + first < self.k_post_max:  # the segment straddles some run's window start: mask
                post = (np.arange(k0 + first, k0 + steps)[:, None] >= self.k_post)[:, :, None]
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
            self.ss_abs += np.abs(x[ss, :, :n] - seg.q_ref[ss]).sum(axis=0)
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
        n = self.n
        n_post = self.t.size - int(self.k_post[i])
        n_ss = self.t.size - self.k_ss
        n_mae = self.t.size - self.k_mae
        e2, ev2, peak, ss = self.e2[i], self.ev2[i], self.peak[i], self.ss_abs[i]
        tracking = TrackingMetrics(
            rmse_q=float(np.sqrt(float(e2.sum()) / (n * n_post))),
            rmse_qdot=float(np.sqrt(float(ev2.sum()) / (n * n_post))),
            peak_q=float(max(peak.tolist())),
            ss_mae_q=float(float(ss.sum()) / (n * n_ss)),
            rmse_q_joint=np.sqrt(e2 / n_post).tolist(),
            rmse_qdot_joint=np.sqrt(ev2 / n_post).tolist(),
            peak_q_joint=peak.tolist(),
            ss_mae_q_joint=(ss / n_ss).tolist(),
        )
        fault_time = float(self.fault_time[i])
        settling: list[float | None] = [None] * n
        if fault_time >= 0:
            for j in range(n):
                last = int(self.last_outside[i, j])
                if last < 0:
                    settling[j] = float(self.t[self.k_post[i]] - fault_time)
                elif last < self.t.size - 1:
                    settling[j] = float(self.t[last + 1] - fault_time)
        rel: list[float | None] = [
            None if self.zero_truth[i, j] else float(100.0 * (self.rel[i, j] / n_mae)) for j in range(n)
        ]
        estimation = EstimationMetrics(
            alpha_settling_s=settling,
            alpha_mae=(self.err[i] / n_mae).tolist(),
            alpha_rel_mae_pct=rel,
        )
        return {"controller": controller, **tracking._asdict(), "exec_time_s": None, **estimation._asdict()}


# --- fault detection (core/detector.py) over the batch ---------------------------------------


class _Detection:
    """The runs' fault detectors, stepped with the batch, and each run's fault onset on its samples.

    One :class:`~ftc_arm_ros.core.detector.FaultDetector` per distinct ``scenario.detector.params``
    (one for the whole group in the usual case), each over its runs' nominal arms (the paper's
    models, or a URDF arm's base-parameter regressor): the detector is elementwise over its
    batch axis, so a run's lane computes the floats of a detector of that run alone, which is
    what ``detect_trace`` runs on the scalar trace.
    """

    def __init__(self, scenarios: Sequence[Scenario], dt: float, n: int) -> None:
        self.size = len(scenarios)
        self.n = n
        lanes: dict[DetectorParams, list[int]] = {}
        for i, s in enumerate(scenarios):
            lanes.setdefault(s.detector.params, []).append(i)
        self.parts: list[tuple[FaultDetector, IntArray | None]] = [
            (FaultDetector(nominal_models([scenarios[i].detector.arm for i in runs],
                                          [scenarios[i].detector.robot for i in runs]), params, dt),
             None if len(runs) == self.size else np.array(runs, dtype=np.int64))
            for params, runs in lanes.items()
        ]
        self.onset_ns = np.full((self.size, n), -1, dtype=np.int64)
        """Per run and actuator, the first sample time (ns) the timeline makes it unhealthy; -1: not yet."""
        self._pending = np.array([s.fault.fault_time_ns >= 0 for s in scenarios], dtype=bool)
        """Runs with a fault whose onsets are not all found yet."""

    def update(self, t_ns: int, y: FloatArray, u_prev: FloatArray | None) -> None:
        """Sample ``t_ns``: the measured states ``y`` (B, 2n) and the commands held since the last sample (B, n)."""
        n = self.n
        for detector, runs in self.parts:
            yr = y if runs is None else y[runs]
            ur = None if u_prev is None else u_prev if runs is None else u_prev[runs]
            detector.update(t_ns, yr[:, :n], yr[:, n:], ur)

    def add(self, seg: Segment) -> None:
        """The onsets within a segment: alpha != 1, a bias != 0 or stuck (as ``detection_metrics`` judges)."""
        if not self._pending.any():
            return
        unhealthy = seg.alpha != 1.0  # (S, B, n); a stuck actuator's alpha is 0
        if seg.bias is not None:
            unhealthy |= seg.bias != 0.0
        if seg.stuck is not None:
            unhealthy |= seg.stuck
        seen = unhealthy.any(axis=0)
        new = seen & (self.onset_ns < 0)
        if new.any():
            self.onset_ns = np.where(new, seg.t_ns[unhealthy.argmax(axis=0)], self.onset_ns)
            self._pending &= (self.onset_ns < 0).any(axis=1)

    def detected_at_ns(self) -> IntArray:
        """(B, n): each run's detection times in ns, -1 where none."""
        out = np.full((self.size, self.n), -1, dtype=np.int64)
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
        samples = sorted({t for t in self.onset_ns[i].tolist() if t >= 0})
        score = detection_metrics(detected, timeline, samples)
        return score.report_keys(), detected, score.onset_s


# --- the batch loop --------------------------------------------------------------------------


@dataclass
class _Stop:
    at: float
    reason: str
    unsafe: bool


def _state(x: FloatArray, i: int) -> tuple[float, ...]:
    return tuple(float(v) for v in x[i])


class _Recorder:
    """Every sample of every lane, for a :class:`~ftc_arm_ros.core.trace.Trace` per run (small batches only).

    Per step only what the segment does not hold: the command and the torque applied. The states,
    estimates, references and alpha come a segment at a time from the arrays the metrics reduce,
    and the measured state is their sum with the segment's sensor noise, as the loop forms it.
    """

    def __init__(self, size: int, n: int, steps: int, dt: float) -> None:
        self.t = np.arange(steps + 1, dtype=np.float64) * dt  # k dt, as the loop
        shape = (steps + 1, size, n)
        self.x, self.y = np.empty((steps + 1, size, 2 * n)), np.empty((steps + 1, size, 2 * n))
        self.q_ref, self.qdot_ref, self.alpha, self.alpha_hat = (np.empty(shape) for _ in range(4))
        self.u, self.tau = np.empty(shape), np.empty(shape)
        self.n = n
        self.elapsed_s = 0.0
        """Wall time of the step loop: a run's cost, without building its arm and law (or loading their kernels)."""

    def step(self, k: int, u: FloatArray, tau: FloatArray) -> None:
        """Sample k's command and applied torque."""
        self.u[k], self.tau[k] = u, tau

    def segment(self, k0: int, xs: FloatArray, alpha_hats: FloatArray, seg: Segment) -> None:
        """Samples k0 .. k0 + S - 1: true states ``xs`` (S, B, 2n), estimates (S, B, n), the segment's inputs."""
        rows = slice(k0, k0 + xs.shape[0])
        self.x[rows], self.alpha_hat[rows] = xs, alpha_hats
        self.y[rows] = xs if seg.sensor_noise is None else xs + seg.sensor_noise
        self.q_ref[rows], self.qdot_ref[rows], self.alpha[rows] = seg.q_ref, seg.qdot_ref, seg.alpha

    def trace(self, i: int) -> Trace:
        """Run ``i``'s record."""
        n = self.n
        return Trace(t=self.t.copy(), q=self.x[:, i, :n].copy(), qdot=self.x[:, i, n:].copy(),
                     q_ref=self.q_ref[:, i].copy(), qdot_ref=self.qdot_ref[:, i].copy(), u=self.u[:, i].copy(),
                     tau=self.tau[:, i].copy(), alpha=self.alpha[:, i].copy(), alpha_hat=self.alpha_hat[:, i].copy(),
                     q_measured=self.y[:, i, :n].copy(), qdot_measured=self.y[:, i, n:].copy())


def _run_group(scenarios: Sequence[Scenario], controller: str, dt: float, steps: int,
               record: bool = False) -> tuple[list[BatchResult], _Recorder | None]:
    """Runs with the same dt, number of steps and arm kind, advanced together.

    ``record``: every sample, for traces, instead of the reports. The trace's caller scores it
    itself (``result_report``, ``detection_report``), so the run keeps no metrics and runs no
    detector; its results say only where runs stopped.
    """
    size = len(scenarios)
    model = lane_arm([s.controller.arm for s in scenarios], [s.controller.robot for s in scenarios])
    law = build_law(get_law(controller), [s.controller for s in scenarios], model)
    plant = lane_arm([s.plant.arm for s in scenarios], [s.plant.robot for s in scenarios])
    n = plant.n
    inputs = _Inputs(scenarios, dt, steps)
    x0 = np.array([list(s.plant.initial_state) for s in scenarios], dtype=np.float64)  # (B, 2n): q, qdot
    max_command = _column([s.plant.max_command for s in scenarios])
    least_max_command = float(max_command.min())
    limit = no_limit(rows([s.plant.torque_limit for s in scenarios]))
    saturating = bool(np.isfinite(limit).any())
    metrics = None if record else _Metrics(_column([s.fault.fault_time for s in scenarios]),
                                           np.arange(steps + 1, dtype=np.float64) * dt, n)
    detection = None if record else _Detection(scenarios, dt, n)
    u_prev: FloatArray | None = None  # the command held since the previous sample: what the detector is handed
    stops: dict[int, _Stop] = {}
    alive = np.ones(size, dtype=bool)
    x = x0.copy()
    output = np.zeros((size, n))  # the actuators' output over the last step: what a stuck one keeps
    span = max(1, min(steps + 1, SEGMENT_LANE_STEPS // size))
    prev_t: float | None = None
    trace = _Recorder(size, n, steps, dt) if record else None

    def stop(lanes: BoolArray, k: int, u: FloatArray | None = None, unsafe: bool = False) -> None:
        """Mark the live ones of ``lanes`` stopped at step k, as simulate() words it; reset all of them.

        ``u``: the command that stopped them (unsafe: beyond max_command; else non-finite).
        The reset (initial state, law forgotten) keeps a frozen run finite; its values are ignored.
        """
        t = k * dt
        for i in np.flatnonzero(lanes & alive).tolist():
            command = None if u is None else [float(v) for v in u[i]]
            if unsafe:
                reason = (f"{law.name}: the run stopped at t = {t:g} s: the plant refuses its command {command} "
                          f"beyond max_command {max_command[i]:g} N m; last state {_state(x, i)}")
            elif command is None:
                reason = f"{law.name}: the state diverged at t = {t:g} s; last state {_state(x, i)}"
            else:  # on a finite state: the law ran away with it, or (a plugin) computed garbage
                reason = (f"{law.name}: its command is not finite at t = {t:g} s (command {command}); "
                          f"last state {_state(x, i)}")
            stops[i] = _Stop(t, reason, unsafe)
        alive[lanes] = False
        law.reset(lanes)

    loop_start = time.perf_counter()
    for k0 in range(0, steps + 1, span):
        k1 = min(steps + 1, k0 + span)
        seg = inputs.segment(k0, k1)
        xs = np.empty((k1 - k0, size, 2 * n))
        alpha_hats = np.empty((k1 - k0, size, n))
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
            if detection is not None:
                detection.update(seg_ns[j], y, u_prev)
            try:
                u = guarded_command(law, y[:, :n], y[:, n:], ref)
            except LawError as exc:  # the law itself failed: every live run stops with its reason
                for i in np.flatnonzero(alive).tolist():
                    stops[i] = _Stop(t, str(exc), False)
                alive[:] = False
                break
            xs[j] = x
            alpha_hats[j] = law.alpha_hat
            if not np.abs(u).max() <= least_max_command:  # some command may be refused or non-finite: look closer
                runaway = np.asarray(~np.isfinite(u).all(axis=1), dtype=np.bool_)  # the law ran away with the state
                over = (np.abs(u) > max_command[:, None]).any(axis=1)
                refused = np.asarray(over & ~runaway, dtype=np.bool_)  # dropped
                if runaway.any():
                    stop(runaway, k, u)
                if refused.any():
                    stop(refused, k, u, unsafe=True)
                u = np.where((runaway | refused)[:, None], 0.0, u)
            u_prev = u
            if k == steps and trace is None:
                break
            out, tau = actuate(seg.alpha[j], u, None if seg.bias is None else seg.bias[j],
                               None if seg.stuck is None else seg.stuck[j], output, seg.disturbance[j],
                               limit if saturating else None)
            if trace is not None:  # the last sample is controlled and recorded, not integrated
                trace.step(k, u, tau)
                if k == steps:
                    break
            qn, vn = rk4_step(plant, x[:, :n], x[:, n:], tau, dt)
            xn = np.concatenate((qn, vn), axis=1)
            if not math.isfinite(xn.sum()):  # some state may be non-finite (or the sum overflowed): look closer
                bad = np.asarray(~np.isfinite(xn).all(axis=1), dtype=np.bool_)
                if bad.any():
                    stop(bad, k)
                    xn[bad] = x0[bad]
                    out[bad] = 0.0
            x, output = xn, out
        if trace is not None:
            trace.segment(k0, xs, alpha_hats, seg)
        else:
            assert metrics is not None and detection is not None
            metrics.add(k0, xs, alpha_hats, seg)
            detection.add(seg)
        if not alive.any():
            break

    if trace is not None:
        trace.elapsed_s = time.perf_counter() - loop_start
    results = []
    detected_ns = None if detection is None else detection.detected_at_ns()
    for i in range(size):
        if i in stops:
            s = stops[i]
            results.append(BatchResult(controller, None, True, s.at, s.reason, s.unsafe))
        elif metrics is None or detection is None or detected_ns is None:  # recorded: the trace is the result
            results.append(BatchResult(controller, None, False, None))
        elif metrics.post_error[i]:
            results.append(BatchResult(controller, None, False, None, metrics.post_error[i]))
        else:
            keys, detected, onset = detection.scored(i, scenarios[i].fault, detected_ns[i])
            results.append(BatchResult(controller, {**metrics.report(i, controller), **keys}, False, None,
                                       detected_at_s=detected, fault_onset_s=onset))
    return results, trace


def _column(values: Sequence[float]) -> FloatArray:
    """One float per run, shape (B,)."""
    return np.array(values, dtype=np.float64).reshape(-1)


def simulate_batch(scenarios: Sequence[Scenario], controller: str, *,
                   chunk: int = DEFAULT_CHUNK) -> list[BatchResult]:
    """Run every scenario with the named controller, vectorised over the runs; results in the input order.

    What ``result_report(simulate(s, controller), s.fault.fault_time)`` and ``detection_report``
    give for each, or where and why ``simulate`` stops it (see the module docstring). Runs are
    grouped by (dt, number of steps, arm) and advanced at most ``chunk`` at a time, each group with
    one fault detector per distinct detector tuning; :class:`ConfigError` for an unknown
    controller, a chunk below 1, or a detector that cannot run at its run's dt.
    """
    check_law(controller)
    if chunk < 1:
        raise ConfigError(f"chunk: {chunk}; expected at least 1 run per chunk")
    start = time.perf_counter()
    for params, dt in {(s.detector.params, s.plant.dt) for s in scenarios}:
        check_sample_period(params, dt)  # a detector that cannot run at its dt: ConfigError before any run
    groups: dict[tuple[float, int, tuple[object, ...]], list[int]] = {}
    for i, s in enumerate(scenarios):
        groups.setdefault((s.plant.dt, s.steps, _arm_kind(s)), []).append(i)
    results: list[BatchResult | None] = [None] * len(scenarios)
    for (dt, n, _), members in groups.items():
        for c in range(0, len(members), chunk):
            part = members[c:c + chunk]
            with np.errstate(all="ignore"):  # a diverging run's inf and nan are caught, not warned about
                done, _ = _run_group([scenarios[i] for i in part], controller, dt, n)
            for i, result in zip(part, done, strict=True):
                results[i] = result
    per_run = (time.perf_counter() - start) / max(1, len(scenarios))
    out = []
    for r in results:
        assert r is not None
        out.append(r if r.report is None else replace(r, report={**r.report, "exec_time_s": per_run}))
    return out


def simulate_one(scenario: Scenario, controller: str | None = None) -> SimulationResult:
    """One run on the batch engine (B = 1) with its whole trace, as ``simulate`` returns it, for any arm.

    The run's stop, if any, is the :class:`SimulationError` ``simulate`` raises (same time, message
    and ``unsafe``). ``exec_time_s`` is the step loop's wall time, recording included (the arm and
    the law are built before it, as the scalar loop was timed).
    """
    name = scenario.controller.controller if controller is None else controller
    check_law(name)
    check_sample_period(scenario.detector.params, scenario.plant.dt)
    with np.errstate(all="ignore"):
        (result,), recorder = _run_group([scenario], name, scenario.plant.dt, scenario.steps, record=True)
    if result.diverged:
        raise SimulationError(result.reason, at=result.stopped_at_s, unsafe=result.unsafe)
    assert recorder is not None
    return SimulationResult(name, recorder.trace(0), recorder.elapsed_s)
