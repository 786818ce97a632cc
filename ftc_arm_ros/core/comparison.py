"""The comparison methods of Table 3: PID+FC, MRAC-PID and FTSMC-FC.

The paper cites them ([18]-[20]) without formulas, so these are the laws we implement, each a
textbook form of the named method, with e = q - q_d, edot = qdot - qdot_d and sampled like
the paper's own laws (``command`` once per control step, u held over the step). Integrals
use the time since the previous sample; the first sample integrates over no time.

PID+FC (``pid_fc``): decentralised PID per joint, model-free,

    u_pid = -(Kp e + Ki int e dt + Kd edot),   u = u_pid / alpha_f   from t_f on,

where alpha_f is the post-fault effectiveness, assumed known with its time (the fault
compensation). Before t_f, u = u_pid. Stability: for the healthy arm, PID on each joint of a
mechanical system with bounded gravity is locally asymptotically stable for large enough
Kp, Kd and small enough Ki (Arimoto's PID argument); dividing by alpha_f restores exactly the
healthy loop gain after the fault.

MRAC-PID (``mrac_pid``): the PID above with an adaptive gain theta per joint that makes the
arm follow a reference model, the healthy closed loop, without knowing alpha:

    reference model   qddot_m = qddot_d + 2 w_m (qdot_d - qdot_m) + w_m^2 (q_d - q_m)
    model error       e_m = q - q_m,  s_m = edot_m + Lambda e_m
    control           u = theta o u_pid
    adaptation        theta_dot = -Gamma_m (s_m o u_pid),  theta projected onto [1, theta_max],
                      frozen (and u clipped) on a joint whose command would exceed the limit

The model starts at the measured state; started on the reference (as in the paper scenario)
it equals q_d. Argument (Lyapunov MRAC for an unknown input gain of known sign): per joint,
m sdot_m = alpha theta u_pid + f with the ideal theta* = 1/alpha; with theta~ = theta -
theta*, V = 1/2 m s_m^2 + alpha theta~^2 / (2 gamma) has its cross term s_m alpha theta~
u_pid cancelled by the law above, which leaves the PID's own dissipation. The projection
keeps theta in [1, 1/alpha_min]: effectiveness lies in (0, 1]. The published alpha_hat of
this law is 1/theta, the effectiveness the gain implies.

FTSMC-FC (``ftsmc_fc``): sliding mode on the surface sigma = edot + Lambda e with the fast
terminal reaching law and fault compensation,

    sigma_dot = -K1 sigma - K2 |sigma|^rho sat(sigma / phi),     0 < rho < 1,
    tau = M (qddot_d - Lambda edot - K1 sigma - K2 |sigma|^rho sat(sigma / phi)) + C qdot + G,
    u = tau / alpha_f from t_f on (tau before).

The power term |sigma|^rho makes the reaching finite-time (the "fast terminal" attractor of
Yu and Man, applied to sigma; the linear term dominates far from the surface, the power
term near it), and the saturation with boundary layer phi replaces sign() against
chattering: inside the layer the law is continuous. With the model and alpha_f exact the
loop is sigma_dot = -reach(sigma) + M^-1 d, so V = 1/2 sigma' sigma has
V_dot = -sum_i sigma_i reach_i + sigma' M^-1 d < 0 outside the layer wherever
K1 |sigma_i| + K2 |sigma_i|^rho exceeds |(M^-1 d)_i|: sigma enters a band of width of order
phi in finite time and stays there. Before t_f, and between a fault and its compensation,
alpha_f = 1 and the loop is that of CTC with this reaching law.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arm import ArmModel, State
from .controllers import restore_fields, snapshot_fields
from .faults import FaultTimeline
from .stamps import to_ns
from .trajectory import Reference
from .types import Joints, Pair, as_pair


@dataclass(frozen=True)
class PidGains:
    """Diagonal PID gains: N m/rad, N m/(rad s), N m s/rad."""

    kp: Joints
    ki: Joints
    kd: Joints


@dataclass(frozen=True)
class MracGains:
    """Reference-model bandwidth, adaptation gain and projection limit of MRAC-PID."""

    lam: Joints
    gamma: Joints
    theta_max: float
    model_frequency: float


@dataclass(frozen=True)
class FtsmcGains:
    """Surface slope, reaching gains, terminal power and boundary layer of FTSMC-FC."""

    lam: Joints
    k1: Joints
    k2: Joints
    power: float
    boundary: float


DEFAULT_PID = PidGains((400.0, 400.0), (800.0, 800.0), (10.0, 10.0))  # the schema's defaults (within its bounds)
DEFAULT_MRAC = MracGains((5.0, 5.0), (1.0, 1.0), 10.0, 20.0)
DEFAULT_FTSMC = FtsmcGains((5.0, 5.0), (10.0, 10.0), (10.0, 10.0), 0.5, 0.01)


class _Sampled:
    """Time since the previous sample, and the known fault of the FC laws."""

    name = ""
    uses_known_fault = False
    STATE_FIELDS: tuple[str, ...] = ("_last_t",)
    """The attributes that carry state from one sample to the next (what a checkpoint keeps)."""

    def __init__(self) -> None:
        self._last_t: float | None = None
        self.known_fault: FaultTimeline | None = None

    def snapshot(self) -> dict[str, Any]:
        """The internal state (:attr:`STATE_FIELDS`) for a checkpoint (the known fault is the schedule's)."""
        return snapshot_fields(self, self.STATE_FIELDS)

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from a :meth:`snapshot`."""
        restore_fields(self, self.STATE_FIELDS, state)

    def _dt(self, t: float) -> float:
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        return dt

    def know_fault(self, fault: FaultTimeline | None) -> None:
        """The fault schedule a fault-compensated law may use (ignored by the others)."""
        self.known_fault = fault

    def _compensation(self, t: float) -> Pair:
        """For the FC laws the known timeline's alpha (1 where stuck: nothing to rescale), else 1."""
        fault = self.known_fault
        if self.uses_known_fault and fault is not None:
            return as_pair(fault.compensation(to_ns(t)))
        return (1.0, 1.0)

    @property
    def alpha_hat(self) -> Pair:
        """The effectiveness the law assumes at its latest sample."""
        return self._compensation(self._last_t) if self._last_t is not None else (1.0, 1.0)


class PidFcController(_Sampled):
    """PID with fault compensation (division by the known post-fault alpha from t_f on)."""

    name = "pid_fc"
    uses_known_fault = True
    STATE_FIELDS: tuple[str, ...] = ("_last_t", "_integral")

    def __init__(self, gains: PidGains) -> None:
        super().__init__()
        self.gains = gains
        self._integral: Pair = (0.0, 0.0)

    def reset(self) -> None:
        """Forget the integral and the time base."""
        self._integral, self._last_t = (0.0, 0.0), None

    def carry_over(self, previous: object) -> None:
        """Keep the integral and time base of the law this one replaces (gain change)."""
        if isinstance(previous, PidFcController):
            self._integral, self._last_t = previous._integral, previous._last_t

    def pid(self, t: float, x: State, ref: Reference) -> Pair:
        """u_pid at this sample (advances the integral)."""
        dt = self._dt(t)
        e1, e2 = x[0] - ref[0], x[1] - ref[1]
        i1, i2 = self._integral
        i1, i2 = i1 + e1 * dt, i2 + e2 * dt
        self._integral = (i1, i2)
        g = self.gains
        return (-(g.kp[0] * e1 + g.ki[0] * i1 + g.kd[0] * (x[2] - ref[2])),
                -(g.kp[1] * e2 + g.ki[1] * i2 + g.kd[1] * (x[3] - ref[3])))

    def command(self, t: float, x: State, ref: Reference) -> Pair:
        """Command u = u_pid / alpha_f (alpha_f = 1 before t_f)."""
        u1, u2 = self.pid(t, x, ref)
        a1, a2 = self._compensation(t)
        return u1 / a1, u2 / a2


class MracPidController(PidFcController):
    """PID whose gain adapts so the arm follows the healthy closed loop (reference model)."""

    name = "mrac_pid"
    uses_known_fault = False
    STATE_FIELDS: tuple[str, ...] = ("_last_t", "_integral", "_theta", "_model", "_model_t")

    def __init__(self, gains: PidGains, mrac: MracGains, torque_limit: Joints = (0.0, 0.0)) -> None:
        super().__init__(gains)
        self.mrac = mrac
        self.torque_limit = torque_limit
        self._theta: Pair = (1.0, 1.0)
        self._model: State | None = None
        self._model_t = 0.0

    @property
    def alpha_hat(self) -> Pair:
        """1/theta: the effectiveness the adapted gain compensates."""
        return 1.0 / self._theta[0], 1.0 / self._theta[1]

    def reset(self) -> None:
        """Back to theta = 1, the model re-started at the next sample."""
        super().reset()
        self._theta, self._model = (1.0, 1.0), None

    def carry_over(self, previous: object) -> None:
        """Keep integral, gain, model state and time base of the MRAC-PID this one replaces."""
        if isinstance(previous, MracPidController):
            super().carry_over(previous)
            self._theta, self._model, self._model_t = previous._theta, previous._model, previous._model_t

    def _advance_model(self, dt: float, x: State, ref: Reference) -> State:
        """The reference model over dt (semi-implicit Euler), started at the measured state."""
        if self._model is None:
            return x
        qm1, qm2, vm1, vm2 = self._model
        w = self.mrac.model_frequency
        am1 = ref[4] + 2.0 * w * (ref[2] - vm1) + w * w * (ref[0] - qm1)
        am2 = ref[5] + 2.0 * w * (ref[3] - vm2) + w * w * (ref[1] - qm2)
        vm1, vm2 = vm1 + dt * am1, vm2 + dt * am2
        return qm1 + dt * vm1, qm2 + dt * vm2, vm1, vm2

    def command(self, t: float, x: State, ref: Reference) -> Pair:
        """Command u = theta o u_pid, theta first updated over the time since the last sample."""
        u1, u2 = self.pid(t, x, ref)
        dt = 0.0 if self._model is None else t - self._model_t
        self._model = self._advance_model(dt, x, ref)
        self._model_t = t
        qm1, qm2, vm1, vm2 = self._model
        lam, gam, hi = self.mrac.lam, self.mrac.gamma, self.mrac.theta_max
        s1 = (x[2] - vm1) + lam[0] * (x[0] - qm1)
        s2 = (x[3] - vm2) + lam[1] * (x[1] - qm2)
        old = self._theta
        new = [min(max(old[0] - dt * gam[0] * s1 * u1, 1.0), hi),
               min(max(old[1] - dt * gam[1] * s2 * u2, 1.0), hi)]
        out = [new[0] * u1, new[1] * u2]
        for i, limit in enumerate(self.torque_limit):
            # anti-windup: a command beyond the limit keeps theta and is clipped
            if limit > 0.0 and abs(out[i]) > limit:
                new[i] = old[i]
                out[i] = max(-limit, min(limit, old[i] * (u1, u2)[i]))
        self._theta = (new[0], new[1])
        return out[0], out[1]


def _sat(x: float) -> float:
    return 1.0 if x > 1.0 else -1.0 if x < -1.0 else x


class FtsmcFcController(_Sampled):
    """Fast terminal sliding mode on sigma = edot + Lambda e, with fault compensation."""

    name = "ftsmc_fc"
    uses_known_fault = True

    def __init__(self, model: ArmModel, gains: FtsmcGains) -> None:
        super().__init__()
        self.model = model
        self.gains = gains

    def reset(self) -> None:
        """Forget the time base (the law has no other state)."""
        self._last_t = None

    def carry_over(self, previous: object) -> None:
        """Keep the time base of the law this one replaces."""
        if isinstance(previous, FtsmcFcController):
            self._last_t = previous._last_t

    def command(self, t: float, x: State, ref: Reference) -> Pair:
        """Command u = [M (qddot_d - Lambda edot - reach(sigma)) + C qdot + G] / alpha_f."""
        self._dt(t)
        q1, q2, v1, v2 = x
        g = self.gains
        de1, de2 = v1 - ref[2], v2 - ref[3]
        sg1 = de1 + g.lam[0] * (q1 - ref[0])
        sg2 = de2 + g.lam[1] * (q2 - ref[1])
        rho, phi = g.power, g.boundary
        reach1 = g.k1[0] * sg1 + g.k2[0] * abs(sg1) ** rho * _sat(sg1 / phi)
        reach2 = g.k1[1] * sg2 + g.k2[1] * abs(sg2) ** rho * _sat(sg2 / phi)
        r1 = ref[4] - g.lam[0] * de1 - reach1
        r2 = ref[5] - g.lam[1] * de2 - reach2
        m11, m12, m22, cq1, cq2, g1, g2 = self.model.terms(q1, q2, v1, v2)
        a1, a2 = self._compensation(t)
        return (m11 * r1 + m12 * r2 + cq1 + g1) / a1, (m12 * r1 + m22 * r2 + cq2 + g2) / a2


def total_variation_rate(u: ArrayLike, duration: float) -> float:
    """Chattering figure: sum over steps and joints of |u_k+1 - u_k|, per second (N m / s)."""
    arr = np.asarray(u, dtype=float)
    if arr.ndim != 2 or arr.shape[0] < 2 or duration <= 0:
        return 0.0
    return float(np.abs(np.diff(arr, axis=0)).sum() / duration)
