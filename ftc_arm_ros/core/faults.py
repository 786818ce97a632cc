"""Actuator loss of effectiveness (eq. 5-6) and the bounded disturbance d."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .stamps import to_ns


def reached(t: float, t_event: float) -> bool:
    """Whether t >= t_event, compared as whole nanoseconds, the resolution of ROS stamps.

    Sim time is k dt in the core and the plant, but a node that reads it back from a stamp
    gets the nearest nanosecond; comparing both at that resolution keeps every node's "has
    the fault happened" answer the same at every step.
    """
    if not (abs(t) < 1e9 and abs(t_event) < 1e9):  # beyond 30 years (or inf): no rounding needed
        return t >= t_event
    return to_ns(t) >= to_ns(t_event)


@dataclass(frozen=True)
class StepFault:
    """alpha(t) = 1 before ``fault_time`` and ``alpha_fault`` from it on (eq. 6).

    A negative ``fault_time`` means the arm never faults.
    """

    alpha_fault: tuple[float, float] = (0.5, 0.7)
    fault_time: float = 4.0

    def active(self, t: float) -> bool:
        """True from the first instant t >= fault_time."""
        return self.fault_time >= 0.0 and reached(t, self.fault_time)

    def alpha(self, t: float) -> tuple[float, float]:
        """True actuator effectiveness at time t."""
        return self.alpha_fault if self.active(t) else (1.0, 1.0)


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

    Draws happen once per call of :meth:`at`, in call order, so a plant that calls it once
    per step reproduces the offline simulation exactly.
    """

    def __init__(self, params: DisturbanceParams) -> None:
        self.params = params
        self.noisy = any(s > 0.0 for s in params.noise_std)
        """True when noise is drawn: the generator then moves at every call of :meth:`at`."""
        self._rng = np.random.default_rng(params.seed)

    def snapshot(self) -> dict[str, Any]:
        """The noise generator's position (JSON-able), so a resumed plant draws what it would have."""
        return dict(self._rng.bit_generator.state)

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue the noise stream from a :meth:`snapshot`."""
        self._rng.bit_generator.state = dict(state)

    def at(self, t: float) -> tuple[float, float]:
        """Disturbance torque for the step starting at time t."""
        p = self.params
        d1 = p.amplitude[0] * math.sin(p.frequency[0] * t + p.phase[0])
        d2 = p.amplitude[1] * math.sin(p.frequency[1] * t + p.phase[1])
        if self.noisy:
            n1, n2 = self._rng.standard_normal(2)
            d1 += p.noise_std[0] * float(n1)
            d2 += p.noise_std[1] * float(n2)
        return d1, d2
