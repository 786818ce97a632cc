"""The package's control laws over a batch of B runs of an n-joint arm: arrays of shape (B, n).

Every law is sampled: ``command`` is called once per control step with the measured state
and the reference, and the plant holds the returned u over the step; integrals use the time
since the previous sample (``Sample.dt``; the first sample integrates over no time). Every
model term comes from an :class:`~ftc_arm_ros.core.arms.Arm`: M(q) r + C(q, qdot) qdot + G(q)
is the arm's ``inverse_dynamics(q, qdot, r)``, pinocchio's RNEA for a URDF arm and the closed
form of eq. (2)-(4) for the paper's arm. A node runs a law with B = 1
(:class:`~ftc_arm_ros.core.single.SingleLaw`), a campaign with B in the thousands: one source.
The arithmetic around the arm calls runs in compiled loops over lanes and joints
(:mod:`~ftc_arm_ros.core.kernels.laws`: numpy's per-call overhead would cost a B = 1 node ten
times the arithmetic) that repeat the numpy expressions' float64 operations in the same order
(test/test_law_kernels.py checks the loops against the numpy expressions; the golden traces
of test/test_golden.py hold the laws to the floats recorded before they were batched).

The state is (B, n) arrays, updated in place by each command (``alpha_hat`` is one of them:
copy it to keep it); a returned command is a new array the law never writes again. ``STATE``
names them, for checkpoints.

ctc and ftc: computed-torque control with a robust term (eq. 7-12) and its adaptive FTC (eq. 13-14)
---------------------------------------------------------------------------------------------------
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

The comparison methods of Table 3: PID+FC, MRAC-PID and FTSMC-FC
-----------------------------------------------------------------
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

ftc_rls: FTC whose effectiveness estimate is a least-squares fit of the torque balance
--------------------------------------------------------------------------------------
Why another law. The paper's alpha_hat (``ftc``, eq. 14) is driven by the tracking error s
alone, so it has two jobs: to estimate alpha and to cancel the disturbance d. It does the
second by wandering (alpha_hat - alpha follows d / u, about +-0.01 on joint 2 of the paper
run) and, with a fast Gamma, it overshoots after a fault (0.32 for a true 0.5). This law
gives each job its own part.

Estimate: indirect, from the torque balance (prediction error). Over the step that ends at
sample k the command u_{k-1} was held, and the nominal model says which torque the arm
received:

    y_k = M(q_m) (qdot_k - qdot_{k-1}) / dt + C(q_m, qdot_m) qdot_m + G(q_m)

at the midpoint state q_m, qdot_m. The actuator model is y_i = alpha_i u_i + b_i (b: a slowly
varying additive torque, the disturbance and any bias fault). Both y and u pass through the
same first-order low-pass (``rls_bandwidth``, exact discretisation) against acceleration
noise, and per joint theta = [alpha_i, b_i] is fitted by recursive least squares with
exponential forgetting (time constant ``rls_forgetting_time``) on the regressor [u_f, 1]
(Ljung and Soderstrom, Theory and Practice of Recursive Identification, MIT Press 1983;
Ioannou and Sun, Robust Adaptive Control, Prentice Hall 1996, sec. 4.3.5-4.3.6). Covariance
resetting makes it fast when something changes: when the prediction error |y_f - alpha_hat
u_f - b_hat| exceeds ``rls_reset_ratio`` |u_f| + ``rls_reset_floor`` on ``rls_reset_steps``
samples in a row, the covariance P returns to its start value diag(gamma_i,
``rls_bias_variance``), so the fit forgets the healthy past at once instead of over the
forgetting time. Between changes, P shrinks and alpha_hat averages over the window, which is
what makes it accurate. alpha_hat is projected onto ``alpha_bounds`` after each update.

Disturbance: an integral of the filtered tracking error, d_hat_dot = K_I s (``integral_gain``),
the adaptive law for an unknown additive torque: with u = (tau_des - d_hat) / alpha_hat and
alpha_hat = alpha, M sdot + Ks s = d - d_hat (plus the residual 1/2 Mdot s of
ctc and ftc above), and V = 1/2 s'Ms + sum (d_hat_i - d_i)^2 / (2 K_I,i)
loses its cross term for constant d. The estimate does not use d_hat (it fits b itself), so
the two parts cannot trade one error for the other.

The command is u = diag(1 / alpha_hat) (tau_des - d_hat). With a command limit L_i > 0
(``torque_limit``) a joint whose command would exceed it is clipped to +-L_i and its d_hat is
not integrated on that sample (counted in ``frozen_steps``); the fit uses the clipped command,
which is what the actuator was given.

What is not claimed. The certainty-equivalence argument above holds while alpha_hat is
exact; the coupling of an estimation error with u is bounded by the projection but not
proven to vanish, and like ``ftc`` the result is regional (docs/estimator.md gives the
measured behaviour, not a proof).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np

from .arms import Arm
from .kernels import laws as kernels
from .law_config import ControllerConfig
from .plant import no_limit
from .types import BoolArray, FloatArray


def rows(values: Sequence[Sequence[float]]) -> FloatArray:
    """One tuple per run as a (B, n) array."""
    return np.array([list(v) for v in values], dtype=np.float64)


def column(values: Sequence[float]) -> FloatArray:
    """One float per run, shape (B, 1): it broadcasts over the joints."""
    return np.array(values, dtype=np.float64).reshape(-1, 1)


class Sample(NamedTuple):
    """What a law sees at one step besides the measured state: all (B, n) but the times."""

    t: float
    dt: float
    """Time since the previous sample (0 at the first)."""
    q_ref: FloatArray
    qdot_ref: FloatArray
    qddot_ref: FloatArray
    compensation: FloatArray
    """The known fault's alpha, 1 where stuck (what the FC laws divide by)."""


class BatchLaw(Protocol):
    """A control law for B runs of an n-joint arm."""

    name: str
    STATE: tuple[str, ...]
    """The attributes that carry state from one sample to the next, what a checkpoint keeps: (B, n)
    arrays, written in place by :meth:`command`, or None before the first sample."""
    KNOWS_FAULT: bool
    """True for a law that reads :attr:`Sample.compensation` (it is told the fault); a one-run
    driver need not evaluate the fault timeline for a law that does not."""

    @property
    def alpha_hat(self) -> FloatArray:
        """The effectiveness the law assumes at its latest sample, (B, n)."""
        ...

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """Commanded torques u (B, n) for the measured angles ``q`` and velocities ``v``."""
        ...

    def reset(self, lanes: BoolArray) -> None:
        """Forget the internal state of the runs ``lanes`` (they stopped)."""
        ...


class BatchCtc:
    """Eq. (17), no FTC: u = tau_des = M (qddot_d - Lambda edot) + C qdot + G - Ks s."""

    name = "ctc"
    STATE: tuple[str, ...] = ()
    KNOWS_FAULT = False

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        self.model = model
        self.lam = rows([c.gains.lam for c in configs])
        self.ks = rows([c.gains.ks for c in configs])
        self._ones = np.ones((len(configs), model.n))

    @property
    def alpha_hat(self) -> FloatArray:
        """Always 1."""
        return self._ones

    def _errors(self, q: FloatArray, v: FloatArray, ref: Sample) -> tuple[FloatArray, FloatArray]:
        """The filtered error s = edot + Lambda e (eq. 8) and r = qddot_d - Lambda edot, what M multiplies (eq. 10)."""
        s, r = np.empty(self.lam.shape), np.empty(self.lam.shape)
        kernels.ctc_errors(q, v, ref.q_ref, ref.qdot_ref, ref.qddot_ref, self.lam, s, r)
        return s, r

    def desired_torque(self, q: FloatArray, v: FloatArray, ref: Sample) -> tuple[FloatArray, FloatArray]:
        """tau_des (eq. 10-11) and the filtered error s (eq. 8), each (B, n)."""
        s, r = self._errors(q, v, ref)
        tau = self.model.inverse_dynamics(q, v, r)
        kernels.ctc_torque(tau, self.ks, s)  # M r + C qdot + G - Ks s
        return tau, s

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """The command u = tau_des."""
        return self.desired_torque(q, v, ref)[0]

    def reset(self, lanes: BoolArray) -> None:
        """No internal state."""


class BatchFtc(BatchCtc):
    """The paper's FTC (eq. 13-14): the exact sqrt update of alpha_hat, projection, anti-windup."""

    name = "ftc"
    STATE: tuple[str, ...] = ("_alpha",)

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        super().__init__(configs, model)
        self.gamma = rows([c.adaptation.gamma for c in configs])
        self.lo = column([c.adaptation.bounds[0] for c in configs])
        self.hi = column([c.adaptation.bounds[1] for c in configs])
        self.lo2 = self.lo * self.lo
        self.initial = rows([c.adaptation.initial for c in configs])
        self.limit = no_limit(rows([c.torque_limit for c in configs]))
        self._alpha = self.initial.copy()

    @property
    def alpha_hat(self) -> FloatArray:
        """Current estimate (B, n)."""
        return self._alpha

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """alpha_k = sqrt(alpha_{k-1}^2 + 2 dt gamma s tau_des) projected; u = tau_des / alpha_k.

        Beyond the limit a joint keeps its old estimate and its command is clipped.
        """
        s, r = self._errors(q, v, ref)
        u = self.model.inverse_dynamics(q, v, r)  # tau_des + Ks s, made the command in place
        kernels.ftc_command(u, s, self.ks, ref.dt, self.gamma, self.lo, self.hi, self.lo2, self.limit, self._alpha)
        return u

    def reset(self, lanes: BoolArray) -> None:
        """Back to ``adaptation.initial``."""
        self._alpha[lanes] = self.initial[lanes]


class BatchPidFc:
    """PID+FC (Table 3): PID, divided by the known alpha from t_f on."""

    name = "pid_fc"
    STATE: tuple[str, ...] = ("_integral", "_alpha_hat")
    KNOWS_FAULT = True

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        self.kp = rows([c.pid.kp for c in configs])
        self.ki = rows([c.pid.ki for c in configs])
        self.kd = rows([c.pid.kd for c in configs])
        self._integral = np.zeros((len(configs), model.n))
        self._alpha_hat = np.ones((len(configs), model.n))

    @property
    def alpha_hat(self) -> FloatArray:
        """The known fault's compensation at the latest sample."""
        return self._alpha_hat

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """The command u = u_pid / alpha_f (u_pid advances the integral over the time since the last sample)."""
        u = np.empty(self.kp.shape)
        kernels.pid_fc_command(q, v, ref.q_ref, ref.qdot_ref, ref.dt, self.kp, self.ki, self.kd, self._integral,
                               ref.compensation, u)
        self._alpha_hat = ref.compensation
        return u

    def reset(self, lanes: BoolArray) -> None:
        """Forget the integral."""
        self._integral[lanes] = 0.0


class BatchMracPid(BatchPidFc):
    """MRAC-PID (Table 3): theta o u_pid, a second-order reference model, projection, anti-windup."""

    name = "mrac_pid"
    STATE: tuple[str, ...] = ("_integral", "_theta", "_qm", "_vm")
    KNOWS_FAULT = False

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        super().__init__(configs, model)
        self.lam = rows([c.mrac.lam for c in configs])
        self.gamma = rows([c.mrac.gamma for c in configs])
        self.theta_max = column([c.mrac.theta_max for c in configs])
        w = column([c.mrac.model_frequency for c in configs])
        self.two_w, self.w_w = 2.0 * w, w * w  # 2.0 * w * (.) and w * w * (.) as the scalar groups them
        self.limit = no_limit(rows([c.torque_limit for c in configs]))
        self._theta = np.ones((len(configs), model.n))
        self._qm: FloatArray | None = None  # the reference model's q_m, qdot_m
        self._vm = np.zeros((len(configs), model.n))

    @property
    def alpha_hat(self) -> FloatArray:
        """1/theta."""
        return np.asarray(1.0 / self._theta, dtype=np.float64)

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """The command u = theta o u_pid, theta first updated over the time since the last sample.

        Anti-windup: a command beyond the limit keeps theta and is clipped.
        """
        qm = self._qm
        started = qm is not None  # else the model starts at the measured state
        if qm is None:
            qm = self._qm = np.empty(self._theta.shape)
        out = np.empty(self._theta.shape)
        kernels.mrac_command(q, v, ref.q_ref, ref.qdot_ref, ref.qddot_ref, ref.dt, self.kp, self.ki, self.kd,
                             self._integral, self.lam, self.gamma, self.theta_max, self.two_w, self.w_w, self.limit,
                             started, self._theta, qm, self._vm, out)
        return out

    def reset(self, lanes: BoolArray) -> None:
        """Back to theta = 1, the model re-started at the state."""
        super().reset(lanes)
        self._theta[lanes] = 1.0
        if self._qm is not None:
            self._qm[lanes] = 0.0
            self._vm[lanes] = 0.0


class BatchFtsmcFc:
    """FTSMC-FC (Table 3): fast terminal sliding mode with the known fault compensated."""

    name = "ftsmc_fc"
    STATE: tuple[str, ...] = ("_alpha_hat",)
    KNOWS_FAULT = True

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        self.model = model
        self.lam = rows([c.ftsmc.lam for c in configs])
        self.k1 = rows([c.ftsmc.k1 for c in configs])
        self.k2 = rows([c.ftsmc.k2 for c in configs])
        self.power = column([c.ftsmc.power for c in configs])
        self.boundary = column([c.ftsmc.boundary for c in configs])
        self._alpha_hat = np.ones((len(configs), model.n))

    @property
    def alpha_hat(self) -> FloatArray:
        """The known fault's compensation at the latest sample."""
        return self._alpha_hat

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """The command u = [M (qddot_d - Lambda edot - reach(sigma)) + C qdot + G] / alpha_f."""
        r = np.empty(self.lam.shape)
        kernels.ftsmc_reference(q, v, ref.q_ref, ref.qdot_ref, ref.qddot_ref, self.lam, self.k1, self.k2, self.power,
                                self.boundary, r)
        u = self.model.inverse_dynamics(q, v, r)
        kernels.divide(u, ref.compensation)
        self._alpha_hat = ref.compensation
        return u

    def reset(self, lanes: BoolArray) -> None:
        """No state."""


class BatchFtcRls(BatchCtc):
    """ftc_rls (module docstring): the reset least-squares fit of [alpha, b], the integral, anti-windup.

    Every joint of every run at once (the per-joint fits do not interact). The history that is
    None at the start (no previous sample yet, filter not started) is the same for every run of
    a group, so it is one flag for all. Resets and clipped samples are not counted: nothing
    downstream uses them (``_over`` reaching ``reset_steps`` marks a reset's sample).
    """

    name = "ftc_rls"
    STATE: tuple[str, ...] = ("_alpha", "_bias", "_paa", "_pab", "_pbb", "_dhat", "_over", "_q_prev", "_v_prev",
                              "_u_prev", "_y_f", "_u_f")

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        super().__init__(configs, model)
        rls = [c.rls for c in configs]
        self.lo = column([c.adaptation.bounds[0] for c in configs])
        self.hi = column([c.adaptation.bounds[1] for c in configs])
        self.initial = rows([c.adaptation.initial for c in configs])
        self.limit = no_limit(rows([c.torque_limit for c in configs]))
        self.ki = rows([r.integral_gain for r in rls])
        self.ratio = column([r.reset_ratio for r in rls])
        self.floor = column([r.reset_floor for r in rls])
        self.reset_steps = np.array([[r.reset_steps] for r in rls], dtype=np.int64)
        self._rls = rls
        size, n = len(configs), model.n
        variance = np.repeat(column([r.bias_variance for r in rls]), n, axis=1)
        # the start covariance of every joint: diag(gamma_i, bias_variance) as P_aa, P_ab, P_bb
        # (b's cap ratio is 0 where its variance is: b is not fitted there)
        self.cov0 = (rows([c.adaptation.gamma for c in configs]), np.zeros((size, n)), variance)
        self._per_dt: dict[float, tuple[FloatArray, FloatArray, FloatArray]] = {}
        self._alpha = self.initial.copy()
        self._bias = np.zeros((size, n))
        self._paa, self._pab, self._pbb = (p.copy() for p in self.cov0)
        self._dhat = np.zeros((size, n))
        self._over = np.zeros((size, n), dtype=np.int64)
        self._q_prev: FloatArray | None = None  # the last measured q, qdot
        self._v_prev: FloatArray | None = None
        self._u_prev = np.zeros((size, n))
        self._y_f: FloatArray | None = None  # the filtered torque and command, y_f and u_f
        self._u_f: FloatArray | None = None

    @property
    def alpha_hat(self) -> FloatArray:
        """Current estimate (B, n)."""
        return self._alpha

    def _step_constants(self, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The filter's beta, the forgetting factor and 1 / (weight dt) of each run, by math's expm1 and exp.

        Per run with the scalar's own functions (the bits do not rest on numpy's exp) and kept
        per dt: t_k - t_{k-1} takes a dozen values over a run.
        """
        got = self._per_dt.get(dt)
        if got is None:
            wdt = [r.weight * dt for r in self._rls]
            got = (column([-math.expm1(-r.bandwidth * dt) for r in self._rls]),
                   column([math.exp(-dt / r.forgetting_time) for r in self._rls]),
                   column([1.0 / w if w > 0.0 else math.inf for w in wdt]))  # 0: inf, the fit then in inf and NaN
            self._per_dt[dt] = got
        return got

    def _observe(self, dt: float, q: FloatArray, v: FloatArray) -> FloatArray | None:
        """The torque the nominal arm received over the last step (at the midpoint state); None at the first sample."""
        if self._q_prev is None or self._v_prev is None:
            return None
        mid_q, mid_v, acc = np.empty(q.shape), np.empty(q.shape), np.empty(q.shape)
        kernels.rls_midpoint(q, v, self._q_prev, self._v_prev, dt, mid_q, mid_v, acc)
        return self.model.inverse_dynamics(mid_q, mid_v, acc)  # M acc + C qdot + G at the midpoint

    def _fit(self, dt: float, y: FloatArray) -> None:
        """Filter ``y`` and the command it answers, then one least-squares update of [alpha, b] of every joint.

        The update has the reset, the cap of P and the projection; the filter starts at the first y.
        """
        beta, forget, inv_wdt = self._step_constants(dt)
        y_f, u_f, start = self._y_f, self._u_f, False
        if y_f is None or u_f is None:
            y_f, u_f, start = y, self._u_prev.copy(), True
            self._y_f, self._u_f = y_f, u_f
        paa0, pab0, pbb0 = self.cov0
        kernels.rls_fit(y, self._u_prev, start, y_f, u_f, beta, self.ratio, self.floor, self.reset_steps, paa0, pab0,
                        pbb0, forget, inv_wdt, self.lo, self.hi, self._alpha, self._bias, self._paa, self._pab,
                        self._pbb, self._over)

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """Fit alpha_hat on the step that just ended, integrate d_hat, then u = (tau_des - d_hat) / alpha_hat.

        Beyond the limit a joint's command is clipped and its d_hat held.
        """
        s, r = self._errors(q, v, ref)
        u = self.model.inverse_dynamics(q, v, r)  # tau_des + Ks s, made the command in place
        dt = ref.dt
        if dt > 0.0:
            y = self._observe(dt, q, v)
            if y is not None:
                self._fit(dt, y)
        q_prev, v_prev = self._q_prev, self._v_prev
        if q_prev is None or v_prev is None:
            q_prev, v_prev = self._q_prev, self._v_prev = np.empty(q.shape), np.empty(q.shape)
        kernels.rls_command(u, s, self.ks, dt, self.ki, self.limit, self._alpha, self._dhat, q, v, q_prev, v_prev)
        self._u_prev = u
        return u

    def reset(self, lanes: BoolArray) -> None:
        """Back to the start estimate and covariance, no integral; the history made finite (its values are ignored)."""
        self._alpha[lanes] = self.initial[lanes]
        self._bias[lanes] = 0.0
        for p, p0 in zip((self._paa, self._pab, self._pbb), self.cov0, strict=True):
            p[lanes] = p0[lanes]
        self._dhat[lanes] = 0.0
        self._over[lanes] = 0
        self._u_prev = np.where(lanes[:, None], 0.0, self._u_prev)  # not in place: it is the command just returned
        for a in (self._q_prev, self._v_prev, self._y_f, self._u_f):
            if a is not None:
                a[lanes] = 0.0


class BatchCtcI(BatchCtc):
    """ctc_i: ctc plus ftc_rls's integral disturbance estimate, u = tau_des - d_hat (alpha_hat stays 1).

    The baseline that shows what ftc_rls's integral alone is worth (docs/comparison.md): the same
    d_hat_dot = K_I s, the same anti-windup (beyond ``torque_limit`` the command is clipped and d_hat
    held), the same kernel as ftc_rls's command with alpha_hat = 1.
    """

    name = "ctc_i"
    STATE: tuple[str, ...] = ("_dhat",)

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        super().__init__(configs, model)
        self.ki = rows([c.rls.integral_gain for c in configs])
        self.limit = no_limit(rows([c.torque_limit for c in configs]))
        self._dhat = np.zeros(self.ki.shape)
        self._last = (np.empty(self.ki.shape), np.empty(self.ki.shape))  # the kernel's q_prev, v_prev: unused here

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """d_hat += dt K_I s, then u = tau_des - d_hat."""
        s, r = self._errors(q, v, ref)
        u = self.model.inverse_dynamics(q, v, r)  # tau_des + Ks s, made the command in place
        kernels.rls_command(u, s, self.ks, ref.dt, self.ki, self.limit, self._ones, self._dhat, q, v, *self._last)
        return u

    def reset(self, lanes: BoolArray) -> None:
        """No integral."""
        self._dhat[lanes] = 0.0


class BatchFtcI(BatchFtc):
    """ftc_i: ftc plus ftc_rls's integral disturbance estimate, u = (tau_des - d_hat) / alpha_hat.

    Eq. (14) adapts alpha_hat on the torque the command carries, tau_des - d_hat (the exact sqrt
    update of ``ftc`` with that torque); beyond ``torque_limit`` the command is clipped, alpha_hat
    and d_hat both held. ftc_rls with eq. (14) in place of its least-squares fit.
    """

    name = "ftc_i"
    STATE: tuple[str, ...] = ("_alpha", "_dhat")

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        super().__init__(configs, model)
        self.ki = rows([c.rls.integral_gain for c in configs])
        self._dhat = np.zeros(self.ki.shape)

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """d_hat += dt K_I s; alpha_hat by eq. (14) on tau_des - d_hat; u = (tau_des - d_hat) / alpha_hat.

        In numpy expressions (no kernel of its own): with ``integral_gain`` 0 they are ftc's kernel's
        float operations in its order, so ftc_i then equals ftc bit for bit (test_laws_baselines.py).
        """
        s, r = self._errors(q, v, ref)
        raw = self.model.inverse_dynamics(q, v, r)  # M r + C qdot + G
        dhat = self._dhat + ref.dt * self.ki * s
        tau = (raw - dhat) - self.ks * s  # tau_des - d_hat
        old = self._alpha.copy()
        sq = old * old + 2.0 * (ref.dt * self.gamma * tau * s)
        new = np.where(sq <= self.lo2, self.lo, np.minimum(np.sqrt(np.maximum(sq, self.lo2)), self.hi))
        u: FloatArray = tau / new
        over = np.abs(u) > self.limit  # beyond the limit: alpha_hat and d_hat held, the command clipped
        if over.any():
            held = (raw - self._dhat) - self.ks * s
            u = np.where(over, np.copysign(np.minimum(np.abs(held / old), self.limit), u), u)
        np.copyto(self._alpha, new, where=~over)
        np.copyto(self._dhat, dhat, where=~over)
        return u

    def reset(self, lanes: BoolArray) -> None:
        """Back to ``adaptation.initial``, no integral."""
        super().reset(lanes)
        self._dhat[lanes] = 0.0


LAWS: dict[str, type[BatchCtc] | type[BatchPidFc] | type[BatchFtsmcFc]] = {
    "ftc": BatchFtc, "ctc": BatchCtc, "pid_fc": BatchPidFc, "mrac_pid": BatchMracPid, "ftsmc_fc": BatchFtsmcFc,
    "ftc_rls": BatchFtcRls, "ctc_i": BatchCtcI, "ftc_i": BatchFtcI,
}
"""The package's batched law of each of its names (:data:`~ftc_arm_ros.core.params.CONTROLLER_NAMES`); the
registry builds them through :mod:`~ftc_arm_ros.core.builtin_laws`, as any law."""
