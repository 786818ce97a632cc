"""Sinusoidal joint reference with analytic velocity and acceleration."""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass

import numpy as np

from .types import FloatArray, Joints

Reference = tuple[float, ...]
"""q_d, then qdot_d, then qddot_d: n values each (q_d1, q_d2, v_d1, v_d2, a_d1, a_d2 on the paper's arm)."""


def phase_angle(frequency: FloatArray, phase: FloatArray, t: FloatArray | float) -> FloatArray:
    """The argument of every sinusoid a run has (reference, disturbance): frequency t + phase, grouped so."""
    return frequency * t + phase


def reference_terms(offset: FloatArray, amplitude: FloatArray, frequency: FloatArray, s: FloatArray,
                    c: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """q_d, qdot_d and qddot_d from the sine ``s`` and cosine ``c`` of the phase angle, over any broadcast shape.

    The one formula the trajectory generator, the batch engine and the offline run share;
    (a w) c and ((-a) w w) s are grouped as written.
    """
    return offset + amplitude * s, amplitude * frequency * c, -amplitude * frequency * frequency * s


@dataclass(frozen=True)
class SinusoidalTrajectory:
    """q_d,i(t) = offset_i + amplitude_i sin(frequency_i t + phase_i), frequency in rad/s, one of each per joint."""

    amplitude: Joints
    frequency: Joints
    phase: Joints = (0.0, 0.0)
    offset: Joints = (0.0, 0.0)

    @functools.cached_property
    def _arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        return tuple(np.array(v, dtype=np.float64) for v in (self.offset, self.amplitude, self.frequency, self.phase))  # type: ignore[return-value]

    def sample(self, t: float) -> Reference:
        """Position, velocity and acceleration of every joint at time t."""
        offset, amplitude, frequency, phase = self._arrays
        arg = phase_angle(frequency, phase, t)
        q, v, a = reference_terms(offset, amplitude, frequency, np.sin(arg), np.cos(arg))
        return (*q.tolist(), *v.tolist(), *a.tolist())


class QuinticTrajectory:
    """Piecewise-quintic interpolation of points with positions, velocities, accelerations.

    Each segment is the unique quintic matching position, velocity and acceleration at both
    ends: the sampling joint_trajectory_controller uses when all three are given. ``times``
    are absolute (s) and strictly increasing; a sample before the first point or after the
    last one is an error for the caller to avoid (see :meth:`covers`).
    """

    def __init__(
        self,
        times: list[float],
        positions: list[tuple[float, float]],
        velocities: list[tuple[float, float]],
        accelerations: list[tuple[float, float]],
    ) -> None:
        self.times = times
        self._p = positions
        self._v = velocities
        self._a = accelerations

    @property
    def start(self) -> float:
        """Time of the first point."""
        return self.times[0]

    @property
    def end(self) -> float:
        """Time of the last point."""
        return self.times[-1]

    def covers(self, t: float) -> bool:
        """True when t lies within the points' time span."""
        return self.times[0] <= t <= self.times[-1]

    def sample(self, t: float) -> Reference:
        """Position, velocity and acceleration of both joints at time t."""
        times = self.times
        if len(times) == 1:
            (p1, p2), (v1, v2), (a1, a2) = self._p[0], self._v[0], self._a[0]
            return p1, p2, v1, v2, a1, a2
        i = min(max(bisect.bisect_right(times, t) - 1, 0), len(times) - 2)
        h = times[i + 1] - times[i]
        tau = t - times[i]
        out = []
        for j in range(2):
            out.append(_quintic(
                self._p[i][j], self._v[i][j], self._a[i][j],
                self._p[i + 1][j], self._v[i + 1][j], self._a[i + 1][j], h, tau,
            ))
        return out[0][0], out[1][0], out[0][1], out[1][1], out[0][2], out[1][2]


def _quintic(
    p0: float, v0: float, a0: float, p1: float, v1: float, a1: float, h: float, tau: float
) -> tuple[float, float, float]:
    """Value, first and second derivative at tau of the quintic through both end conditions."""
    h2 = h * h
    dp = p1 - p0
    c3 = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h2) / (2.0 * h2 * h)
    c4 = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h2) / (2.0 * h2 * h2)
    c5 = (12.0 * dp - 6.0 * (v1 + v0) * h + (a1 - a0) * h2) / (2.0 * h2 * h2 * h)
    c2 = 0.5 * a0
    t = tau
    pos = p0 + t * (v0 + t * (c2 + t * (c3 + t * (c4 + t * c5))))
    vel = v0 + t * (2.0 * c2 + t * (3.0 * c3 + t * (4.0 * c4 + t * 5.0 * c5)))
    acc = 2.0 * c2 + t * (6.0 * c3 + t * (12.0 * c4 + t * 20.0 * c5))
    return pos, vel, acc


def sample_points(
    source: SinusoidalTrajectory, start: float, end: float, period: float
) -> tuple[list[float], list[Reference]]:
    """Points of ``source`` every ``period`` s from ``start``, the last exactly at ``end``."""
    n = max(1, math.ceil((end - start) / period - 1e-9))
    times = [start + i * period for i in range(n)] + [end]
    return times, [source.sample(t) for t in times]
