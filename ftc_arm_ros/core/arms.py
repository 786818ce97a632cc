"""One arm interface over a batch of states, whatever computes the dynamics.

Why. Controllers, detectors and the plant need M(q), C(q, qdot) qdot + G(q) and the forward
dynamics; the paper's arm has them in closed form (:mod:`~ftc_arm_ros.core.arm`), any other arm
gets them from its URDF through pinocchio (:class:`~ftc_arm_ros.core.urdf.UrdfArm`). :class:`Arm`
is what both offer, over a leading batch axis of B lanes (one state, and one set of parameters,
per lane), so the same law or integrator runs on either and on many runs at once.

Shapes: q, qdot, tau are (B, n) float64 with B == ``arm.size``; matrices are (B, n, n).

An arm may also step itself (:class:`SteppingArm`): :func:`rk4_step` then makes one call
instead of four accelerations and their stage arithmetic; the analytic arm does.

Equality guarantee. Lane i of :class:`AnalyticArm` is the closed form on ``ArmModel(params[i])``'s
folded constants, and its compiled loops (:mod:`~ftc_arm_ros.core.kernels.arm`) make the IEEE
operations of Python floats in a fixed order and call the same libm sin and cos; :func:`rk4_step`
and the analytic arm's fused step group their stages the same way (h = dt/2, k2 = v + h a1,
k3 = v + h a2, k4 = v + dt a3, then q + dt/6 (v + 2 (k2 + k3) + k4)). So a lane's floats are
those of the scalar reference in the tests (test/reference_arm.py) bit for bit (test/test_arms.py
checks it).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, cast, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from .arm import ArmModel, ArmParams
from .errors import ConfigError

if TYPE_CHECKING:
    from .kernels import arm as kernels
else:
    class _LoadOnUse:
        """The compiled loops, imported at their first use, which then binds them here for good.

        A process that builds no analytic arm (the bag recorder, the trajectory generator, the
        CLI's argument parsing) so pays neither numba's import nor the kernels' load (0.5 s).
        """

        def __getattr__(self, name: str) -> Any:
            from .kernels import arm

            globals()["kernels"] = arm
            return getattr(arm, name)

    kernels = _LoadOnUse()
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


@runtime_checkable
class SteppingArm(Protocol):
    """An arm that offers its own RK4 step, which :func:`rk4_step` then uses.

    The step must give :func:`rk4_step`'s generic floats (the same stages, grouped the same way),
    only faster; it checks its inputs' shapes with :func:`lanes`, as the generic step does.
    """

    def rk4(self, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike, dt: float) -> tuple[FloatArray, FloatArray]:
        """(q, qdot) one step of ``dt`` later, the torque held over the step, each (B, n)."""
        ...


_FLOAT64 = np.dtype(np.float64)


def lanes(x: ArrayLike, name: str, size: int, n: int) -> FloatArray:
    """``x`` as a (size, n) float64 array, or a ValueError naming ``name`` and both shapes.

    An array that already is one is returned as it is, views included, after three cheap tests:
    every call of an arm's rule makes this check, at B = 1 as often as the rule's arithmetic.
    """
    if type(x) is np.ndarray and x.dtype is _FLOAT64 and x.shape == (size, n):
        return x
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape != (size, n):
        raise ValueError(f"{name} must have shape ({size}, {n}) (lanes, joints), got {arr.shape}")
    return arr


@functools.cache
def _steps_itself(kind: type) -> bool:
    """Whether arms of this class step themselves, asked once per class: a protocol isinstance costs microseconds."""
    return issubclass(kind, SteppingArm)


def rk4_step(
    arm: Arm, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike, dt: float
) -> tuple[FloatArray, FloatArray]:
    """One classical Runge-Kutta step of every lane, the torque held over the step.

    The stages and their grouping are the scalar reference's in the tests (test/reference_arm.py),
    so the analytic arm gives its floats exactly. A :class:`SteppingArm` takes the step itself.
    """
    if _steps_itself(type(arm)):
        return cast(SteppingArm, arm).rk4(q, qdot, tau, dt)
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


@dataclass(frozen=True)
class AnalyticArm:
    """The paper's two-link arm for B lanes, each with its own :class:`ArmParams`.

    The constants are ``ArmModel``'s own folded ones, one row per lane, and every formula keeps
    one fixed operation order, so lane i is the scalar reference in the tests (test/reference_arm.py)
    on ``ArmModel(params[i])`` bit for bit. The formulas are compiled loops
    (:mod:`~ftc_arm_ros.core.kernels.arm`); the methods check shapes.
    """

    params: Sequence[ArmParams]
    _k: FloatArray = field(init=False, repr=False, compare=False)
    _size: int = field(init=False, repr=False, compare=False)
    """(B, 6): each lane's ``ArmModel`` constants, in the columns ``kernels.CONSTANTS`` names."""

    def __post_init__(self) -> None:
        params = tuple(self.params)
        if not params:
            raise ConfigError("params: an AnalyticArm needs at least one lane (one ArmParams), got none")
        for i, p in enumerate(params):
            if not isinstance(p, ArmParams):
                raise TypeError(f"params[{i}] must be an ArmParams, got {type(p).__name__}")
        models = [ArmModel(p) for p in params]
        k = np.array([[getattr(m, name) for name in kernels.CONSTANTS] for m in models], dtype=np.float64)
        k.flags.writeable = False
        object.__setattr__(self, "params", params)
        object.__setattr__(self, "_k", k)
        object.__setattr__(self, "_size", len(params))

    @property
    def n(self) -> int:
        """Two joints."""
        return 2

    @property
    def size(self) -> int:
        """One lane per ArmParams (kept: every rule's shape check asks for it)."""
        return self._size

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The names the ROS topics use for the paper arm."""
        return ("joint1", "joint2")

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """M(q) of eq. (2): M11 = a + b c2, M12 = d + b/2 c2, M22 = d."""
        return kernels.mass_matrix(self._k, lanes(q, "q", self.size, 2))

    def gravity(self, q: ArrayLike) -> FloatArray:
        """G(q) of eq. (4)."""
        return kernels.gravity(self._k, lanes(q, "q", self.size, 2))

    def bias(self, q: ArrayLike, qdot: ArrayLike) -> FloatArray:
        """C(q, qdot) qdot + G(q), each term as :meth:`terms` computes it."""
        return self.terms(q, qdot)[1]

    def terms(self, q: ArrayLike, qdot: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """M(q) and C qdot + G sharing cos(q2) and sin(q2)."""
        return kernels.terms(self._k, lanes(q, "q", self.size, 2), lanes(qdot, "qdot", self.size, 2))

    def inverse_dynamics(self, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> FloatArray:
        """M qddot + C qdot + G summed as the scalar laws sum it: ((M11 r1 + M12 r2) + (C qdot)_1) + G1."""
        return kernels.inverse_dynamics(self._k, lanes(q, "q", self.size, 2), lanes(qdot, "qdot", self.size, 2),
                                        lanes(qddot, "qddot", self.size, 2))

    def acceleration(self, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Qddot = M^-1 (tau - C qdot - G) by Cramer's rule: r = tau - C qdot - G, det = M11 M22 - M12^2."""
        return kernels.acceleration(self._k, lanes(q, "q", self.size, 2), lanes(qdot, "qdot", self.size, 2),
                                    lanes(tau, "tau", self.size, 2))

    def rk4(self, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike, dt: float) -> tuple[FloatArray, FloatArray]:
        """:func:`rk4_step`'s floats in one compiled call: what makes the analytic arm a :class:`SteppingArm`."""
        return kernels.rk4(self._k, lanes(q, "q", self.size, 2), lanes(qdot, "qdot", self.size, 2),
                           lanes(tau, "tau", self.size, 2), float(dt))


def analytic_arm(params: ArmParams | Sequence[ArmParams]) -> AnalyticArm:
    """An :class:`AnalyticArm` of one lane (one ArmParams) or of one lane per ArmParams."""
    return AnalyticArm((params,) if isinstance(params, ArmParams) else params)
