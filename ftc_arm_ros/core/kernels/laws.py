"""The arithmetic of :mod:`~ftc_arm_ros.core.laws` as compiled loops over lanes and joints.

Why. At B = 1 (the node, 1 kHz) a law of a dozen numpy expressions costs tens of microseconds
of per-call overhead; at B ~ 1000 each expression walks memory again. Each kernel here is one
stretch of a law between (or around) its arm calls, the arm call itself staying in Python
(pinocchio for a URDF arm). Every kernel repeats the numpy expression it replaces operation
for operation and operand for operand, so a lane's floats are the numpy law's bits:

- ``error_model="numpy"``: a division by zero gives inf or NaN as numpy does (no exception):
  the engine detects a diverging run by its non-finite command;
- :func:`_minimum` and :func:`_maximum` are numpy's ``minimum`` and ``maximum``, NaN and
  signed zeros included (Python's ``min`` and ``max`` drop a NaN in second place);
- a NaN's sign and payload may differ (LLVM may swap the operands of a commutative operation
  and x86 keeps the first of two NaNs): nothing reads them, so no other float depends on them;
- ``x ** p`` is the C library's ``pow``, Python's float power. numpy's ``np.power`` takes a
  vectorised path on AVX-512 machines (SVML, at any B) that is 1 ulp off ``pow`` on one input
  in twenty: there FTSMC-FC gives the scalar law's bits, the numpy law's to rounding.

Arrays are (B, n) (one row per run, one column per joint) or (B, 1) (one value per run), of
any layout and read-only where only read: the engine passes views of its state, and one
compiled version per kernel (loaded from the cache at import) takes them all. Every kernel
checks the shapes before reading, since a loop past an array's end reads memory instead of
raising. The loops run joint by joint with the lanes inside: at B = 1000 the long inner loop
takes half the time of the row-by-row order (every element is independent of the others, so
the order changes no float).
"""

from __future__ import annotations

import math

import numba
from numba import types

from ..types import FloatArray, IntArray

_IN = types.Array(types.float64, 2, "A", readonly=True)
"""A float array the kernel reads: any layout, read-only or not (one compiled version for all)."""
_OUT = types.Array(types.float64, 2, "A")
"""A float array the kernel writes."""
_INT_IN = types.Array(types.int64, 2, "A", readonly=True)
_INT_OUT = types.Array(types.int64, 2, "A")
_F = types.float64
_B = types.boolean


@numba.njit(cache=True, error_model="numpy")
def _minimum(a: float, b: float) -> float:
    """np.minimum(a, b): a NaN a or b wins (a first); of equal values (+0 and -0) it is b."""
    return a if a < b or a != a else b


@numba.njit(cache=True, error_model="numpy")
def _maximum(a: float, b: float) -> float:
    """np.maximum(a, b): a NaN a or b wins (a first); of equal values (+0 and -0) it is b."""
    return a if a > b or a != a else b


@numba.njit(cache=True)
def _check(b: int, n: int, shapes: tuple[tuple[int, ...], ...]) -> None:
    """ValueError unless every one of ``shapes`` is (b, n): (B, n) per joint, (B, 1) per run, B as the gains'."""
    for shape in shapes:
        if shape[0] != b or shape[1] != n:
            raise ValueError("a law's input does not have its gains' shape: (B, n) per joint, (B, 1) per run")


@numba.njit(cache=True, error_model="numpy")
def _u_pid(i: int, j: int, q: FloatArray, v: FloatArray, q_ref: FloatArray, qdot_ref: FloatArray, dt: float,
           kp: FloatArray, ki: FloatArray, kd: FloatArray, integral: FloatArray) -> float:
    """u_pid = -(Kp e + Ki int e + Kd edot) of lane i, joint j; the integral advanced by e dt first."""
    e = q[i, j] - q_ref[i, j]
    integral[i, j] = integral[i, j] + e * dt
    u: float = -(kp[i, j] * e + ki[i, j] * integral[i, j] + kd[i, j] * (v[i, j] - qdot_ref[i, j]))
    return u


@numba.njit((_IN, _IN, _IN, _IN, _IN, _IN, _OUT, _OUT), cache=True, error_model="numpy")
def ctc_errors(q: FloatArray, v: FloatArray, q_ref: FloatArray, qdot_ref: FloatArray, qddot_ref: FloatArray,
               lam: FloatArray, s: FloatArray, r: FloatArray) -> None:
    """Into ``s`` and ``r``: s = Lambda e + edot (eq. 8) and r = qddot_d - Lambda edot (eq. 10)."""
    b, n = s.shape
    _check(b, n, (q.shape, v.shape, q_ref.shape, qdot_ref.shape, qddot_ref.shape, lam.shape, r.shape))
    for j in range(n):
        for i in range(b):
            de = v[i, j] - qdot_ref[i, j]
            s[i, j] = lam[i, j] * (q[i, j] - q_ref[i, j]) + de
            r[i, j] = qddot_ref[i, j] - lam[i, j] * de


@numba.njit((_OUT, _IN, _IN), cache=True, error_model="numpy")
def ctc_torque(tau: FloatArray, ks: FloatArray, s: FloatArray) -> None:
    """``tau`` (M r + C qdot + G) becomes tau_des = tau - Ks s (eq. 11), in place."""
    b, n = tau.shape
    _check(b, n, (ks.shape, s.shape))
    for j in range(n):
        for i in range(b):
            tau[i, j] -= ks[i, j] * s[i, j]


@numba.njit((_OUT, _IN, _IN, _F, _IN, _IN, _IN, _IN, _IN, _OUT), cache=True, error_model="numpy")
def ftc_command(tau: FloatArray, s: FloatArray, ks: FloatArray, dt: float, gamma: FloatArray, lo: FloatArray,
                hi: FloatArray, lo2: FloatArray, limit: FloatArray, alpha: FloatArray) -> None:
    """FTC's step after the arm call: tau_des, the sqrt update of ``alpha``, projection, anti-windup.

    ``tau`` holds M r + C qdot + G on entry and the command u on return; ``alpha`` is updated
    in place. Beyond the limit a joint keeps its old estimate and is clipped.
    """
    b, n = tau.shape
    _check(b, n, (s.shape, ks.shape, gamma.shape, limit.shape, alpha.shape))
    _check(b, 1, (lo.shape, hi.shape, lo2.shape))
    for j in range(n):
        for i in range(b):
            t = tau[i, j] - ks[i, j] * s[i, j]
            old = alpha[i, j]
            w = dt * gamma[i, j] * t * s[i, j]
            sq = old * old + 2.0 * w
            new = lo[i, 0] if sq <= lo2[i, 0] else _minimum(math.sqrt(sq), hi[i, 0])
            u = t / new
            if abs(u) > limit[i, j]:  # beyond the limit: keep the old estimate and clip
                new = old
                u = math.copysign(_minimum(abs(t / old), limit[i, j]), u)
            alpha[i, j] = new
            tau[i, j] = u


@numba.njit((_IN, _IN, _IN, _IN, _F, _IN, _IN, _IN, _OUT, _IN, _OUT), cache=True, error_model="numpy")
def pid_fc_command(q: FloatArray, v: FloatArray, q_ref: FloatArray, qdot_ref: FloatArray, dt: float,
                   kp: FloatArray, ki: FloatArray, kd: FloatArray, integral: FloatArray, compensation: FloatArray,
                   u: FloatArray) -> None:
    """Into ``u``: u_pid / alpha_f, the ``integral`` advanced in place."""
    b, n = u.shape
    _check(b, n, (q.shape, v.shape, q_ref.shape, qdot_ref.shape, kp.shape, ki.shape, kd.shape, integral.shape,
                  compensation.shape))
    for j in range(n):
        for i in range(b):
            u[i, j] = _u_pid(i, j, q, v, q_ref, qdot_ref, dt, kp, ki, kd, integral) / compensation[i, j]


@numba.njit((_IN, _IN, _IN, _IN, _IN, _F, _IN, _IN, _IN, _OUT, _IN, _IN, _IN, _IN, _IN, _IN, _B, _OUT, _OUT, _OUT,
            _OUT), cache=True, error_model="numpy")
def mrac_command(q: FloatArray, v: FloatArray, q_ref: FloatArray, qdot_ref: FloatArray, qddot_ref: FloatArray,
                 dt: float, kp: FloatArray, ki: FloatArray, kd: FloatArray, integral: FloatArray, lam: FloatArray,
                 gamma: FloatArray, theta_max: FloatArray, two_w: FloatArray, w_w: FloatArray, limit: FloatArray,
                 advance: bool, theta: FloatArray, qm: FloatArray, vm: FloatArray, out: FloatArray) -> None:
    """Into ``out``: theta o u_pid, after the reference model, theta's update, projection and anti-windup.

    ``advance``: step the model (q_m, q_dot_m) over dt; else start it at the measured state.
    ``integral``, ``theta``, ``qm`` and ``vm`` are updated in place.
    """
    b, n = out.shape
    _check(b, n, (q.shape, v.shape, q_ref.shape, qdot_ref.shape, qddot_ref.shape, kp.shape, ki.shape, kd.shape,
                  integral.shape, lam.shape, gamma.shape, limit.shape, theta.shape, qm.shape, vm.shape))
    _check(b, 1, (theta_max.shape, two_w.shape, w_w.shape))
    for j in range(n):
        for i in range(b):
            u = _u_pid(i, j, q, v, q_ref, qdot_ref, dt, kp, ki, kd, integral)
            if advance:
                am = qddot_ref[i, j] + two_w[i, 0] * (qdot_ref[i, j] - vm[i, j]) + w_w[i, 0] * (q_ref[i, j] - qm[i, j])
                vm[i, j] = vm[i, j] + dt * am
                qm[i, j] = qm[i, j] + dt * vm[i, j]
            else:
                qm[i, j], vm[i, j] = q[i, j], v[i, j]
            s = (v[i, j] - vm[i, j]) + lam[i, j] * (q[i, j] - qm[i, j])
            old = theta[i, j]
            new = _minimum(_maximum(old - dt * gamma[i, j] * s * u, 1.0), theta_max[i, 0])
            x = new * u
            if abs(x) > limit[i, j]:  # anti-windup: a command beyond the limit keeps theta and is clipped
                new = old
                x = _maximum(-limit[i, j], _minimum(limit[i, j], old * u))
            theta[i, j] = new
            out[i, j] = x


@numba.njit((_IN, _IN, _IN, _IN, _IN, _IN, _IN, _IN, _IN, _IN, _OUT), cache=True, error_model="numpy")
def ftsmc_reference(q: FloatArray, v: FloatArray, q_ref: FloatArray, qdot_ref: FloatArray, qddot_ref: FloatArray,
                    lam: FloatArray, k1: FloatArray, k2: FloatArray, power: FloatArray, boundary: FloatArray,
                    r: FloatArray) -> None:
    """Into ``r``: qddot_d - Lambda edot - (K1 sigma + K2 |sigma|^rho sat(sigma / phi)), sigma = edot + Lambda e."""
    b, n = r.shape
    _check(b, n, (q.shape, v.shape, q_ref.shape, qdot_ref.shape, qddot_ref.shape, lam.shape, k1.shape, k2.shape))
    _check(b, 1, (power.shape, boundary.shape))
    for j in range(n):
        for i in range(b):
            de = v[i, j] - qdot_ref[i, j]
            sigma = de + lam[i, j] * (q[i, j] - q_ref[i, j])
            sat = _minimum(_maximum(sigma / boundary[i, 0], -1.0), 1.0)
            reach = k1[i, j] * sigma + k2[i, j] * abs(sigma) ** power[i, 0] * sat
            r[i, j] = qddot_ref[i, j] - lam[i, j] * de - reach


@numba.njit((_OUT, _IN), cache=True, error_model="numpy")
def divide(u: FloatArray, by: FloatArray) -> None:
    """``u`` / ``by``, in place: the FC laws' division by the known alpha."""
    b, n = u.shape
    _check(b, n, (by.shape,))
    for j in range(n):
        for i in range(b):
            u[i, j] = u[i, j] / by[i, j]


@numba.njit((_IN, _IN, _IN, _IN, _F, _OUT, _OUT, _OUT), cache=True, error_model="numpy")
def rls_midpoint(q: FloatArray, v: FloatArray, q0: FloatArray, v0: FloatArray, dt: float, mid_q: FloatArray,
                 mid_v: FloatArray, acc: FloatArray) -> None:
    """Into ``mid_q``, ``mid_v``, ``acc``: the last step's midpoint state and mean acceleration (v - v0) / dt."""
    b, n = mid_q.shape
    _check(b, n, (q.shape, v.shape, q0.shape, v0.shape, mid_v.shape, acc.shape))
    for j in range(n):
        for i in range(b):
            mid_q[i, j] = (q[i, j] + q0[i, j]) * 0.5
            mid_v[i, j] = (v[i, j] + v0[i, j]) * 0.5
            acc[i, j] = (v[i, j] - v0[i, j]) / dt


@numba.njit((_IN, _IN, _B, _OUT, _OUT, _IN, _IN, _IN, _INT_IN, _IN, _IN, _IN, _IN, _IN, _IN, _IN, _OUT, _OUT, _OUT,
            _OUT, _OUT, _INT_OUT), cache=True, error_model="numpy")
def rls_fit(y: FloatArray, u: FloatArray, start: bool, y_f: FloatArray, u_f: FloatArray, beta: FloatArray,
            ratio: FloatArray, floor: FloatArray, reset_steps: IntArray, paa0: FloatArray, pab0: FloatArray,
            pbb0: FloatArray, forget: FloatArray, inv_wdt: FloatArray, lo: FloatArray, hi: FloatArray,
            alpha: FloatArray, bias: FloatArray, paa: FloatArray, pab: FloatArray, pbb: FloatArray,
            over: IntArray) -> None:
    """The filter (``y_f``, ``u_f`` += beta (raw - filtered); ``start``: they already hold y, u) and one fit.

    The fit: the prediction error, the reset of P after ``reset_steps`` large errors in a row,
    the least-squares gain, the forgetting, the cap of P at its start value and the projection
    of alpha. Every state array is updated in place.
    """
    b, n = alpha.shape
    _check(b, n, (y.shape, u.shape, y_f.shape, u_f.shape, paa0.shape, pab0.shape, pbb0.shape, bias.shape, paa.shape,
                  pab.shape, pbb.shape, over.shape))
    _check(b, 1, (beta.shape, ratio.shape, floor.shape, reset_steps.shape, forget.shape, inv_wdt.shape, lo.shape,
                  hi.shape))
    for j in range(n):
        for i in range(b):
            if not start:  # f + beta (raw - f)
                y_f[i, j] = (y[i, j] - y_f[i, j]) * beta[i, 0] + y_f[i, j]
                u_f[i, j] = (u[i, j] - u_f[i, j]) * beta[i, 0] + u_f[i, j]
            phi = u_f[i, j]
            error = y_f[i, j] - alpha[i, j] * phi - bias[i, j]
            count = over[i, j] + 1 if abs(error) > ratio[i, 0] * abs(phi) + floor[i, 0] else 0
            over[i, j] = count
            if count == reset_steps[i, 0]:  # reset_steps samples in a row beyond the threshold: P back to P_0
                paa[i, j], pab[i, j], pbb[i, j] = paa0[i, j], pab0[i, j], pbb0[i, j]
            p_aa, p_ab, p_bb = paa[i, j], pab[i, j], pbb[i, j]
            pwa = p_aa * phi + p_ab
            pwb = p_ab * phi + p_bb
            inv = 1.0 / (phi * pwa + inv_wdt[i, 0] + pwb)  # 1 / (1 / (weight dt) + phi pw_a + pw_b)
            ka, kb = pwa * inv, pwb * inv
            a = alpha[i, j] + ka * error
            bias[i, j] = bias[i, j] + kb * error
            p_aa = (p_aa - ka * pwa) / forget[i, 0]
            p_ab = (p_ab - ka * pwb) / forget[i, 0]
            p_bb = (p_bb - kb * pwb) / forget[i, 0]
            ra = p_aa / paa0[i, j]
            rb = p_bb / pbb0[i, j] if pbb0[i, j] > 0.0 else 0.0  # b not fitted: no ratio
            cap = rb if rb > ra else ra  # Python's max(ra, rb), NaN included
            if cap > 1.0:  # no excitation: forgetting alone would wind P up without bound
                p_aa, p_ab, p_bb = p_aa / cap, p_ab / cap, p_bb / cap
            paa[i, j], pab[i, j], pbb[i, j] = p_aa, p_ab, p_bb
            alpha[i, j] = _minimum(_maximum(a, lo[i, 0]), hi[i, 0])


@numba.njit((_OUT, _IN, _IN, _F, _IN, _IN, _IN, _OUT, _IN, _IN, _OUT, _OUT), cache=True, error_model="numpy")
def rls_command(tau: FloatArray, s: FloatArray, ks: FloatArray, dt: float, ki: FloatArray, limit: FloatArray,
                alpha: FloatArray, dhat: FloatArray, q: FloatArray, v: FloatArray, q_prev: FloatArray,
                v_prev: FloatArray) -> None:
    """ftc_rls's command after the fit: tau_des, d_hat += dt K_I s, u = (tau_des - d_hat) / alpha, anti-windup.

    ``tau`` holds M r + C qdot + G on entry and the command u on return; ``dhat`` is updated in
    place (held beyond the limit) and ``q_prev``, ``v_prev`` become q, v.
    """
    b, n = tau.shape
    _check(b, n, (s.shape, ks.shape, ki.shape, limit.shape, alpha.shape, dhat.shape, q.shape, v.shape, q_prev.shape,
                  v_prev.shape))
    for j in range(n):
        for i in range(b):
            t = tau[i, j] - ks[i, j] * s[i, j]
            old = dhat[i, j]
            new = old + dt * ki[i, j] * s[i, j]  # d + (dt K_I) s
            u = (t - new) / alpha[i, j]
            if abs(u) > limit[i, j]:  # beyond the limit: clip and hold d_hat
                new = old
                u = math.copysign(_minimum(abs((t - old) / alpha[i, j]), limit[i, j]), u)
            dhat[i, j] = new
            tau[i, j] = u
            q_prev[i, j], v_prev[i, j] = q[i, j], v[i, j]
