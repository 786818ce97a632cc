"""The paper arm's lane loops behind :class:`~ftc_arm_ros.core.arms.AnalyticArm`.

Why. Written as (B, 2) numpy expressions, the arm spent ten times its arithmetic in per-call
overhead at B = 1, and a dozen passes over memory at large B; one compiled loop over the lanes
does neither. Each kernel repeats, for one lane, the expressions of the numpy code it replaced:
the same operations, order and parenthesisation (no fastmath, so no fused multiply-add or
reassociation), and math.sin/math.cos, the libm calls whose bits np.sin/np.cos match here. So
a lane is that code's floats, and those of the scalar reference in the tests
(test/reference_arm.py), bit for bit.

Every array argument is typed read-only and of any layout ('A'): one compiled version takes the
engine's ``x[:, :n]`` views, read-only arrays and contiguous ones without a copy, and the
signatures are compiled (or loaded from the cache) once, at import. The shape checks with
their messages are the caller's; a kernel only refuses arrays it would read past the end of.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar

import numba
import numpy as np
from numba import types

from ..types import FloatArray

CONSTANTS = ("_a", "_b", "_d", "_h", "_g1", "_g2")
"""``ArmModel``'s folded constants in the order of the columns of ``k``, the (B, 6) array every kernel takes."""

_Kernel = TypeVar("_Kernel", bound=Callable[..., object])
_LANES = types.Array(types.float64, 2, "A", readonly=True)


def _compiled(*argtypes: types.Type) -> Callable[[_Kernel], _Kernel]:
    """``numba.njit`` with ``cache=True``, typed for mypy (numba's decorators are unannotated).

    With ``argtypes``, the kernel is compiled for them alone at import; without, on its first use
    by a kernel (a helper, inlined there). ``error_model="numpy"``: a zero divisor gives inf or NaN
    as the numpy code did, not a ZeroDivisionError.
    """
    jit: Callable[..., Callable[[_Kernel], _Kernel]] = numba.njit
    options = {"cache": True, "error_model": "numpy"}
    return jit(argtypes, **options) if argtypes else jit(**options)


@_compiled()
def _check(k: FloatArray, shapes: tuple[tuple[int, ...], ...]) -> None:
    """ValueError unless ``k`` is (B, 6) and every shape (B, 2): a loop past an array's end reads memory, not raises."""
    if k.shape[1] != len(CONSTANTS):
        raise ValueError("an arm kernel's constants must be (B, 6)")
    for shape in shapes:
        if shape[0] != k.shape[0] or shape[1] != 2:
            raise ValueError("an arm kernel's input must be (B, 2), B the constants' rows")


@_compiled()
def _factors(k: FloatArray, i: int, q1: float, q2: float) -> tuple[float, float, float, float, float]:
    """Lane i's h sin q2, g2 cos(q1 + q2), g1 cos q1, M11 and M12: what every term is made of."""
    c2 = math.cos(q2)
    return (k[i, 3] * math.sin(q2), k[i, 5] * math.cos(q1 + q2), k[i, 4] * math.cos(q1),
            k[i, 0] + k[i, 1] * c2, k[i, 2] + 0.5 * k[i, 1] * c2)


@_compiled()
def _acceleration(k: FloatArray, i: int, q1: float, q2: float, v1: float, v2: float,
                  u1: float, u2: float) -> tuple[float, float]:
    """Lane i's qddot by Cramer's rule: the one formula the single call and the four RK4 stages share."""
    hs, g12, g1c, m11, m12 = _factors(k, i, q1, q2)
    m22 = k[i, 2]
    r1 = u1 + hs * v2 * (2.0 * v1 + v2) - g1c - g12
    r2 = u2 - hs * v1 * v1 - g12
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


@_compiled(_LANES, _LANES)
def mass_matrix(k: FloatArray, q: FloatArray) -> FloatArray:
    """M(q), (B, 2, 2); M12 is computed once and stored twice, so M is exactly symmetric."""
    _check(k, (q.shape,))
    m = np.empty((q.shape[0], 2, 2))
    for i in range(q.shape[0]):
        c2 = math.cos(q[i, 1])
        m[i, 0, 0] = k[i, 0] + k[i, 1] * c2
        m12 = k[i, 2] + 0.5 * k[i, 1] * c2
        m[i, 0, 1] = m12
        m[i, 1, 0] = m12
        m[i, 1, 1] = k[i, 2]
    return m


@_compiled(_LANES, _LANES)
def gravity(k: FloatArray, q: FloatArray) -> FloatArray:
    """G(q), (B, 2)."""
    _check(k, (q.shape,))
    out = np.empty((q.shape[0], 2))
    for i in range(q.shape[0]):
        g12 = k[i, 5] * math.cos(q[i, 0] + q[i, 1])
        out[i, 0] = k[i, 4] * math.cos(q[i, 0]) + g12
        out[i, 1] = g12
    return out


@_compiled(_LANES, _LANES, _LANES)
def terms(k: FloatArray, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
    """M(q) and C qdot + G from one evaluation of the shared factors."""
    _check(k, (q.shape, v.shape))
    m = np.empty((q.shape[0], 2, 2))
    out = np.empty((q.shape[0], 2))
    for i in range(q.shape[0]):
        v1, v2 = v[i, 0], v[i, 1]
        hs, g12, g1c, m11, m12 = _factors(k, i, q[i, 0], q[i, 1])
        m[i, 0, 0] = m11
        m[i, 0, 1] = m12
        m[i, 1, 0] = m12
        m[i, 1, 1] = k[i, 2]
        out[i, 0] = -hs * v2 * (2.0 * v1 + v2) + (g1c + g12)
        out[i, 1] = hs * v1 * v1 + g12
    return m, out


@_compiled(_LANES, _LANES, _LANES, _LANES)
def inverse_dynamics(k: FloatArray, q: FloatArray, v: FloatArray, r: FloatArray) -> FloatArray:
    """M r + C qdot + G, (B, 2), summed ((M11 r1 + M12 r2) + (C qdot)_1) + G1 as the scalar laws sum it."""
    _check(k, (q.shape, v.shape, r.shape))
    out = np.empty((q.shape[0], 2))
    for i in range(q.shape[0]):
        v1, v2, r1, r2 = v[i, 0], v[i, 1], r[i, 0], r[i, 1]
        hs, g12, g1c, m11, m12 = _factors(k, i, q[i, 0], q[i, 1])
        out[i, 0] = m11 * r1 + m12 * r2 + -hs * v2 * (2.0 * v1 + v2) + (g1c + g12)
        out[i, 1] = m12 * r1 + k[i, 2] * r2 + hs * v1 * v1 + g12
    return out


@_compiled(_LANES, _LANES, _LANES, _LANES)
def acceleration(k: FloatArray, q: FloatArray, v: FloatArray, u: FloatArray) -> FloatArray:
    """Qddot = M^-1 (u - C qdot - G), (B, 2)."""
    _check(k, (q.shape, v.shape, u.shape))
    out = np.empty((q.shape[0], 2))
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1] = _acceleration(k, i, q[i, 0], q[i, 1], v[i, 0], v[i, 1], u[i, 0], u[i, 1])
    return out


@_compiled(_LANES, _LANES, _LANES, _LANES, types.float64)
def rk4(k: FloatArray, q: FloatArray, v: FloatArray, u: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """One RK4 step of every lane, its stages grouped as ``arms.rk4_step`` groups them on (B, n) arrays.

    Why fused: the generic step is four acceleration calls and some twenty array expressions;
    here a lane's state stays in registers through all four stages.
    """
    _check(k, (q.shape, v.shape, u.shape))
    qn = np.empty((q.shape[0], 2))
    vn = np.empty((q.shape[0], 2))
    h = 0.5 * dt
    s = dt / 6.0
    for i in range(q.shape[0]):
        q1, q2, v1, v2, u1, u2 = q[i, 0], q[i, 1], v[i, 0], v[i, 1], u[i, 0], u[i, 1]
        a11, a12 = _acceleration(k, i, q1, q2, v1, v2, u1, u2)
        k2q1, k2q2 = v1 + h * a11, v2 + h * a12
        a21, a22 = _acceleration(k, i, q1 + h * v1, q2 + h * v2, k2q1, k2q2, u1, u2)
        k3q1, k3q2 = v1 + h * a21, v2 + h * a22
        a31, a32 = _acceleration(k, i, q1 + h * k2q1, q2 + h * k2q2, k3q1, k3q2, u1, u2)
        k4q1, k4q2 = v1 + dt * a31, v2 + dt * a32
        a41, a42 = _acceleration(k, i, q1 + dt * k3q1, q2 + dt * k3q2, k4q1, k4q2, u1, u2)
        qn[i, 0] = q1 + s * (v1 + 2.0 * (k2q1 + k3q1) + k4q1)
        qn[i, 1] = q2 + s * (v2 + 2.0 * (k2q2 + k3q2) + k4q2)
        vn[i, 0] = v1 + s * (a11 + 2.0 * (a21 + a31) + a41)
        vn[i, 1] = v2 + s * (a12 + 2.0 * (a22 + a32) + a42)
    return qn, vn
