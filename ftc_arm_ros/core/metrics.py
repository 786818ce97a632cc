"""Table 2 and Table 3 metrics as functions of arrays (definitions: docs/analysis.md).

Tracking metrics are taken over samples with t >= t_f (the whole run if there is no
fault); the steady-state window is the last ``ss_window`` seconds. Table 3 scalars pool
both joints (every sample of both joints weighs the same); per-joint values come as lists.
Settling times are counted from t_f, as the paper's 0.084 s "after the fault".
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import MetricsError
from .types import FloatArray

# Samples are compared with window edges with this slack, so that t = k dt computed in
# floating point still counts as lying on an edge such as 8.0 s.
TIME_SLACK = 1e-9


class TrackingMetrics(NamedTuple):
    """Table 3 figures, pooled over joints and per joint."""

    rmse_q: float
    rmse_qdot: float
    peak_q: float
    ss_mae_q: float
    rmse_q_joint: list[float]
    rmse_qdot_joint: list[float]
    peak_q_joint: list[float]
    ss_mae_q_joint: list[float]


class EstimationMetrics(NamedTuple):
    """Table 2 figures per joint."""

    alpha_settling_s: list[float | None]
    alpha_mae: list[float]
    alpha_rel_mae_pct: list[float | None]
    """None for a joint whose true alpha is 0 (a stuck actuator) in the window: no relative error."""


def _series(t: ArrayLike, *arrays: ArrayLike) -> tuple[FloatArray, list[FloatArray]]:
    tt = np.asarray(t, dtype=float)
    if tt.ndim != 1 or tt.size == 0:
        raise MetricsError(f"t must be a non-empty 1-D array, got shape {tt.shape}")
    if tt.size > 1 and not np.all(np.diff(tt) > 0):
        raise MetricsError("t must be strictly increasing")
    out = []
    for i, a in enumerate(arrays):
        arr = np.asarray(a, dtype=float)
        if arr.ndim == 1:
            arr = arr[:, None]
        if arr.shape[0] != tt.size:
            raise MetricsError(f"array {i} has {arr.shape[0]} samples, t has {tt.size}")
        out.append(arr)
    return tt, out


def _window(t: FloatArray, start: float, what: str) -> NDArray[np.bool_]:
    mask = t >= start - TIME_SLACK
    if not mask.any():
        raise MetricsError(f"no samples in the {what} window (t >= {start:g} s; last t = {t[-1]:g} s)")
    return mask


def tracking_metrics(
    t: ArrayLike,
    q: ArrayLike,
    q_ref: ArrayLike,
    qdot: ArrayLike,
    qdot_ref: ArrayLike,
    fault_time: float,
    ss_window: float = 2.0,
) -> TrackingMetrics:
    """RMSE(q), RMSE(qdot), Peak(q) over t >= t_f and SS MAE(q) over the last ``ss_window`` s."""
    tt, (qa, qr, va, vr) = _series(t, q, q_ref, qdot, qdot_ref)
    if qa.shape != qr.shape or va.shape != vr.shape or qa.shape != va.shape:
        raise MetricsError(f"q, q_ref, qdot, qdot_ref differ in shape: {qa.shape}, {qr.shape}, {va.shape}, {vr.shape}")
    post = _window(tt, max(fault_time, float(tt[0])), "post-fault")
    ss = _window(tt, float(tt[-1]) - ss_window, "steady-state")
    e = (qa - qr)[post]
    ev = (va - vr)[post]
    ess = np.abs(qa - qr)[ss]
    return TrackingMetrics(
        rmse_q=float(np.sqrt(np.mean(e**2))),
        rmse_qdot=float(np.sqrt(np.mean(ev**2))),
        peak_q=float(np.max(np.abs(e))),
        ss_mae_q=float(np.mean(ess)),
        rmse_q_joint=np.sqrt(np.mean(e**2, axis=0)).tolist(),
        rmse_qdot_joint=np.sqrt(np.mean(ev**2, axis=0)).tolist(),
        peak_q_joint=np.max(np.abs(e), axis=0).tolist(),
        ss_mae_q_joint=np.mean(ess, axis=0).tolist(),
    )


def settling_times(
    t: ArrayLike, estimate: ArrayLike, truth: ArrayLike, fault_time: float, band: float = 0.1
) -> list[float | None]:
    """Per column: time after t_f from which |estimate - truth| <= band for good; None if never."""
    tt, (est, tru) = _series(t, estimate, truth)
    if fault_time < 0:
        return [None] * est.shape[1]
    post = _window(tt, fault_time, "post-fault")
    tp = tt[post]
    inside = np.abs(est[post] - tru[post]) <= band
    result: list[float | None] = []
    for j in range(inside.shape[1]):
        outside = np.flatnonzero(~inside[:, j])
        if outside.size == 0:
            result.append(float(tp[0] - fault_time))
        elif outside[-1] == tp.size - 1:
            result.append(None)
        else:
            result.append(float(tp[outside[-1] + 1] - fault_time))
    return result


def estimation_metrics(
    t: ArrayLike,
    alpha_hat: ArrayLike,
    alpha: ArrayLike,
    fault_time: float,
    mae_window: float = 2.0,
    band: float = 0.1,
) -> EstimationMetrics:
    """Settling times, MAE and relative MAE (% of the true alpha) over the last ``mae_window`` s.

    The relative MAE of a joint whose true alpha is 0 anywhere in the window (a stuck
    actuator) is None: a relative error of 0 is not defined.
    """
    tt, (est, tru) = _series(t, alpha_hat, alpha)
    win = _window(tt, float(tt[-1]) - mae_window, "alpha MAE")
    err = np.abs(est - tru)[win]
    truth = tru[win]
    rel: list[float | None] = []
    for j in range(err.shape[1]):
        defined = bool(np.all(truth[:, j] != 0.0))
        rel.append(float(100.0 * np.mean(err[:, j] / truth[:, j])) if defined else None)
    return EstimationMetrics(
        alpha_settling_s=settling_times(tt, est, tru, fault_time, band),
        alpha_mae=np.mean(err, axis=0).tolist(),
        alpha_rel_mae_pct=rel,
    )


def report(
    controller: str,
    t: ArrayLike,
    q: ArrayLike,
    q_ref: ArrayLike,
    qdot: ArrayLike,
    qdot_ref: ArrayLike,
    alpha_hat: ArrayLike,
    alpha: ArrayLike,
    fault_time: float,
    exec_time_s: float | None,
) -> dict[str, Any]:
    """The JSON object of ``sim --json`` and ``metrics --json``."""
    tm = tracking_metrics(t, q, q_ref, qdot, qdot_ref, fault_time)
    em = estimation_metrics(t, alpha_hat, alpha, fault_time)
    return {"controller": controller, **tm._asdict(), "exec_time_s": exec_time_s, **em._asdict()}


def total_variation_rate(u: ArrayLike, duration: float) -> float:
    """Chattering figure: sum over steps and joints of |u_k+1 - u_k|, per second (N m / s)."""
    arr = np.asarray(u, dtype=float)
    if arr.ndim != 2 or arr.shape[0] < 2 or duration <= 0:
        return 0.0
    return float(np.abs(np.diff(arr, axis=0)).sum() / duration)
