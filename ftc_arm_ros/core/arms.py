"""One arm interface over a batch of states, whatever computes the dynamics.

Why. Controllers, detectors and the plant need M(q), C(q, qdot) qdot + G(q) and the forward
dynamics; the paper's arm has them in closed form (:mod:`~ftc_arm_ros.core.arm`), any other arm
gets them from its URDF through pinocchio (:class:`~ftc_arm_ros.core.urdf.UrdfArm`). :class:`Arm`
is what both offer, over a leading batch axis of B lanes (one state, and one set of parameters,
per lane), so the same law or integrator runs on either and on many runs at once.

Shapes: q, qdot, tau are (B, n) float64 with B == ``arm.size``; matrices are (B, n, n).

Equality guarantee. Lane i of :class:`AnalyticArm` repeats the scalar arithmetic of
``ArmModel(params[i])`` operation for operation (numpy's float64 ufuncs are the IEEE operations
of Python floats, and np.sin/np.cos give math.sin/math.cos's bits on this platform), and
:func:`rk4_step` groups its stages as ``ArmModel.rk4_step`` does, so a lane's floats are the
scalar model's bit for bit (test/test_arms.py checks it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from .arm import ArmModel, ArmParams
from .errors import ConfigError
from .types import FloatArray


@runtime_checkable
class Arm(Protocol):
    """Rigid-arm dynamics M(q) qddot + C(q, qdot) qdot + G(q) = tau for B lanes at once."""

    @property
    def n(self) -> int:
        """Number of actuated joints."""
        ...

    @property
    def size(self) -> int:
        """Number of lanes B the arm was built for; every input has B rows."""
        ...

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints in the order of the columns of q, qdot and tau."""
        ...

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """M(q), (B, n, n), symmetric."""
        ...

    def bias(self, q: ArrayLike, qdot: ArrayLike) -> FloatArray:
        """C(q, qdot) qdot + G(q), (B, n): the torque that holds the arm at zero acceleration."""
        ...

    def gravity(self, q: ArrayLike) -> FloatArray:
        """G(q), (B, n)."""
        ...

    def terms(self, q: ArrayLike, qdot: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """M(q) and the bias together: a computed-torque law needs both at each step."""
        ...

    def acceleration(self, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Forward dynamics qddot = M^-1 (tau - bias), (B, n)."""
        ...

    def inverse_dynamics(self, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> FloatArray:
        """M(q) qddot + C(q, qdot) qdot + G(q), (B, n): every model-based law's torque in one call."""
        ...


def lanes(x: ArrayLike, name: str, size: int, n: int) -> FloatArray:
    """``x`` as a (size, n) float64 array, or a ValueError naming ``name`` and both shapes."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape != (size, n):
        raise ValueError(f"{name} must have shape ({size}, {n}) (lanes, joints), got {arr.shape}")
    return arr


def rk4_step(
    arm: Arm, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike, dt: float
) -> tuple[FloatArray, FloatArray]:
    """One classical Runge-Kutta step of every lane, the torque held over the step.

    The stages and their grouping are ``ArmModel.rk4_step``'s, so the analytic arm gives the
    scalar model's floats exactly.
    """
    q0 = lanes(q, "q", arm.size, arm.n)
    v = lanes(qdot, "qdot", arm.size, arm.n)
    u = lanes(tau, "tau", arm.size, arm.n)
    acc = arm.acceleration
    a1 = acc(q0, v, u)
    h = 0.5 * dt
    k2q = v + h * a1
    a2 = acc(q0 + h * v, k2q, u)
    k3q = v + h * a2
    a3 = acc(q0 + h * k2q, k3q, u)
    k4q = v + dt * a3
    a4 = acc(q0 + dt * k3q, k4q, u)
    s = dt / 6.0
    return q0 + s * (v + 2.0 * (k2q + k3q) + k4q), v + s * (a1 + 2.0 * (a2 + a3) + a4)


def _column(models: Sequence[ArmModel], name: str) -> FloatArray:
    return np.array([getattr(m, name) for m in models], dtype=np.float64)


@dataclass(frozen=True)
class AnalyticArm:
    """The paper's two-link arm for B lanes, each with its own :class:`ArmParams`.

    The constants are ``ArmModel``'s own folded ones, one per lane, and every formula keeps the
    scalar code's operation order, so lane i is ``ArmModel(params[i])`` bit for bit.
    """

    params: Sequence[ArmParams]
    _a: FloatArray = field(init=False, repr=False, compare=False)
    _b: FloatArray = field(init=False, repr=False, compare=False)
    _d: FloatArray = field(init=False, repr=False, compare=False)
    _h: FloatArray = field(init=False, repr=False, compare=False)
    _g1: FloatArray = field(init=False, repr=False, compare=False)
    _g2: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        params = tuple(self.params)
        if not params:
            raise ConfigError("params: an AnalyticArm needs at least one lane (one ArmParams), got none")
        for i, p in enumerate(params):
            if not isinstance(p, ArmParams):
                raise TypeError(f"params[{i}] must be an ArmParams, got {type(p).__name__}")
        models = [ArmModel(p) for p in params]
        object.__setattr__(self, "params", params)
        for name in ("_a", "_b", "_d", "_h", "_g1", "_g2"):
            object.__setattr__(self, name, _column(models, name))

    @property
    def n(self) -> int:
        """Two joints."""
        return 2

    @property
    def size(self) -> int:
        """One lane per ArmParams."""
        return len(self.params)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The names the ROS topics use for the paper arm."""
        return ("joint1", "joint2")

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """M(q) of eq. (2): M11 = a + b c2, M12 = d + b/2 c2, M22 = d."""
        q = lanes(q, "q", self.size, 2)
        c2 = np.cos(q[:, 1])
        m = np.empty((self.size, 2, 2))
        m[:, 0, 0] = self._a + self._b * c2
        m[:, 0, 1] = m[:, 1, 0] = self._d + 0.5 * self._b * c2
        m[:, 1, 1] = self._d
        return m

    def gravity(self, q: ArrayLike) -> FloatArray:
        """G(q) of eq. (4)."""
        q = lanes(q, "q", self.size, 2)
        g12 = self._g2 * np.cos(q[:, 0] + q[:, 1])
        out = np.empty((self.size, 2))
        out[:, 0] = self._g1 * np.cos(q[:, 0]) + g12
        out[:, 1] = g12
        return out

    def bias(self, q: ArrayLike, qdot: ArrayLike) -> FloatArray:
        """C(q, qdot) qdot + G(q), each term as ``ArmModel.terms`` computes it."""
        return self.terms(q, qdot)[1]

    def _at(self, q: ArrayLike, qdot: ArrayLike) -> _State:
        """What every term below is made of at (q, qdot), each as ``ArmModel`` computes it."""
        q = lanes(q, "q", self.size, 2)
        v = lanes(qdot, "qdot", self.size, 2)
        q1, q2 = q[:, 0], q[:, 1]
        c2 = np.cos(q2)
        return _State(v[:, 0], v[:, 1], self._h * np.sin(q2), self._g2 * np.cos(q1 + q2), self._g1 * np.cos(q1),
                      self._a + self._b * c2, self._d + 0.5 * self._b * c2)

    def terms(self, q: ArrayLike, qdot: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """M(q) and C qdot + G sharing cos(q2) and sin(q2)."""
        t = self._at(q, qdot)
        m = np.empty((self.size, 2, 2))
        m[:, 0, 0] = t.m11
        m[:, 0, 1] = m[:, 1, 0] = t.m12
        m[:, 1, 1] = self._d
        out = np.empty((self.size, 2))
        out[:, 0] = -t.hs * t.v2 * (2.0 * t.v1 + t.v2) + (t.g1c + t.g12)
        out[:, 1] = t.hs * t.v1 * t.v1 + t.g12
        return m, out

    def inverse_dynamics(self, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> FloatArray:
        """M qddot + C qdot + G summed as the scalar laws sum it: ((M11 r1 + M12 r2) + (C qdot)_1) + G1."""
        t = self._at(q, qdot)
        r = lanes(qddot, "qddot", self.size, 2)
        r1, r2 = r[:, 0], r[:, 1]
        out = np.empty((self.size, 2))
        out[:, 0] = t.m11 * r1 + t.m12 * r2 + -t.hs * t.v2 * (2.0 * t.v1 + t.v2) + (t.g1c + t.g12)
        out[:, 1] = t.m12 * r1 + self._d * r2 + t.hs * t.v1 * t.v1 + t.g12
        return out

    def acceleration(self, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Qddot = M^-1 (tau - C qdot - G) by Cramer's rule, as ``ArmModel.acceleration``."""
        t = self._at(q, qdot)
        u = lanes(tau, "tau", self.size, 2)
        m22 = self._d
        r1 = u[:, 0] + t.hs * t.v2 * (2.0 * t.v1 + t.v2) - t.g1c - t.g12
        r2 = u[:, 1] - t.hs * t.v1 * t.v1 - t.g12
        det = t.m11 * m22 - t.m12 * t.m12
        out = np.empty((self.size, 2))
        out[:, 0] = (m22 * r1 - t.m12 * r2) / det
        out[:, 1] = (t.m11 * r2 - t.m12 * r1) / det
        return out


class _State(NamedTuple):
    """The analytic arm's shared factors at one state of every lane: velocities, h sin q2, gravity, M."""

    v1: FloatArray
    v2: FloatArray
    hs: FloatArray
    g12: FloatArray
    g1c: FloatArray
    """g1 cos q1: G1 = g1c + g12."""
    m11: FloatArray
    m12: FloatArray


def analytic_arm(params: ArmParams | Sequence[ArmParams]) -> AnalyticArm:
    """An :class:`AnalyticArm` of one lane (one ArmParams) or of one lane per ArmParams."""
    return AnalyticArm((params,) if isinstance(params, ArmParams) else params)
