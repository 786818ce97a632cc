"""Sinusoidal joint reference with analytic velocity and acceleration."""

from __future__ import annotations

import math
from dataclasses import dataclass

Reference = tuple[float, float, float, float, float, float]  # q_d1, q_d2, v_d1, v_d2, a_d1, a_d2


@dataclass(frozen=True)
class SinusoidalTrajectory:
    """q_d,i(t) = offset_i + amplitude_i sin(frequency_i t + phase_i), frequency in rad/s."""

    amplitude: tuple[float, float]
    frequency: tuple[float, float]
    phase: tuple[float, float] = (0.0, 0.0)
    offset: tuple[float, float] = (0.0, 0.0)

    def sample(self, t: float) -> Reference:
        """Position, velocity and acceleration of both joints at time t."""
        a1, a2 = self.amplitude
        w1, w2 = self.frequency
        s1, c1 = math.sin(w1 * t + self.phase[0]), math.cos(w1 * t + self.phase[0])
        s2, c2 = math.sin(w2 * t + self.phase[1]), math.cos(w2 * t + self.phase[1])
        return (
            self.offset[0] + a1 * s1,
            self.offset[1] + a2 * s2,
            a1 * w1 * c1,
            a2 * w2 * c2,
            -a1 * w1 * w1 * s1,
            -a2 * w2 * w2 * s2,
        )
