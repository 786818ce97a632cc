"""The paper arm's closed form as scalar float code: the independent reference the tests hold the package to.

The package computes the dynamics once, in :class:`~ftc_arm_ros.core.arms.AnalyticArm` and its
compiled kernels (:mod:`~ftc_arm_ros.core.kernels.arm`). This module is a second, deliberately
separate copy of eq. (1)-(4) and RK4, written one state at a time in Python floats, for the tests
alone (the package never imports it):

- test/test_arm.py checks it against independent truths (symmetry, the Christoffel symbols of M,
  energy, the paper's printed equations, RK4's order);
- test/test_arms.py and others then hold the compiled arm to its floats bit for bit, so every
  operation here keeps the order and parenthesisation the kernels use: change one and the other
  together, or the bit-for-bit tests fail.

It reads only :class:`~ftc_arm_ros.core.arm.ArmModel`'s folded constants (M11 = a + b c2,
M12 = d + b/2 c2, M22 = d; h, g1, g2), the same inputs the kernels read.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ftc_arm_ros.core.arm import ArmModel, State
from ftc_arm_ros.core.types import FloatArray


def terms(
    model: ArmModel, q1: float, q2: float, v1: float, v2: float
) -> tuple[float, float, float, float, float, float, float]:
    """M11, M12, M22, (C qdot)_1, (C qdot)_2, G1, G2 at one state."""
    c2 = math.cos(q2)
    hs = model._h * math.sin(q2)
    g12 = model._g2 * math.cos(q1 + q2)
    return (
        model._a + model._b * c2,
        model._d + 0.5 * model._b * c2,
        model._d,
        -hs * v2 * (2.0 * v1 + v2),
        hs * v1 * v1,
        model._g1 * math.cos(q1) + g12,
        g12,
    )


def acceleration(
    model: ArmModel, q1: float, q2: float, v1: float, v2: float, tau1: float, tau2: float
) -> tuple[float, float]:
    """Qddot = M^-1 (tau - C qdot - G), by Cramer's rule."""
    c2 = math.cos(q2)
    hs = model._h * math.sin(q2)
    g12 = model._g2 * math.cos(q1 + q2)
    m11 = model._a + model._b * c2
    m12 = model._d + 0.5 * model._b * c2
    m22 = model._d
    r1 = tau1 + hs * v2 * (2.0 * v1 + v2) - model._g1 * math.cos(q1) - g12
    r2 = tau2 - hs * v1 * v1 - g12
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


def rk4_step(model: ArmModel, x: State, tau1: float, tau2: float, dt: float) -> State:
    """One classical Runge-Kutta step with the torque held constant over the step."""
    q1, q2, v1, v2 = x
    a1, b1 = acceleration(model, q1, q2, v1, v2, tau1, tau2)
    h = 0.5 * dt
    k2q1, k2q2 = v1 + h * a1, v2 + h * b1
    a2, b2 = acceleration(model, q1 + h * v1, q2 + h * v2, k2q1, k2q2, tau1, tau2)
    k3q1, k3q2 = v1 + h * a2, v2 + h * b2
    a3, b3 = acceleration(model, q1 + h * k2q1, q2 + h * k2q2, k3q1, k3q2, tau1, tau2)
    k4q1, k4q2 = v1 + dt * a3, v2 + dt * b3
    a4, b4 = acceleration(model, q1 + dt * k3q1, q2 + dt * k3q2, k4q1, k4q2, tau1, tau2)
    s = dt / 6.0
    return (
        q1 + s * (v1 + 2.0 * (k2q1 + k3q1) + k4q1),
        q2 + s * (v2 + 2.0 * (k2q2 + k3q2) + k4q2),
        v1 + s * (a1 + 2.0 * (a2 + a3) + a4),
        v2 + s * (b1 + 2.0 * (b2 + b3) + b4),
    )


def energy(model: ArmModel, q1: float, q2: float, v1: float, v2: float) -> float:
    """Kinetic plus potential energy in J (potential zero with both links horizontal)."""
    m11, m12, m22, *_ = terms(model, q1, q2, v1, v2)
    kinetic = 0.5 * (m11 * v1 * v1 + 2.0 * m12 * v1 * v2 + m22 * v2 * v2)
    return kinetic + model._g1 * math.sin(q1) + model._g2 * math.sin(q1 + q2)


def _pair(x: ArrayLike, name: str) -> tuple[float, float]:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (2,):
        raise ValueError(f"{name} must have shape (2,), got {arr.shape}")
    return float(arr[0]), float(arr[1])


def mass_matrix(model: ArmModel, q: ArrayLike) -> FloatArray:
    """M(q) of eq. (2) as a 2x2 array."""
    q1, q2 = _pair(q, "q")
    m11, m12, m22, *_ = terms(model, q1, q2, 0.0, 0.0)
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
    *_, g1, g2 = terms(model, q1, q2, 0.0, 0.0)
    return np.array([g1, g2])


def forward_dynamics(model: ArmModel, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike) -> FloatArray:
    """Qddot solving eq. (1) for the given torque."""
    q1, q2 = _pair(q, "q")
    v1, v2 = _pair(qdot, "qdot")
    t1, t2 = _pair(tau, "tau")
    return np.array(acceleration(model, q1, q2, v1, v2, t1, t2))
