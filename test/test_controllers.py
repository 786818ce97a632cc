"""Closed-loop behaviour of CTC and FTC against the properties the paper's analysis predicts."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ftc_arm_ros.core.arms import analytic_arm
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.core.gains import AdaptationGains, CtcGains
from ftc_arm_ros.core.simulation import make_controller, simulate
from ftc_arm_ros.core.single import SingleLaw

from .conftest import scenario_with

pytestmark = pytest.mark.unit

NO_DISTURBANCE = {"arm_plant__disturbance_amplitude": [0.0, 0.0]}


def law_with(name: str, gains: CtcGains, adaptation: AdaptationGains | None = None,
             torque_limit: tuple[float, float] = (0.0, 0.0)) -> SingleLaw:
    """The law ``name`` on the paper arm (Table 1) with these gains and command limit."""
    c = scenario_with().controller
    return SingleLaw(replace(c, gains=gains, adaptation=adaptation or c.adaptation, torque_limit=torque_limit), name)


def test_ctc_error_decays_without_fault_or_disturbance() -> None:
    # Start 0.2 rad off the reference; eq. (12) says s decays and then e with rate Lambda,
    # down to the floor the 1-ms zero-order hold leaves on a moving reference (~2e-5 rad).
    sc = scenario_with(
        fault_injector__fault_time=-1.0,
        arm_plant__initial_positions=[0.2, -0.2],
        trajectory_generator__duration=4.0,
        **NO_DISTURBANCE,
    )
    tr = simulate(sc, "ctc").trace
    err = np.max(np.abs(tr.q - tr.q_ref), axis=1)
    assert err[0] == pytest.approx(0.2)
    for t_check in (0.5, 1.0, 1.5):
        assert err[int(t_check / sc.plant.dt)] < 0.2 * math.exp(-0.8 * 5.0 * t_check)
    assert np.max(err[tr.t >= 3.0]) < 1e-4


def test_ctc_closed_loop_matches_equation_12() -> None:
    # With alpha = 1 and d = 0, M sdot = -Ks s: the s computed from the trace must obey it,
    # up to the O(dt) left by holding u over a step (dt = 0.1 ms here).
    sc = scenario_with(
        fault_injector__fault_time=-1.0, arm_plant__initial_velocities=[1.5, -1.0],
        arm_plant__dt=1e-4, trajectory_generator__duration=0.5, **NO_DISTURBANCE,
    )
    tr = simulate(sc, "ctc").trace
    lam = np.array(sc.controller.gains.lam)
    ks = np.array(sc.controller.gains.ks)
    s = (tr.qdot - tr.qdot_ref) + lam * (tr.q - tr.q_ref)
    dt = sc.plant.dt
    model = analytic_arm(sc.plant.arm)

    for k in (50, 200, 800):  # while s is large against the hold floor
        sdot = (s[k + 1] - s[k - 1]) / (2 * dt)
        residual = model.mass_matrix(tr.q[k:k + 1])[0] @ sdot + ks * s[k]
        assert np.max(np.abs(residual)) < 5e-3 * float(np.max(np.abs(ks * s[k])))


@pytest.mark.parametrize("alpha", [(0.5, 0.7), (0.3, 0.9), (0.8, 0.4)])
def test_alpha_hat_converges_to_a_constant_alpha(alpha: tuple[float, float]) -> None:
    sc = scenario_with(
        fault_injector__alpha_fault=list(alpha), fault_injector__fault_time=0.5,
        trajectory_generator__duration=6.0, **NO_DISTURBANCE,
    )
    tr = simulate(sc, "ftc").trace
    lo, hi = sc.controller.adaptation.bounds
    assert np.all(tr.alpha_hat >= lo) and np.all(tr.alpha_hat <= hi)
    np.testing.assert_allclose(tr.alpha_hat[-1], alpha, atol=2e-3)


def test_alpha_hat_never_leaves_tight_bounds() -> None:
    sc = scenario_with(ftc_controller__alpha_bounds=[0.6, 0.95], ftc_controller__alpha_initial=[0.95, 0.95])
    tr = simulate(sc, "ftc").trace
    assert tr.alpha_hat.min() >= 0.6 and tr.alpha_hat.max() <= 0.95
    assert tr.alpha_hat[:, 0].min() == 0.6  # the true 0.5 lies outside: the estimate rests on the bound


def test_large_adaptation_gain_stays_bounded() -> None:
    # Forward Euler with the lagged command diverges here from gamma = 200 (docs/design.md, "Integrating alpha_hat").
    sc = scenario_with()  # past the schema's bound of 100 (docs/gain_bounds.md): the core runs it as given
    c = sc.controller
    sc = replace(sc, controller=replace(c, adaptation=replace(c.adaptation, gamma=(400.0, 400.0))))
    tr = simulate(sc, "ftc").trace
    assert np.all(np.isfinite(tr.q))
    assert np.max(np.abs(tr.q - tr.q_ref)[tr.t >= 4.0]) < 0.01


def test_ftc_command_is_desired_torque_over_alpha_hat() -> None:
    gains = CtcGains((5.0, 5.0), (8.0, 8.0))
    ftc = law_with("ftc", gains, AdaptationGains((50.0, 50.0), (0.1, 1.0), (0.5, 0.8)))
    ctc = law_with("ctc", gains)
    x, ref = (0.1, 0.2, 0.3, 0.4), (0.1, 0.2, 0.3, 0.4, 1.0, -1.0)  # on the reference: s = 0
    u = ftc.command(0.0, x, ref)
    ftc.command(0.001, x, ref)
    tau = ctc.command(0.0, x, ref)
    assert ftc.alpha_hat == (0.5, 0.8)  # s = 0: nothing to adapt
    assert u == pytest.approx((tau[0] / 0.5, tau[1] / 0.8))
    ftc.reset()
    assert ftc.alpha_hat == (0.5, 0.8)


def test_unknown_controller_lists_the_valid_names(paper: object) -> None:
    from ftc_arm_ros.core.config import Scenario

    assert isinstance(paper, Scenario)
    with pytest.raises(ConfigError, match=r"unknown law 'pid'; installed: ftc, ctc"):
        make_controller(paper.controller, "pid")


def test_command_limit_clips_and_freezes_the_adaptation_while_clipping() -> None:
    limit = 16.0
    sc = scenario_with(arm_plant__torque_limit=[limit, limit], ftc_controller__torque_limit=[limit, limit])
    tr = simulate(sc, "ftc").trace
    assert np.abs(tr.u).max() <= limit + 1e-12
    lo, hi = sc.controller.adaptation.bounds
    assert tr.alpha_hat.min() >= lo and tr.alpha_hat.max() <= hi  # the projection still holds
    # without the anti-windup the estimate overshoots further down in the same transient
    free = simulate(scenario_with(arm_plant__torque_limit=[limit, limit]), "ftc").trace
    assert tr.alpha_hat[:, 0].min() > free.alpha_hat[:, 0].min()


def test_mrac_command_limit_clips_its_command() -> None:
    limit = 12.0
    sc = scenario_with(arm_plant__torque_limit=[limit, limit], ftc_controller__torque_limit=[limit, limit])
    tr = simulate(sc, "mrac_pid").trace
    assert np.abs(tr.u).max() <= limit + 1e-12
    assert (1.0 / tr.alpha_hat).max() <= sc.controller.mrac.theta_max + 1e-12


def test_a_command_beyond_the_limit_keeps_alpha_hat_and_is_clipped() -> None:
    law = law_with("ftc", CtcGains((5.0, 5.0), (8.0, 8.0)), AdaptationGains((50.0, 50.0)), (3.0, 100.0))
    ref = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    x = (0.0, 0.0, 0.0, 0.0)  # at rest on the reference: tau_des = G(0), joint 1 about 8 N m > 3
    law.command(0.0, x, ref)
    before = law.alpha_hat
    x = (-0.01, -0.01, 0.0, 0.0)  # lagging below the reference: both estimates would drop
    u = law.command(0.001, x, ref)
    assert u[0] == pytest.approx(3.0) and law.alpha_hat[0] == before[0]  # clipped, frozen
    assert law.alpha_hat[1] != before[1]  # joint 2 is within its limit and adapts


def _lyapunov(sc: object, gamma_sign: float) -> tuple[float, float]:
    """V = 1/2 s'Ms + sum (alpha_hat - alpha)^2 / (2 |gamma|) just after the fault and at the end, d = 0."""
    from ftc_arm_ros.core.config import Scenario
    from ftc_arm_ros.core.errors import SimulationError

    assert isinstance(sc, Scenario)
    c = sc.controller
    gamma = tuple(gamma_sign * g for g in c.adaptation.gamma)
    run = replace(sc, controller=replace(c, adaptation=replace(c.adaptation, gamma=gamma)))
    try:
        tr = simulate(run, "ftc").trace
    except SimulationError:
        return 1.0, math.inf  # the flipped sign may run away altogether: V grew without bound
    lam = np.array(c.gains.lam)
    s = (tr.qdot - tr.qdot_ref) + lam * (tr.q - tr.q_ref)
    m = analytic_arm([c.arm] * tr.t.size).mass_matrix(tr.q)  # one lane per sample
    v = 0.5 * np.einsum("ti,tij,tj->t", s, m, s) + np.sum((tr.alpha_hat - tr.alpha) ** 2
                                                          / (2.0 * np.abs(np.array(gamma))), axis=1)
    k = int(np.argmax(tr.t >= sc.fault.fault_time))
    return float(v[k]), float(v[-1])


def test_eq14s_sign_is_the_one_that_makes_the_lyapunov_function_fall() -> None:
    # docs/design.md ("The paper's eq. (16)"): M sdot + Ks s = -diag(alpha_hat - alpha) u + d, so with
    # d = 0 V falls under alpha_hat_dot = +Gamma (u o s); under the opposite sign it cannot
    sc = scenario_with(arm_plant__disturbance_amplitude=[0.0, 0.0])
    start, end = _lyapunov(sc, 1.0)
    assert end < 0.01 * start
    flipped_start, flipped_end = _lyapunov(sc, -1.0)
    assert flipped_end > 0.5 * flipped_start
