"""``ftc_rls``: FTC whose effectiveness estimate is a least-squares fit of the torque balance.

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
:mod:`ftc_arm_ros.core.controllers`), and V = 1/2 s'Ms + sum (d_hat_i - d_i)^2 / (2 K_I,i)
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
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .arm import ArmModel, State
from .controllers import AdaptationGains, CtcController, CtcGains, restore_fields, snapshot_fields
from .trajectory import Reference
from .types import Joints, Pair, as_pair


@dataclass(frozen=True)
class RlsGains:
    """The least-squares estimate's settings and the integral gain of ``ftc_rls``."""

    bandwidth: float = 300.0
    """rad/s of the low-pass on both sides of the torque balance."""
    weight: float = 1.0
    """Weight of one second of prediction error against the start covariance, 1/(N m)^2/s."""
    forgetting_time: float = 2.0
    """s: the fit's memory between changes."""
    bias_variance: float = 1.0
    """Start (and reset) variance of b_hat, (N m)^2; 0 fits alpha alone."""
    reset_ratio: float = 0.05
    reset_floor: float = 0.05
    reset_steps: int = 2
    integral_gain: Joints = (10000.0, 1000.0)
    """K_I of d_hat_dot = K_I s per joint, N m s/rad per s."""


DEFAULT_RLS = RlsGains()


class RlsFtcController(CtcController):
    """CTC whose command is (tau_des - d_hat) / alpha_hat, alpha_hat from a reset least-squares fit."""

    name = "ftc_rls"
    STATE_FIELDS: tuple[str, ...] = (
        "_alpha", "_bias", "_cov", "_dhat", "_last_t", "_prev", "_u_prev", "_y_f", "_u_f",
        "_over", "resets", "frozen_steps",
    )

    def __init__(self, model: ArmModel, gains: CtcGains, adaptation: AdaptationGains, rls: RlsGains = DEFAULT_RLS,
                 torque_limit: Joints = (0.0, 0.0)) -> None:
        super().__init__(model, gains)
        self.adaptation = adaptation
        self.rls = rls
        self.torque_limit = torque_limit
        g1, g2 = adaptation.gamma
        b = rls.bias_variance
        self._cov0 = (g1, 0.0, b, g2, 0.0, b)
        """(P_aa, P_ab, P_bb) of joint 1, then of joint 2, at the start and after a reset: diag(gamma_i, b)."""
        self.reset()
        self.frozen_steps = [0, 0]
        """Samples per joint whose command was clipped to the limit (d_hat held)."""
        self.resets = [0, 0]
        """Covariance resets per joint (each is a change the fit noticed)."""

    @property
    def alpha_hat(self) -> Pair:
        """Current estimate of the actuator effectiveness."""
        return self._alpha

    @property
    def bias_hat(self) -> Pair:
        """The fit's additive torque b_hat per joint, N m."""
        return self._bias

    @property
    def disturbance_hat(self) -> Pair:
        """The integral term d_hat per joint, N m."""
        return self._dhat

    def reset(self) -> None:
        """Return to the start: alpha_hat initial, no bias, start covariance, no history."""
        self._alpha: Pair = as_pair(self.adaptation.initial)
        self._bias: Pair = (0.0, 0.0)
        self._cov = self._cov0
        self._dhat: Pair = (0.0, 0.0)
        self._last_t: float | None = None
        self._prev: State | None = None
        self._u_prev: Pair | None = None
        self._y_f: Pair | None = None
        self._u_f: Pair | None = None
        self._over = [0, 0]

    def carry_over(self, previous: Any) -> None:
        """Keep the whole estimate of the ftc_rls this one replaces (gain change at run time)."""
        if isinstance(previous, RlsFtcController):
            for name in self.STATE_FIELDS:
                if name not in ("resets", "frozen_steps"):
                    setattr(self, name, getattr(previous, name))

    def snapshot(self) -> dict[str, Any]:
        """The internal state (:attr:`STATE_FIELDS`) for a checkpoint."""
        return snapshot_fields(self, self.STATE_FIELDS)

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from a :meth:`snapshot`."""
        restore_fields(self, self.STATE_FIELDS, state)

    def _observe(self, dt: float, x: State) -> None:
        """Filter the torque the nominal arm received over the last step and the command it was given."""
        if self._prev is None or self._u_prev is None or dt <= 0.0:
            return
        pq1, pq2, pv1, pv2 = self._prev
        q1, q2, v1, v2 = x
        acc1, acc2 = (v1 - pv1) / dt, (v2 - pv2) / dt
        m11, m12, m22, c1, c2, g1, g2 = self.model.terms(0.5 * (q1 + pq1), 0.5 * (q2 + pq2),
                                                         0.5 * (v1 + pv1), 0.5 * (v2 + pv2))
        y1 = m11 * acc1 + m12 * acc2 + c1 + g1
        y2 = m12 * acc1 + m22 * acc2 + c2 + g2
        u1, u2 = self._u_prev
        if self._y_f is None or self._u_f is None:
            self._y_f, self._u_f = (y1, y2), (u1, u2)
            return
        beta = -math.expm1(-self.rls.bandwidth * dt)
        yf1, yf2 = self._y_f
        uf1, uf2 = self._u_f
        self._y_f = (yf1 + beta * (y1 - yf1), yf2 + beta * (y2 - yf2))
        self._u_f = (uf1 + beta * (u1 - uf1), uf2 + beta * (u2 - uf2))

    def _fit(self, i: int, dt: float, forget: float) -> tuple[float, float]:
        """One least-squares update of joint i's [alpha, b]; returns them (alpha projected)."""
        assert self._y_f is not None and self._u_f is not None
        rls = self.rls
        a, b = self._alpha[i], self._bias[i]
        phi, y = self._u_f[i], self._y_f[i]
        paa, pab, pbb = self._cov[3 * i: 3 * i + 3]
        error = y - a * phi - b
        if abs(error) > rls.reset_ratio * abs(phi) + rls.reset_floor:
            self._over[i] += 1
            if self._over[i] == rls.reset_steps:
                paa, pab, pbb = self._cov0[3 * i: 3 * i + 3]
                self.resets[i] += 1
        else:
            self._over[i] = 0
        pw_a = paa * phi + pab
        pw_b = pab * phi + pbb
        gain = 1.0 / (1.0 / (rls.weight * dt) + phi * pw_a + pw_b)
        k_a, k_b = pw_a * gain, pw_b * gain
        a += k_a * error
        b += k_b * error
        paa, pab, pbb = (paa - k_a * pw_a) / forget, (pab - k_a * pw_b) / forget, (pbb - k_b * pw_b) / forget
        start = self._cov0
        cap = max(paa / start[3 * i], pbb / start[3 * i + 2] if start[3 * i + 2] > 0.0 else 0.0)
        if cap > 1.0:  # no excitation: forgetting alone would wind P up without bound
            paa, pab, pbb = paa / cap, pab / cap, pbb / cap
        cov = list(self._cov)
        cov[3 * i: 3 * i + 3] = (paa, pab, pbb)
        self._cov = (cov[0], cov[1], cov[2], cov[3], cov[4], cov[5])
        lo, hi = self.adaptation.bounds
        return min(max(a, lo), hi), b

    def command(self, t: float, x: State, ref: Reference) -> Pair:
        """Fit alpha_hat on the step that just ended, integrate d_hat, then u = (tau_des - d_hat) / alpha_hat."""
        t1, t2, s1, s2 = self.desired_torque(x, ref)
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        self._observe(dt, x)
        if self._y_f is not None and dt > 0.0:
            forget = math.exp(-dt / self.rls.forgetting_time)
            a1, b1 = self._fit(0, dt, forget)
            a2, b2 = self._fit(1, dt, forget)
            self._alpha, self._bias = (a1, a2), (b1, b2)
        d1, d2 = self._dhat
        k1, k2 = self.rls.integral_gain
        n1, n2 = d1 + dt * k1 * s1, d2 + dt * k2 * s2
        a1, a2 = self._alpha
        u1, n1 = self._limited(0, t1, a1, d1, n1)
        u2, n2 = self._limited(1, t2, a2, d2, n2)
        self._dhat = (n1, n2)
        self._prev = x
        self._u_prev = (u1, u2)
        return u1, u2

    def _limited(self, i: int, tau: float, alpha: float, old: float, new: float) -> tuple[float, float]:
        """u_i and the d_hat_i to keep: a command beyond the limit is clipped and d_hat_i held (anti-windup)."""
        u = (tau - new) / alpha
        limit = self.torque_limit[i]
        if limit > 0.0 and abs(u) > limit:
            self.frozen_steps[i] += 1
            return math.copysign(min(abs((tau - old) / alpha), limit), u), old
        return u, new
