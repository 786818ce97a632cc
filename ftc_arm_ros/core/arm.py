"""Planar two-link arm with uniform rods: M(q), C(q, qdot), G(q) of eq. (1)-(4), and RK4.

The simulation runs the compiled :class:`~ftc_arm_ros.core.arms.AnalyticArm`; this module keeps
the parameters, the folded constants it is built from, and the same closed form as scalar float
code for what needs one state at a time: the config's torque bounds, the detector's base
parameters, the energy and skew-symmetry checks, and the bit-for-bit reference the tests hold
the compiled arm to. The array functions (:func:`mass_matrix` and friends) wrap it.

Coriolis convention. With uniform rods (centre of mass at l_i / 2, inertia m_i l_i^2 / 12)
the Christoffel symbols of M give h = m2 l1 l2 sin(q2) / 2 in

    C = [[-h qdot2, -h (qdot1 + qdot2)], [h qdot1, 0]],

so that Mdot - 2C is skew-symmetric and an unforced arm conserves energy. The paper's
eq. (3) prints h = m2 l^2 sin(q2), twice as large; ``coriolis="paper"`` reproduces that
(with l^2 read as l1 l2), for comparison only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .types import FloatArray

CoriolisForm = Literal["consistent", "paper"]
State = tuple[float, float, float, float]  # q1, q2, qdot1, qdot2


@dataclass(frozen=True)
class ArmParams:
    """Physical parameters of the arm (Table 1 by default)."""

    m1: float = 1.0
    m2: float = 0.8
    l1: float = 0.5
    l2: float = 0.4
    g: float = 9.81
    coriolis: CoriolisForm = "consistent"


@dataclass(frozen=True)
class ArmModel:
    """Dynamics of the arm as plain functions of floats; constants folded once."""

    params: ArmParams
    _a: float = field(init=False, repr=False)
    _b: float = field(init=False, repr=False)
    _d: float = field(init=False, repr=False)
    _h: float = field(init=False, repr=False)
    _g1: float = field(init=False, repr=False)
    _g2: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p = self.params
        b = p.m2 * p.l1 * p.l2
        # M11 = a + b c2, M12 = d + b/2 c2, M22 = d
        object.__setattr__(self, "_a", p.m1 * p.l1**2 / 3.0 + p.m2 * (p.l1**2 + p.l2**2 / 3.0))
        object.__setattr__(self, "_b", b)
        object.__setattr__(self, "_d", p.m2 * p.l2**2 / 3.0)
        object.__setattr__(self, "_h", b / 2.0 if p.coriolis == "consistent" else b)
        object.__setattr__(self, "_g1", (p.m1 / 2.0 + p.m2) * p.g * p.l1)
        object.__setattr__(self, "_g2", p.m2 * p.g * p.l2 / 2.0)

    def terms(
        self, q1: float, q2: float, v1: float, v2: float
    ) -> tuple[float, float, float, float, float, float, float]:
        """M11, M12, M22, (C qdot)_1, (C qdot)_2, G1, G2 at one state."""
        c2 = math.cos(q2)
        hs = self._h * math.sin(q2)
        g12 = self._g2 * math.cos(q1 + q2)
        return (
            self._a + self._b * c2,
            self._d + 0.5 * self._b * c2,
            self._d,
            -hs * v2 * (2.0 * v1 + v2),
            hs * v1 * v1,
            self._g1 * math.cos(q1) + g12,
            g12,
        )

    def acceleration(
        self, q1: float, q2: float, v1: float, v2: float, tau1: float, tau2: float
    ) -> tuple[float, float]:
        """Qddot = M^-1 (tau - C qdot - G), by Cramer's rule."""
        c2 = math.cos(q2)
        hs = self._h * math.sin(q2)
        g12 = self._g2 * math.cos(q1 + q2)
        m11 = self._a + self._b * c2
        m12 = self._d + 0.5 * self._b * c2
        m22 = self._d
        r1 = tau1 + hs * v2 * (2.0 * v1 + v2) - self._g1 * math.cos(q1) - g12
        r2 = tau2 - hs * v1 * v1 - g12
        det = m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

    def rk4_step(self, x: State, tau1: float, tau2: float, dt: float) -> State:
        """One classical Runge-Kutta step with the torque held constant over the step."""
        acc = self.acceleration
        q1, q2, v1, v2 = x
        a1, b1 = acc(q1, q2, v1, v2, tau1, tau2)
        h = 0.5 * dt
        k2q1, k2q2 = v1 + h * a1, v2 + h * b1
        a2, b2 = acc(q1 + h * v1, q2 + h * v2, k2q1, k2q2, tau1, tau2)
        k3q1, k3q2 = v1 + h * a2, v2 + h * b2
        a3, b3 = acc(q1 + h * k2q1, q2 + h * k2q2, k3q1, k3q2, tau1, tau2)
        k4q1, k4q2 = v1 + dt * a3, v2 + dt * b3
        a4, b4 = acc(q1 + dt * k3q1, q2 + dt * k3q2, k4q1, k4q2, tau1, tau2)
        s = dt / 6.0
        return (
            q1 + s * (v1 + 2.0 * (k2q1 + k3q1) + k4q1),
            q2 + s * (v2 + 2.0 * (k2q2 + k3q2) + k4q2),
            v1 + s * (a1 + 2.0 * (a2 + a3) + a4),
            v2 + s * (b1 + 2.0 * (b2 + b3) + b4),
        )

    def energy(self, q1: float, q2: float, v1: float, v2: float) -> float:
        """Kinetic plus potential energy in J (potential zero with both links horizontal)."""
        m11, m12, m22, *_ = self.terms(q1, q2, v1, v2)
        kinetic = 0.5 * (m11 * v1 * v1 + 2.0 * m12 * v1 * v2 + m22 * v2 * v2)
        return kinetic + self._g1 * math.sin(q1) + self._g2 * math.sin(q1 + q2)


def _pair(x: ArrayLike, name: str) -> tuple[float, float]:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (2,):
        raise ValueError(f"{name} must have shape (2,), got {arr.shape}")
    return float(arr[0]), float(arr[1])


def mass_matrix(model: ArmModel, q: ArrayLike) -> FloatArray:
    """M(q) of eq. (2) as a 2x2 array."""
    q1, q2 = _pair(q, "q")
    m11, m12, m22, *_ = model.terms(q1, q2, 0.0, 0.0)
    return np.array([[m11, m12], [m12, m22]])


def coriolis_matrix(model: ArmModel, q: ArrayLike, qdot: ArrayLike) -> FloatArray:
    """C(q, qdot) of eq. (3) in the model's convention, as a 2x2 array."""
    _, q2 = _pair(q, "q")
    v1, v2 = _pair(qdot, "qdot")
    hs = model._h * math.sin(q2)
    return np.array([[-hs * v2, -hs * (v1 + v2)], [hs * v1, 0.0]])


def gravity_vector(model: ArmModel, q: ArrayLike) -> FloatArray:
    """G(q) of eq. (4)."""
    q1, q2 = _pair(q, "q")
    *_, g1, g2 = model.terms(q1, q2, 0.0, 0.0)
    return np.array([g1, g2])


def forward_dynamics(model: ArmModel, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike) -> FloatArray:
    """Qddot solving eq. (1) for the given torque."""
    q1, q2 = _pair(q, "q")
    v1, v2 = _pair(qdot, "qdot")
    t1, t2 = _pair(tau, "tau")
    return np.array(model.acceleration(q1, q2, v1, v2, t1, t2))
