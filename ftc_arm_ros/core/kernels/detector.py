"""The fault detector's per-sample loops (:mod:`ftc_arm_ros.core.detector`), over lanes and joints.

Why. At B = 1 a sample of the numpy rule cost some forty ufunc calls (about 40 us, too slow
for a 1 kHz node); at B = 1000 each of them walked the batch once more. Here the paper arm's
regressor rows of a lane go straight into its filter (Y is never stored), and the test is one
loop. Every expression is the numpy rule's, operand for operand and in its order (no fastmath,
and no FMA: the compiled code has none), so the floats are the same bits. ``FaultDetector``
keeps the checks, the fit (once per run, numpy's solve) and the messages.

Arrays: q, qdot, u (B, n); y, yf (B, n, P); a (B, n, P, P); c (B, n, P); the test's per-actuator
state (B, n). The kernels write into the detector's own arrays and allocate nothing.
"""

from __future__ import annotations

import math

import numba

from ..types import FloatArray, IntArray

Row = tuple[float, float, float, float, float]
"""One joint's row of the paper arm's regressor: its five base parameters' coefficients."""


@numba.njit(cache=True)
def finite(q: FloatArray, qdot: FloatArray, u: FloatArray) -> bool:
    """Whether every value of a sample is finite: checked before anything is changed."""
    for b in range(q.shape[0]):
        for i in range(q.shape[1]):
            if not (math.isfinite(q[b, i]) and math.isfinite(qdot[b, i]) and math.isfinite(u[b, i])):
                return False
    return True


@numba.njit(cache=True)
def _paper_rows(q1: float, q2: float, v1: float, v2: float, a1: float, a2: float, kc: float) -> tuple[Row, Row]:
    """The paper arm's two rows of Y at one state, each entry as the numpy rule computes it (the zeros included)."""
    c2 = math.cos(q2)
    ks2 = kc * math.sin(q2)
    c12 = math.cos(q1 + q2)
    return ((a1, c2 * (a1 + 0.5 * a2) - ks2 * v2 * (2.0 * v1 + v2), a2, math.cos(q1), c12),
            (0.0, 0.5 * c2 * a1 + ks2 * v1 * v1, a1 + a2, 0.0, c12))


@numba.njit(cache=True)
def paper_regressor(q: FloatArray, qdot: FloatArray, acc: FloatArray, kc: FloatArray, y: FloatArray) -> None:
    """Y (B, 2, 5) of the paper arm into ``y`` (:func:`ftc_arm_ros.core.detector.regressor`)."""
    for b in range(q.shape[0]):
        row1, row2 = _paper_rows(q[b, 0], q[b, 1], qdot[b, 0], qdot[b, 1], acc[b, 0], acc[b, 1], kc[b])
        for j in range(5):
            y[b, 0, j] = row1[j]
            y[b, 1, j] = row2[j]


@numba.njit(cache=True)
def _low_pass(b: int, i: int, y: Row | FloatArray, u: float, yf: FloatArray, uf: FloatArray, beta: float,
              filtered: bool) -> None:
    """Lane b, joint i: yf += (y - yf) beta and uf likewise; the first interval's values when not ``filtered``."""
    if filtered:
        for j in range(yf.shape[2]):
            yf[b, i, j] += (y[j] - yf[b, i, j]) * beta
        uf[b, i] += (u - uf[b, i]) * beta
    else:
        for j in range(yf.shape[2]):
            yf[b, i, j] = y[j]
        uf[b, i] = u


@numba.njit(cache=True)
def _learn(yf: FloatArray, uf: FloatArray, a: FloatArray, c: FloatArray) -> None:
    """The normal equations of every lane and joint: a += yf yf^T, c += yf uf.

    A pass of its own: inside the filter's loop it kept LLVM from inlining that, five times slower.
    """
    for b in range(yf.shape[0]):
        for i in range(yf.shape[1]):
            for j in range(yf.shape[2]):
                for k in range(yf.shape[2]):
                    a[b, i, j, k] += yf[b, i, j] * yf[b, i, k]
                c[b, i, j] += yf[b, i, j] * uf[b, i]


@numba.njit(cache=True)
def paper_step(q: FloatArray, qdot: FloatArray, u: FloatArray, dt: float, beta: float, kc: FloatArray,
               q_prev: FloatArray, qdot_prev: FloatArray, yf: FloatArray, uf: FloatArray, filtered: bool,
               learn: bool, a: FloatArray, c: FloatArray) -> bool:
    """One interval of the paper arm: Y at the midpoint state and the mean acceleration, filtered, learnt.

    False (and nothing written) when a value is not finite. ``q_prev``, ``qdot_prev`` become this
    sample's.
    """
    if not finite(q, qdot, u):
        return False
    for b in range(q.shape[0]):
        row1, row2 = _paper_rows(0.5 * (q[b, 0] + q_prev[b, 0]), 0.5 * (q[b, 1] + q_prev[b, 1]),
                                 0.5 * (qdot[b, 0] + qdot_prev[b, 0]), 0.5 * (qdot[b, 1] + qdot_prev[b, 1]),
                                 (qdot[b, 0] - qdot_prev[b, 0]) / dt, (qdot[b, 1] - qdot_prev[b, 1]) / dt, kc[b])
        for i in range(2):
            q_prev[b, i] = q[b, i]
            qdot_prev[b, i] = qdot[b, i]
        _low_pass(b, 0, row1, u[b, 0], yf, uf, beta, filtered)
        _low_pass(b, 1, row2, u[b, 1], yf, uf, beta, filtered)
    if learn:
        _learn(yf, uf, a, c)
    return True


@numba.njit(cache=True)
def filter_step(y: FloatArray, u: FloatArray, yf: FloatArray, uf: FloatArray, beta: float, filtered: bool,
                learn: bool, a: FloatArray, c: FloatArray) -> None:
    """One interval of any arm, its Y (B, n, P) given: filtered, learnt if ``learn``."""
    for b in range(y.shape[0]):
        for i in range(y.shape[1]):
            _low_pass(b, i, y[b, i], u[b, i], yf, uf, beta, filtered)
    if learn:
        _learn(yf, uf, a, c)


@numba.njit(cache=True)
def _judge_one(b: int, i: int, tau_hat: float, uf: FloatArray, slack: float, floor: float, hold: int, t_ns: int,
               count: IntArray, detected_at_ns: IntArray, level: IntArray, alpha: FloatArray,
               residual: FloatArray) -> None:
    """Actuator (b, i) at ``t_ns``: fails when |uf - tau_hat| > slack |uf| + floor; the hold, the latch.

    Level 2 (ERROR) once detected, else 1 (WARN) while failing, else 0; alpha NaN where |uf| <= floor.
    """
    r = uf[b, i] - tau_hat
    magnitude = abs(uf[b, i])
    failing = abs(r) > slack * magnitude + floor
    count[b, i] = count[b, i] + 1 if failing else 0
    if count[b, i] >= hold and detected_at_ns[b, i] < 0:
        detected_at_ns[b, i] = t_ns
    level[b, i] = 2 if detected_at_ns[b, i] >= 0 else 1 if failing else 0
    alpha[b, i] = tau_hat / uf[b, i] if magnitude > floor else math.nan
    residual[b, i] = r


@numba.njit(cache=True)
def judge(tau_hat: FloatArray, uf: FloatArray, slack: float, floor: float, hold: int, t_ns: int,
          count: IntArray, detected_at_ns: IntArray, level: IntArray, alpha: FloatArray,
          residual: FloatArray) -> None:
    """The test of every actuator (the rule's steps 4 and 5) on tau_hat (B, n); ``slack`` = 1 - alpha_threshold.

    Writes the counts, detection times, levels, estimated effectiveness and residuals.
    """
    for b in range(uf.shape[0]):
        for i in range(uf.shape[1]):
            _judge_one(b, i, tau_hat[b, i], uf, slack, floor, hold, t_ns, count, detected_at_ns, level, alpha,
                       residual)


@numba.njit(cache=True)
def judge5(yf: FloatArray, theta: FloatArray, uf: FloatArray, slack: float, floor: float, hold: int, t_ns: int,
           count: IntArray, detected_at_ns: IntArray, level: IntArray, alpha: FloatArray,
           residual: FloatArray) -> None:
    """:func:`judge` on tau_hat = Yf . theta of five parameters, the products added left to right.

    That order gives the same floats for any batch size (matmul's or einsum's may depend on it).
    """
    for b in range(uf.shape[0]):
        for i in range(uf.shape[1]):
            tau = yf[b, i, 0] * theta[b, i, 0] + yf[b, i, 1] * theta[b, i, 1]
            tau += yf[b, i, 2] * theta[b, i, 2]
            tau += yf[b, i, 3] * theta[b, i, 3]
            tau += yf[b, i, 4] * theta[b, i, 4]
            _judge_one(b, i, tau, uf, slack, floor, hold, t_ns, count, detected_at_ns, level, alpha, residual)
