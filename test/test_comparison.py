"""The comparison methods of Table 3 (core/laws.py): tracking, the fault, known-alpha timing."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from ftc_arm_ros.core.arm import ArmParams
from ftc_arm_ros.core.arms import analytic_arm, rk4_step
from ftc_arm_ros.core.config import Scenario
from ftc_arm_ros.core.faults import step_fault
from ftc_arm_ros.core.gains import FtsmcGains, MracGains, PidGains
from ftc_arm_ros.core.metrics import total_variation_rate
from ftc_arm_ros.core.simulation import result_report, simulate
from ftc_arm_ros.core.single import SingleLaw

from .conftest import scenario_with

pytestmark = pytest.mark.unit

METHODS = ("pid_fc", "mrac_pid", "ftsmc_fc")


def law_with(name: str, pid: PidGains | None = None, mrac: MracGains | None = None,
             ftsmc: FtsmcGains | None = None) -> SingleLaw:
    """The law ``name`` on the paper arm (Table 1), with the given gain records in place of the config's."""
    c = scenario_with().controller
    return SingleLaw(replace(c, pid=pid or c.pid, mrac=mrac or c.mrac, ftsmc=ftsmc or c.ftsmc), name)


def healthy() -> Scenario:
    return scenario_with(fault_injector__fault_time=-1.0, arm_plant__disturbance_amplitude=[0.0, 0.0])


@pytest.mark.parametrize("name", METHODS)
def test_each_method_tracks_the_reference_with_healthy_actuators(name: str) -> None:
    tr = simulate(healthy(), name).trace
    late = tr.t >= 5.0
    err = np.abs(tr.q - tr.q_ref)[late]
    assert err.max() < 5e-3, f"{name}: max |e| {err.max():.2e} rad over the last 5 s"
    assert np.all(np.isfinite(tr.u))


@pytest.mark.parametrize("name", METHODS)
def test_each_method_keeps_the_arm_bounded_through_the_fault(paper: Scenario, name: str) -> None:
    res = simulate(paper, name)
    tr = res.trace
    assert np.abs(tr.q).max() < 1.0  # the reference swings 0.5 rad
    rep = result_report(res, paper.fault.fault_time)
    baseline = result_report(simulate(paper, "ctc"), paper.fault.fault_time)
    assert rep["rmse_q"] < 0.1 * baseline["rmse_q"]  # every FTC method beats no FTC by 10x
    assert rep["peak_q"] < 0.02


@pytest.mark.parametrize("law_factory", [
    lambda: law_with("pid_fc", pid=PidGains((40.0, 40.0), (100.0, 100.0), (10.0, 8.0))),
    lambda: law_with("ftsmc_fc", ftsmc=FtsmcGains((5.0, 5.0), (5.0, 5.0), (5.0, 5.0), 0.5, 0.01)),
], ids=["pid_fc", "ftsmc_fc"])
def test_fault_compensation_uses_the_known_alpha_only_from_t_f_on(law_factory: Callable[[], SingleLaw]) -> None:
    compensated, plain = law_factory(), law_factory()
    alpha, t_f = (0.5, 0.7), 0.01
    compensated.know_fault(step_fault(alpha, t_f))
    plain.know_fault(None)
    for k in range(20):
        t = k * 1e-3
        x = (0.1 * math.sin(t), -0.05, 0.3, 0.1)
        ref = (0.0, 0.0, 0.5, 0.5, 0.0, 0.0)
        uc, up = compensated.command(t, x, ref), plain.command(t, x, ref)
        if k < 10:  # t < t_f: no compensation yet
            assert uc == up
            assert compensated.alpha_hat == (1.0, 1.0)
        else:  # from the first step with t >= t_f: divided by the known alpha
            assert uc == pytest.approx((up[0] / alpha[0], up[1] / alpha[1]), rel=1e-12)
            assert compensated.alpha_hat == alpha


def test_pid_is_the_textbook_law() -> None:
    law = law_with("pid_fc", pid=PidGains((40.0, 30.0), (100.0, 50.0), (10.0, 8.0)))
    x, ref = (0.1, -0.2, 0.3, 0.4), (0.0, 0.0, 0.5, 0.5, 0.0, 0.0)
    assert law.command(0.0, x, ref) == pytest.approx((-(40 * 0.1 + 10 * -0.2), -(30 * -0.2 + 8 * -0.1)))
    # one step later the integral holds e dt
    u = law.command(0.001, x, ref)
    assert u == pytest.approx((-(40 * 0.1 + 100 * 0.1 * 0.001 + 10 * -0.2), -(30 * -0.2 + 50 * -0.2 * 0.001 - 0.8)))


def test_mrac_gain_stays_in_its_projection_and_implies_an_effectiveness(paper: Scenario) -> None:
    tr = simulate(paper, "mrac_pid").trace
    theta = 1.0 / tr.alpha_hat
    assert theta.min() >= 1.0 - 1e-12 and theta.max() <= 10.0 + 1e-12
    after = tr.t >= paper.fault.fault_time + 1.0
    assert np.all(tr.alpha_hat[after] < 1.0)  # the fault raised the gain on both joints


def test_mrac_reference_model_is_the_reference_when_started_on_it() -> None:
    law = law_with("mrac_pid", pid=PidGains((40.0, 40.0), (0.0, 0.0), (10.0, 8.0)),
                   mrac=MracGains((5.0, 5.0), (0.0, 0.0), 10.0, 20.0))
    for k in range(200):  # the model is driven by q_d; started at q_d(0) it stays on it
        t = k * 1e-3
        ref = (0.5 * math.sin(t), 0.5 * math.sin(t), 0.5 * math.cos(t), 0.5 * math.cos(t),
               -0.5 * math.sin(t), -0.5 * math.sin(t))
        law.command(t, (ref[0], ref[1], ref[2], ref[3]), ref)
    q_model = law.law._qm  # type: ignore[attr-defined]
    assert q_model is not None
    assert q_model[0, 0] == pytest.approx(0.5 * math.sin(0.199), abs=1e-3)


def test_ftsmc_sliding_variable_reaches_the_boundary_layer_and_stays() -> None:
    # exact model, alpha = 1, d = 0: sigma_dot = -k1 sigma - k2 |sigma|^rho sat(sigma/phi)
    model = analytic_arm(ArmParams())
    g = FtsmcGains((5.0, 5.0), (2.0, 2.0), (5.0, 5.0), 0.5, 0.01)
    law = law_with("ftsmc_fc", ftsmc=g)
    x = (0.2, -0.1, 0.0, 0.0)  # off the reference q_d = 0
    ref = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    sigmas = []
    for k in range(3000):
        t = k * 1e-3
        u = law.command(t, x, ref)
        sigmas.append(abs(x[2] + 5.0 * x[0]) + abs(x[3] + 5.0 * x[1]))
        q, v = rk4_step(model, np.array([x[:2]]), np.array([x[2:]]), np.array([u]), 1e-3)
        x = (*q[0].tolist(), *v[0].tolist())
    s = np.array(sigmas)
    inside = np.flatnonzero(s < 2 * g.boundary)
    assert inside.size and s[: inside[0]].max() == s[0]  # decays from the start
    assert s[inside[0]:].max() < 2 * g.boundary  # and stays in the layer
    # the fast terminal law reaches faster than its linear part alone would: 2 |sigma|/k1 bound
    assert inside[0] * 1e-3 < math.log(s[0] / (2 * g.boundary)) / g.k1[0]


def test_total_variation_rate_is_the_sum_of_steps_per_second() -> None:
    u = [(0.0, 0.0), (1.0, -1.0), (0.0, 1.0)]
    assert total_variation_rate(u, 2.0) == pytest.approx((1 + 1 + 1 + 2) / 2.0)
    assert total_variation_rate([(1.0, 1.0)], 1.0) == 0.0
