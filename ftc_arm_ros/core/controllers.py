"""Computed-torque control with a robust term (eq. 7-12) and its adaptive FTC (eq. 13-14).

Both controllers are sampled: :meth:`command` is called once per control step with the
measured state and the reference, and the plant holds the returned u over the step.

Adaptation law and its integration. With e = q - q_d and s = edot + Lambda e, substituting
u = diag(1/alpha_hat) tau_des into M qddot + C qdot + G = diag(alpha) u + d gives

    M sdot + Ks s = -diag(alpha_hat - alpha) u + d,

so V = 1/2 s'Ms + sum (alpha_hat_i - alpha_i)^2 / (2 gamma_i) loses its cross term with
alpha_hat_dot = +Gamma (u o s): that is eq. (14) with the sign the maths requires (the
paper's prose says the opposite; see docs/design.md, "Adaptation (eq. 14) and its sign").

What that proves, and what it does not. Differentiating V also gives 1/2 s'Mdot s:

    V_dot = s'M sdot + 1/2 s'Mdot s + sum (alpha_hat_i - alpha_i) alpha_hat_dot_i / gamma_i
          = -s'Ks s + s'd + 1/2 s'Mdot s          (alpha constant, i.e. after t_f).

Nothing cancels the last term: tau_des uses C(q, qdot) qdot, so the closed loop has no C s
term. Skew-symmetry of Mdot - 2C (``coriolis="consistent"`` only) would cancel it for the
Slotine-Li law M qddot_r + C qdot_r + G - Ks s (qdot_r = qdot_d - Lambda e), which is ours
minus C s; here it only rewrites the residual as s'C s. What holds: dM/dt = (dM/dq2) qdot2
with ||dM/dq2|| <= (1 + sqrt 2)/2 m2 l1 l2, so with d = 0

    V_dot <= -(min Ks - 1/2 ||Mdot||) |s|^2 <= 0   while |qdot2| < 2 min Ks / ((1 + sqrt 2)/2 m2 l1 l2),

82.8 rad/s for Table 1 and Ks = 8 (the paper run peaks at 0.52 rad/s, where the residual is
at most 0.16 % of s'Ks s: tools/claims.py). On solutions that stay in that range, s -> 0 and
alpha_hat stays bounded (Barbalat); with d != 0, s is ultimately bounded. This is a regional
result, not a global one; alpha_hat -> alpha needs persistent excitation, which V does not
give; the projection onto ``alpha_bounds`` keeps the bound (alpha lies inside); and the
argument is continuous-time, so the sampled update below is outside it.

The estimate is advanced at each sample k, before u_k is formed, by the exact solution of
eq. (14) over one step with s and tau_des frozen at the sample: since u = tau_des / alpha_hat,
d(alpha_hat^2)/dt = 2 gamma s tau_des, so alpha_k = sqrt(alpha_{k-1}^2 + 2 dt gamma s_k tau_des_k).
Using the newest sample (not the previous step's u) is what keeps the sampled adaptation
loop stable: on the paper scenario at dt = 1 ms, forward Euler with the lagged u diverges
from gamma = 200, this scheme stays bounded to gamma = 900 with equal gains (docs/gain_bounds.md).
The result is projected onto ``alpha_bounds``; a step that would drive the estimate
through zero lands on the lower bound.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from .arm import ArmModel, State
from .errors import CheckpointError
from .faults import FaultTimeline
from .trajectory import Reference
from .types import Joints, as_pair


class ControlLaw(Protocol):
    """What the simulation and ftc_controller need from a control law."""

    name: str

    @property
    def alpha_hat(self) -> tuple[float, float]:
        """The actuator effectiveness the law assumes or estimates now."""
        ...

    def command(self, t: float, x: State, ref: Reference) -> tuple[float, float]:
        """Commanded torque u for the sample at time t (called once per control step)."""
        ...

    def reset(self) -> None:
        """Forget internal state."""
        ...

    def carry_over(self, previous: Any) -> None:
        """Continue from ``previous``'s internal state after a gain change."""
        ...

    def know_fault(self, fault: FaultTimeline | None) -> None:
        """The fault schedule, for laws that assume the post-fault alpha known (FC)."""
        ...

    def snapshot(self) -> dict[str, Any]:
        """The internal state as JSON-able values, for a checkpoint."""
        ...

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from a :meth:`snapshot` (of a law of the same kind)."""
        ...


def snapshot_fields(law: object, fields: tuple[str, ...]) -> dict[str, Any]:
    """The named attributes as JSON-able values (tuples become lists)."""
    out: dict[str, Any] = {}
    for name in fields:
        value = getattr(law, name)
        out[name] = list(value) if isinstance(value, tuple | list) else value
    return out


def restore_fields(law: object, fields: tuple[str, ...], state: Mapping[str, Any]) -> None:
    """Set the named attributes from :func:`snapshot_fields`; a missing or extra field is refused."""
    if set(state) != set(fields):
        raise CheckpointError(f"{type(law).__name__}: checkpoint state has fields {sorted(state)}, "
                              f"expected {sorted(fields)} (written by another controller or version)")
    for name in fields:
        value, current = state[name], getattr(law, name)
        if isinstance(value, list) and isinstance(current, list):  # counters stay integers
            value = [int(v) if isinstance(c, int) else v for v, c in zip(value, current, strict=True)]
        elif isinstance(value, list):
            value = tuple(value)
        setattr(law, name, value)


@dataclass(frozen=True)
class CtcGains:
    """Lambda and Ks diagonals of eq. (8) and (11)."""

    lam: Joints
    ks: Joints


@dataclass(frozen=True)
class AdaptationGains:
    """Gamma diagonal, projection interval and start value of alpha_hat (eq. 13-14)."""

    gamma: Joints
    bounds: tuple[float, float] = (0.1, 1.0)
    initial: Joints = (1.0, 1.0)


class CtcController:
    """Baseline without FTC (eq. 17): u = tau_des, the actuators assumed fully effective."""

    name = "ctc"
    STATE_FIELDS: tuple[str, ...] = ()
    """The attributes that carry state from one sample to the next (what a checkpoint keeps)."""

    def __init__(self, model: ArmModel, gains: CtcGains) -> None:
        self.model = model
        self.gains = gains

    def snapshot(self) -> dict[str, Any]:
        """The internal state (:attr:`STATE_FIELDS`) for a checkpoint."""
        return snapshot_fields(self, self.STATE_FIELDS)

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from a :meth:`snapshot`."""
        restore_fields(self, self.STATE_FIELDS, state)

    @property
    def alpha_hat(self) -> tuple[float, float]:
        """Effectiveness the controller assumes; always 1 here."""
        return (1.0, 1.0)

    def reset(self) -> None:
        """Forget any internal state (none for CTC)."""

    def carry_over(self, previous: Any) -> None:
        """Continue from ``previous``'s internal state after a gain change (none for CTC)."""

    def know_fault(self, fault: FaultTimeline | None) -> None:
        """CTC and FTC do not use a known fault."""

    def desired_torque(self, x: State, ref: Reference) -> tuple[float, float, float, float]:
        """tau_des (eq. 10-11) and the filtered error s (eq. 8): (tau1, tau2, s1, s2)."""
        q1, q2, v1, v2 = x
        qd1, qd2, vd1, vd2, ad1, ad2 = ref
        lam1, lam2 = self.gains.lam
        ks1, ks2 = self.gains.ks
        de1, de2 = v1 - vd1, v2 - vd2
        s1 = de1 + lam1 * (q1 - qd1)
        s2 = de2 + lam2 * (q2 - qd2)
        r1 = ad1 - lam1 * de1
        r2 = ad2 - lam2 * de2
        m11, m12, m22, cq1, cq2, g1, g2 = self.model.terms(q1, q2, v1, v2)
        return (
            m11 * r1 + m12 * r2 + cq1 + g1 - ks1 * s1,
            m12 * r1 + m22 * r2 + cq2 + g2 - ks2 * s2,
            s1,
            s2,
        )

    def command(self, t: float, x: State, ref: Reference) -> tuple[float, float]:
        """Commanded torque u for the sample at time t."""
        t1, t2, _, _ = self.desired_torque(x, ref)
        return t1, t2


def _adapt(alpha: float, w: float, lo: float, hi: float) -> float:
    """sqrt(alpha^2 + 2 w) projected onto [lo, hi]; w = dt gamma s tau_des."""
    sq = alpha * alpha + 2.0 * w
    if sq <= lo * lo:
        return lo
    a = math.sqrt(sq)
    return hi if a > hi else a


class FtcController(CtcController):
    """Proposed FTC: CTC whose command is rescaled by an adaptive effectiveness estimate."""

    name = "ftc"
    STATE_FIELDS: tuple[str, ...] = ("_alpha", "_last_t", "frozen_steps")

    def __init__(self, model: ArmModel, gains: CtcGains, adaptation: AdaptationGains,
                 torque_limit: Joints = (0.0, 0.0)) -> None:
        super().__init__(model, gains)
        self.adaptation = adaptation
        self.torque_limit = torque_limit
        self._alpha = as_pair(adaptation.initial)
        self._last_t: float | None = None
        self.frozen_steps = [0, 0]
        """Samples per joint at which the adaptation was frozen by the torque limit."""

    @property
    def alpha_hat(self) -> tuple[float, float]:
        """Current estimate of the actuator effectiveness."""
        return self._alpha

    def reset(self) -> None:
        """Return alpha_hat to its start value."""
        self._alpha = as_pair(self.adaptation.initial)
        self._last_t = None

    def carry_over(self, previous: Any) -> None:
        """Keep the estimate and its time base of the FTC this one replaces."""
        if isinstance(previous, FtcController):
            self._alpha, self._last_t = previous._alpha, previous._last_t

    def command(self, t: float, x: State, ref: Reference) -> tuple[float, float]:
        """Update alpha_hat over the time since the last sample, then u = diag(1/alpha_hat) tau_des.

        The first sample integrates over no time: alpha_hat(0) is ``adaptation.initial``.
        With a command limit L_i > 0 (``torque_limit``), a joint whose command would exceed it
        is clipped to +-L_i and keeps its previous alpha_hat (adaptation frozen, counted in
        ``frozen_steps``): anti-windup.
        """
        t1, t2, s1, s2 = self.desired_torque(x, ref)
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        g1, g2 = self.adaptation.gamma
        lo, hi = self.adaptation.bounds
        a1, a2 = self._alpha
        n1 = _adapt(a1, dt * g1 * t1 * s1, lo, hi)
        n2 = _adapt(a2, dt * g2 * t2 * s2, lo, hi)
        u1, u2 = self._limited(0, t1, a1, n1), self._limited(1, t2, a2, n2)
        return u1, u2

    def _limited(self, i: int, tau: float, old: float, new: float) -> float:
        """u_i = tau_i / alpha_hat_i, with the anti-windup of the command limit.

        A command beyond the limit means the shortfall is the limit's, not lost effectiveness:
        alpha_hat_i keeps its previous value and the command is clipped to the limit.
        """
        limit = self.torque_limit[i]
        u = tau / new
        if limit > 0.0 and abs(u) > limit:
            self.frozen_steps[i] += 1
            new, u = old, math.copysign(min(abs(tau / old), limit), u)
        alpha = list(self._alpha)
        alpha[i] = new
        self._alpha = (alpha[0], alpha[1])
        return u
