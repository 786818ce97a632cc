"""The six control laws over a batch of B runs of an n-joint arm: arrays of shape (B, n).

Each law is the sampled law its scalar class states (core/controllers.py, comparison.py,
rls_ftc.py: the equations and their argument live there) with every per-joint quantity a
(B, n) array and every model term from an :class:`~ftc_arm_ros.core.arms.Arm`:
M(q) r + C(q, qdot) qdot + G(q) is the arm's ``inverse_dynamics(q, qdot, r)``, which is
pinocchio's RNEA for a URDF arm and the scalar model's own sum, grouping for grouping, for
the paper's arm. Elementwise numpy float64 operations are the IEEE operations of Python
floats, so on the paper arm a lane computes what the scalar law computes (test/test_batch.py
and the golden traces check it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from .arms import Arm
from .config import ControllerConfig
from .types import FloatArray

BoolArray = NDArray[np.bool_]


def rows(values: Sequence[Sequence[float]]) -> FloatArray:
    """One tuple per run as a (B, n) array."""
    return np.array([list(v) for v in values], dtype=np.float64)


def column(values: Sequence[float]) -> FloatArray:
    """One float per run, shape (B, 1): it broadcasts over the joints."""
    return np.array(values, dtype=np.float64).reshape(-1, 1)


def no_limit(limits: FloatArray) -> FloatArray:
    """A limit of 0 (none) as +inf, so that clipping to it changes nothing."""
    return np.where(limits > 0.0, limits, np.inf)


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

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        self.model = model
        self.lam = rows([c.gains.lam for c in configs])
        self.ks = rows([c.gains.ks for c in configs])
        self._ones = np.ones((len(configs), model.n))

    @property
    def alpha_hat(self) -> FloatArray:
        """Always 1."""
        return self._ones

    def desired_torque(self, q: FloatArray, v: FloatArray, ref: Sample) -> tuple[FloatArray, FloatArray]:
        """tau_des (eq. 10-11) and the filtered error s (eq. 8), each (B, n)."""
        de = v - ref.qdot_ref
        s = self.lam * (q - ref.q_ref)
        s += de  # de + lam e
        r = ref.qddot_ref - self.lam * de
        tau = self.model.inverse_dynamics(q, v, r)
        tau -= self.ks * s  # M r + C qdot + G - Ks s
        return tau, s

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """The command u = tau_des."""
        return self.desired_torque(q, v, ref)[0]

    def reset(self, lanes: BoolArray) -> None:
        """No internal state."""


class BatchFtc(BatchCtc):
    """The paper's FTC (eq. 13-14): the exact sqrt update of alpha_hat, projection, anti-windup."""

    name = "ftc"

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        super().__init__(configs, model)
        self.gamma = rows([c.adaptation.gamma for c in configs])
        self.lo = column([c.adaptation.bounds[0] for c in configs])
        self.hi = column([c.adaptation.bounds[1] for c in configs])
        self.lo2 = self.lo * self.lo
        self.initial = rows([c.adaptation.initial for c in configs])
        self.limit = no_limit(rows([c.torque_limit for c in configs]))
        self.limited = bool(np.isfinite(self.limit).any())
        self._alpha = self.initial.copy()

    @property
    def alpha_hat(self) -> FloatArray:
        """Current estimate (B, n)."""
        return self._alpha

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """alpha_k = sqrt(alpha_{k-1}^2 + 2 dt gamma s tau_des) projected; u = tau_des / alpha_k."""
        tau, s = self.desired_torque(q, v, ref)
        old = self._alpha
        w = ref.dt * self.gamma * tau * s
        sq = old * old + 2.0 * w
        new = np.where(sq <= self.lo2, self.lo, np.minimum(np.sqrt(sq), self.hi))
        u: FloatArray = tau / new
        if self.limited:  # beyond the limit: keep the old estimate and clip
            over = np.abs(u) > self.limit
            if over.any():
                new = np.where(over, old, new)
                u = np.where(over, np.copysign(np.minimum(np.abs(tau / old), self.limit), u), u)
        self._alpha = new
        return u

    def reset(self, lanes: BoolArray) -> None:
        """Back to ``adaptation.initial``."""
        self._alpha[lanes] = self.initial[lanes]


class BatchPidFc:
    """PID+FC (Table 3): PID, divided by the known alpha from t_f on."""

    name = "pid_fc"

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

    def pid(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """u_pid (advances the integral over the time since the last sample)."""
        e = q - ref.q_ref
        self._integral = self._integral + e * ref.dt
        return -(self.kp * e + self.ki * self._integral + self.kd * (v - ref.qdot_ref))

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """The command u = u_pid / alpha_f."""
        u = self.pid(q, v, ref)
        self._alpha_hat = ref.compensation
        return u / ref.compensation

    def reset(self, lanes: BoolArray) -> None:
        """Forget the integral."""
        self._integral[lanes] = 0.0


class BatchMracPid(BatchPidFc):
    """MRAC-PID (Table 3): theta o u_pid, a second-order reference model, projection, anti-windup."""

    name = "mrac_pid"

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        super().__init__(configs, model)
        self.lam = rows([c.mrac.lam for c in configs])
        self.gamma = rows([c.mrac.gamma for c in configs])
        self.theta_max = column([c.mrac.theta_max for c in configs])
        w = column([c.mrac.model_frequency for c in configs])
        self.two_w, self.w_w = 2.0 * w, w * w  # 2.0 * w * (.) and w * w * (.) as the scalar groups them
        self.limit = no_limit(rows([c.torque_limit for c in configs]))
        self.limited = bool(np.isfinite(self.limit).any())
        self._theta = np.ones((len(configs), model.n))
        self._qm: FloatArray | None = None  # the reference model's q_m, qdot_m
        self._vm = np.zeros((len(configs), model.n))

    @property
    def alpha_hat(self) -> FloatArray:
        """1/theta."""
        return np.asarray(1.0 / self._theta, dtype=np.float64)

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """The command u = theta o u_pid, theta first updated over the time since the last sample."""
        u = self.pid(q, v, ref)
        dt = ref.dt
        if self._qm is None:  # the model starts at the measured state
            self._qm, self._vm = q.copy(), v.copy()
        else:
            am = ref.qddot_ref + self.two_w * (ref.qdot_ref - self._vm) + self.w_w * (ref.q_ref - self._qm)
            self._vm = self._vm + dt * am
            self._qm = self._qm + dt * self._vm
        s = (v - self._vm) + self.lam * (q - self._qm)
        old = self._theta
        new = np.minimum(np.maximum(old - dt * self.gamma * s * u, 1.0), self.theta_max)
        out = new * u
        if self.limited:  # anti-windup: a command beyond the limit keeps theta and is clipped
            over = np.abs(out) > self.limit
            if over.any():
                new = np.where(over, old, new)
                out = np.where(over, np.maximum(-self.limit, np.minimum(self.limit, old * u)), out)
        self._theta = new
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
        de = v - ref.qdot_ref
        sigma = de + self.lam * (q - ref.q_ref)
        sat = np.minimum(np.maximum(sigma / self.boundary, -1.0), 1.0)
        reach = self.k1 * sigma + self.k2 * np.power(np.abs(sigma), self.power) * sat
        r = ref.qddot_ref - self.lam * de - reach
        u = self.model.inverse_dynamics(q, v, r)
        self._alpha_hat = ref.compensation
        return np.asarray(u / ref.compensation, dtype=np.float64)

    def reset(self, lanes: BoolArray) -> None:
        """No state."""


class BatchFtcRls(BatchCtc):
    """ftc_rls (core/rls_ftc.py): the reset least-squares fit of [alpha, b], the integral, anti-windup.

    Every joint of every run at once (the scalar's per-joint fits do not interact). The history
    the scalar keeps as None (no previous sample yet, filter not started) is the same for every
    run of a group, so it is one flag for all. The counters ``resets`` and ``frozen_steps``
    change nothing downstream and no batch law reports its counters: not kept.
    """

    name = "ftc_rls"

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        super().__init__(configs, model)
        rls = [c.rls for c in configs]
        self.lo = column([c.adaptation.bounds[0] for c in configs])
        self.hi = column([c.adaptation.bounds[1] for c in configs])
        self.initial = rows([c.adaptation.initial for c in configs])
        self.limit = no_limit(rows([c.torque_limit for c in configs]))
        self.limited = bool(np.isfinite(self.limit).any())
        self.ki = rows([r.integral_gain for r in rls])
        self.ratio = column([r.reset_ratio for r in rls])
        self.floor = column([r.reset_floor for r in rls])
        self.reset_steps = np.array([[r.reset_steps] for r in rls], dtype=np.int64)
        self._rls = rls
        size, n = len(configs), model.n
        variance = np.repeat(column([r.bias_variance for r in rls]), n, axis=1)
        # the start covariance of every joint: diag(gamma_i, bias_variance) as P_aa, P_ab, P_bb
        self.cov0 = (rows([c.adaptation.gamma for c in configs]), np.zeros((size, n)), variance)
        self.fits_bias = bool((variance > 0.0).all())  # else b's cap ratio is 0 where its variance is
        self._per_dt: dict[float, tuple[FloatArray, FloatArray, FloatArray]] = {}
        self._alpha = self.initial.copy()
        self._bias = np.zeros((size, n))
        self._paa, self._pab, self._pbb = (p.copy() for p in self.cov0)
        self._dhat = np.zeros((size, n))
        self._over = np.zeros((size, n), dtype=np.int64)
        self._prev: tuple[FloatArray, FloatArray] | None = None  # the last measured q, qdot
        self._u_prev = np.zeros((size, n))
        self._filtered: tuple[FloatArray, FloatArray] | None = None  # y_f, u_f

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
                   column([1.0 / w if w > 0.0 else math.inf for w in wdt]))  # 0: the scalar stops
            self._per_dt[dt] = got
        return got

    def _observe(self, dt: float, q: FloatArray, v: FloatArray, beta: FloatArray) -> None:
        """Filter the torque the nominal arm received over the last step (at the midpoint state) and its command."""
        if self._prev is None:
            return
        q0, v0 = self._prev
        mid_q = q + q0
        mid_q *= 0.5
        mid_v = v + v0
        mid_v *= 0.5
        acc = (v - v0) / dt
        y = self.model.inverse_dynamics(mid_q, mid_v, acc)  # M acc + C qdot + G at the midpoint
        u = self._u_prev
        if self._filtered is None:
            self._filtered = (y, u.copy())
            return
        yf, uf = self._filtered
        y -= yf
        y *= beta
        y += yf  # f + beta (raw - f)
        un = u - uf
        un *= beta
        un += uf
        self._filtered = (y, un)

    def _fit(self, forget: FloatArray, inv_wdt: FloatArray) -> None:
        """One least-squares update of [alpha, b] of every joint, with the reset, the cap of P and the projection."""
        assert self._filtered is not None
        y, phi = self._filtered
        alpha, bias = self._alpha, self._bias
        error = y - alpha * phi
        error -= bias  # y - a phi - b
        big = np.abs(error) > self.ratio * np.abs(phi) + self.floor
        over = np.where(big, self._over + 1, 0)
        self._over = over
        paa, pab, pbb = self._paa, self._pab, self._pbb
        hit = over == self.reset_steps
        if hit.any():  # reset_steps samples in a row beyond the threshold: back to the start covariance
            paa, pab, pbb = (np.where(hit, p0, p) for p0, p in zip(self.cov0, (paa, pab, pbb), strict=True))
        pwa = paa * phi
        pwa += pab  # P_aa phi + P_ab
        pwb = pab * phi
        pwb += pbb  # P_ab phi + P_bb
        den = phi * pwa
        den += inv_wdt
        den += pwb  # 1 / (weight dt) + phi pw_a + pw_b
        inv = 1.0 / den
        ka, kb = pwa * inv, pwb * inv
        alpha = alpha + ka * error
        bias = bias + kb * error
        paa = (paa - ka * pwa) / forget
        pab = (pab - ka * pwb) / forget
        pbb = (pbb - kb * pwb) / forget
        ra = paa / self.cov0[0]
        rb = pbb / self.cov0[2] if self.fits_bias else np.where(self.cov0[2] > 0.0, pbb / self.cov0[2], 0.0)
        cap = np.where(rb > ra, rb, ra)  # Python's max(ra, rb), NaN included
        wound = cap > 1.0
        if wound.any():  # no excitation: forgetting alone would wind P up without bound
            paa, pab, pbb = (np.where(wound, p / cap, p) for p in (paa, pab, pbb))
        self._paa, self._pab, self._pbb = paa, pab, pbb
        self._alpha = np.minimum(np.maximum(alpha, self.lo), self.hi)
        self._bias = bias

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """Fit alpha_hat on the step that just ended, integrate d_hat, then u = (tau_des - d_hat) / alpha_hat."""
        tau, s = self.desired_torque(q, v, ref)
        dt = ref.dt
        if dt > 0.0:
            beta, forget, inv_wdt = self._step_constants(dt)
            self._observe(dt, q, v, beta)
            if self._filtered is not None:
                self._fit(forget, inv_wdt)
        old = self._dhat
        new = old + dt * self.ki * s  # d + (dt K_I) s
        alpha = self._alpha
        u: FloatArray = (tau - new) / alpha
        if self.limited:  # beyond the limit: clip and hold d_hat
            over = np.abs(u) > self.limit
            if over.any():
                new = np.where(over, old, new)
                u = np.where(over, np.copysign(np.minimum(np.abs((tau - old) / alpha), self.limit), u), u)
        self._dhat = new
        self._prev = (q.copy(), v.copy())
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
        if self._prev is not None:
            for a in self._prev:
                a[lanes] = 0.0
        if self._filtered is not None:
            for a in self._filtered:
                a[lanes] = 0.0


LAWS: dict[str, type[BatchCtc] | type[BatchPidFc] | type[BatchFtsmcFc]] = {
    "ftc": BatchFtc, "ctc": BatchCtc, "pid_fc": BatchPidFc, "mrac_pid": BatchMracPid, "ftsmc_fc": BatchFtsmcFc,
    "ftc_rls": BatchFtcRls,
}
"""The batched law of each controller name (:data:`~ftc_arm_ros.core.params.CONTROLLER_NAMES`)."""
