"""Planar two-link arm with uniform rods: the parameters and folded constants of eq. (1)-(4).

This module holds what the arm is, not how it moves: :class:`ArmParams` (Table 1 by default)
and :class:`ArmModel`, the constants the closed form is written in, folded once (M11 = a + b c2,
M12 = d + b/2 c2, M22 = d; h, g1, g2). The dynamics themselves exist once in the package, in
:class:`~ftc_arm_ros.core.arms.AnalyticArm` and its compiled kernels
(:mod:`~ftc_arm_ros.core.kernels.arm`), which read these constants; the detector's base
parameters and the config's inertia check read them too. The tests hold an independent scalar
copy of the closed form (test/reference_arm.py) that the compiled arm must match bit for bit.

Coriolis convention. With uniform rods (centre of mass at l_i / 2, inertia m_i l_i^2 / 12)
the Christoffel symbols of M give h = m2 l1 l2 sin(q2) / 2 in

    C = [[-h qdot2, -h (qdot1 + qdot2)], [h qdot1, 0]],

so that Mdot - 2C is skew-symmetric and an unforced arm conserves energy. The paper's
eq. (3) prints h = m2 l^2 sin(q2), twice as large; ``coriolis="paper"`` reproduces that
(with l^2 read as l1 l2), for comparison only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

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
    """The arm's parameters and the constants of its closed form, folded once.

    M11 = a + b cos q2, M12 = d + b/2 cos q2, M22 = d; h sin q2 is the Coriolis factor (b/2 in
    the consistent form, b in the paper's); G1 = g1 cos q1 + g2 cos(q1 + q2), G2 = g2 cos(q1 + q2).
    """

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
