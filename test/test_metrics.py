"""Each metric against a small example worked out by hand."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ftc_arm_ros.core.errors import MetricsError
from ftc_arm_ros.core.metrics import estimation_metrics, report, settling_times, tracking_metrics

pytestmark = pytest.mark.unit

# 0..5 s at 1 s steps; fault at 2 s; SS window = last 2 s -> t in {3, 4, 5}
T = np.arange(6.0)
Q_REF = np.zeros((6, 2))
Q = np.array([[9, 9], [9, 9], [0.3, -0.1], [-0.4, 0.1], [0.1, 0.0], [0.2, -0.2]])
V_REF = np.ones((6, 2))
V = V_REF + np.array([[5, 5], [5, 5], [1, 0], [0, 0], [0, 0], [0, 1]])


def test_tracking_metrics_by_hand() -> None:
    m = tracking_metrics(T, Q, Q_REF, V, V_REF, fault_time=2.0, ss_window=2.0)
    post = [0.3, -0.1, -0.4, 0.1, 0.1, 0.0, 0.2, -0.2]
    assert m.rmse_q == pytest.approx(math.sqrt(sum(x * x for x in post) / 8))
    assert m.rmse_qdot == pytest.approx(math.sqrt(2 / 8))
    assert m.peak_q == pytest.approx(0.4)
    assert m.ss_mae_q == pytest.approx((0.4 + 0.1 + 0.1 + 0.0 + 0.2 + 0.2) / 6)
    assert m.rmse_q_joint == pytest.approx([math.sqrt((0.09 + 0.16 + 0.01 + 0.04) / 4),
                                            math.sqrt((0.01 + 0.01 + 0.0 + 0.04) / 4)])
    assert m.peak_q_joint == pytest.approx([0.4, 0.2])
    assert m.ss_mae_q_joint == pytest.approx([0.7 / 3, 0.3 / 3])
    assert m.rmse_qdot_joint == pytest.approx([0.5, 0.5])


def test_no_fault_means_the_whole_run() -> None:
    m = tracking_metrics(T, Q, Q_REF, V, V_REF, fault_time=-1.0)
    assert m.peak_q == pytest.approx(9.0)


def test_settling_time_is_the_start_of_the_final_stay_in_the_band() -> None:
    t = np.arange(0.0, 1.01, 0.1)
    est = np.array([1.0, 1.0, 0.9, 0.55, 0.62, 0.45, 0.52, 0.5, 0.5, 0.5, 0.5])
    truth = np.where(t >= 0.2 - 1e-12, 0.5, 1.0)
    # errors from t = 0.2: 0.4, 0.05, 0.12 (out), 0.05, 0.02, ... -> inside for good from t = 0.5
    assert settling_times(t, est, truth, fault_time=0.2) == [pytest.approx(0.3)]


def test_settling_never_and_immediately() -> None:
    t = np.arange(5.0)
    truth = np.full(5, 0.5)
    assert settling_times(t, [0.5, 0.5, 0.5, 0.5, 0.9], truth, fault_time=1.0) == [None]
    assert settling_times(t, [1.0, 0.55, 0.5, 0.5, 0.5], truth, fault_time=1.0) == [pytest.approx(0.0)]
    assert settling_times(t, [0.5] * 5, truth, fault_time=-1.0) == [None]


def test_alpha_mae_and_relative_mae() -> None:
    t = np.arange(0.0, 10.5, 0.5)  # window 8..10 s holds t = 8, 8.5, 9, 9.5, 10
    truth = np.tile([0.5, 0.7], (t.size, 1))
    est = truth.copy()
    est[-5:, 0] += [0.01, -0.01, 0.02, 0.0, 0.01]
    est[-5:, 1] -= 0.035
    m = estimation_metrics(t, est, truth, fault_time=4.0)
    assert m.alpha_mae == pytest.approx([0.01, 0.035])
    assert m.alpha_rel_mae_pct == pytest.approx([2.0, 5.0])


def test_relative_mae_of_a_stuck_actuator_is_null() -> None:
    t = np.arange(0.0, 10.5, 0.5)
    truth = np.tile([0.5, 0.0], (t.size, 1))  # joint 2 stuck: alpha 0
    est = truth + np.array([0.01, 0.2])
    m = estimation_metrics(t, est, truth, fault_time=4.0)
    assert m.alpha_mae == pytest.approx([0.01, 0.2])
    assert m.alpha_rel_mae_pct[0] == pytest.approx(2.0) and m.alpha_rel_mae_pct[1] is None
    truth[-1, 0] = 0.0  # stuck at the very end of the window only: still no relative error
    assert estimation_metrics(t, est, truth, fault_time=4.0).alpha_rel_mae_pct == [None, None]
    rep = report("ftc", t, np.zeros((t.size, 2)), np.zeros((t.size, 2)), np.zeros((t.size, 2)),
                 np.zeros((t.size, 2)), est, np.tile([0.5, 0.0], (t.size, 1)), 4.0, None)
    assert rep["alpha_rel_mae_pct"][1] is None and json.loads(json.dumps(rep))["alpha_rel_mae_pct"][1] is None


def test_report_has_the_design_keys() -> None:
    rep = report("ftc", T, Q, Q_REF, V, V_REF, np.ones((6, 2)), np.ones((6, 2)), 2.0, 0.5)
    assert set(rep) == {
        "controller", "rmse_q", "rmse_qdot", "peak_q", "ss_mae_q", "exec_time_s", "alpha_settling_s",
        "alpha_mae", "alpha_rel_mae_pct", "rmse_q_joint", "rmse_qdot_joint", "peak_q_joint", "ss_mae_q_joint",
    }


def test_bad_arrays_are_named() -> None:
    with pytest.raises(MetricsError, match="array 1 has 5 samples, t has 6"):
        tracking_metrics(T, Q, Q_REF[:5], V, V_REF, 2.0)
    with pytest.raises(MetricsError, match="strictly increasing"):
        tracking_metrics(T[::-1], Q, Q_REF, V, V_REF, 2.0)
    with pytest.raises(MetricsError, match="post-fault window"):
        tracking_metrics(T, Q, Q_REF, V, V_REF, 7.0)
