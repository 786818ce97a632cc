"""The scalar reference arm against independent truths: symmetry, Christoffel symbols, energy, eq. (2)-(4).

reference_arm.py is the closed form the tests hold the compiled arm to (test_arms.py); here it is checked itself.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ftc_arm_ros.core.arm import ArmModel, ArmParams

from .reference_arm import coriolis_matrix, energy, forward_dynamics, gravity_vector, mass_matrix, rk4_step

pytestmark = pytest.mark.unit

TABLE1 = ArmModel(ArmParams())
GRID = [np.array(q) for q in itertools.product(np.linspace(-math.pi, math.pi, 9), repeat=2)]
RNG = np.random.default_rng(7)


@pytest.mark.parametrize("q", GRID, ids=lambda q: f"q={q[0]:.2f},{q[1]:.2f}")
def test_mass_matrix_symmetric_positive_definite(q: np.ndarray) -> None:
    m = mass_matrix(TABLE1, q)
    assert np.array_equal(m, m.T)
    assert np.all(np.linalg.eigvalsh(m) > 0)


def test_equal_links_reproduce_the_papers_equations() -> None:
    # Eq. (2) and (4) are printed for l1 = l2 = l; our general form must reduce to them.
    m1, m2, ln, g = 1.0, 0.8, 0.45, 9.81
    model = ArmModel(ArmParams(m1, m2, ln, ln, g))
    paper_c = ArmModel(ArmParams(m1, m2, ln, ln, g, coriolis="paper"))
    for q1, q2, v1, v2 in RNG.uniform(-3, 3, size=(20, 4)):
        c2, s2 = math.cos(q2), math.sin(q2)
        m_paper = np.array([
            [m1 * ln**2 / 3 + 4 / 3 * m2 * ln**2 + m2 * ln**2 * c2, m2 * ln**2 / 3 + m2 * ln**2 * c2 / 2],
            [m2 * ln**2 / 3 + m2 * ln**2 * c2 / 2, m2 * ln**2 / 3],
        ])
        g_paper = np.array([
            m1 * g * ln * math.cos(q1) / 2 + m2 * g * ln * math.cos(q1 + q2) / 2 + m2 * g * ln * math.cos(q1),
            m2 * g * ln * math.cos(q1 + q2) / 2,
        ])
        c_paper = np.array([[-m2 * s2 * ln**2 * v2, -m2 * s2 * ln**2 * (v1 + v2)], [m2 * s2 * ln**2 * v1, 0.0]])
        np.testing.assert_allclose(mass_matrix(model, [q1, q2]), m_paper, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(gravity_vector(model, [q1, q2]), g_paper, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(coriolis_matrix(paper_c, [q1, q2], [v1, v2]), c_paper, atol=1e-14)
        # the consistent form has half the paper's h
        np.testing.assert_allclose(coriolis_matrix(model, [q1, q2], [v1, v2]), c_paper / 2, atol=1e-14)


def _dmdq(model: ArmModel, q: np.ndarray, k: int, eps: float = 1e-6) -> np.ndarray:
    dq = np.zeros(2)
    dq[k] = eps
    result: np.ndarray = (mass_matrix(model, q + dq) - mass_matrix(model, q - dq)) / (2 * eps)
    return result


def test_coriolis_equals_christoffel_symbols_of_the_mass_matrix() -> None:
    for q, v in zip(RNG.uniform(-3, 3, (25, 2)), RNG.uniform(-4, 4, (25, 2)), strict=True):
        dm = [_dmdq(TABLE1, q, k) for k in range(2)]
        c = np.zeros((2, 2))
        for i, j, k in itertools.product(range(2), repeat=3):
            c[i, j] += 0.5 * (dm[k][i, j] + dm[j][i, k] - dm[i][j, k]) * v[k]
        np.testing.assert_allclose(coriolis_matrix(TABLE1, q, v), c, atol=1e-8)


def test_mdot_minus_2c_is_skew_symmetric() -> None:
    for q, v in zip(RNG.uniform(-3, 3, (25, 2)), RNG.uniform(-4, 4, (25, 2)), strict=True):
        eps = 1e-6
        mdot = (mass_matrix(TABLE1, q + eps * v) - mass_matrix(TABLE1, q - eps * v)) / (2 * eps)
        n = mdot - 2 * coriolis_matrix(TABLE1, q, v)
        np.testing.assert_allclose(n + n.T, 0.0, atol=1e-8)
        assert np.max(np.abs(n)) > 1e-3 or abs(math.sin(q[1])) < 1e-2  # not trivially zero


def test_papers_coriolis_breaks_skew_symmetry() -> None:
    paper = ArmModel(ArmParams(coriolis="paper"))
    q, v = np.array([0.3, 1.1]), np.array([1.5, -0.7])
    eps = 1e-6
    mdot = (mass_matrix(paper, q + eps * v) - mass_matrix(paper, q - eps * v)) / (2 * eps)
    n = mdot - 2 * coriolis_matrix(paper, q, v)
    assert np.max(np.abs(n + n.T)) > 1e-2


def test_gravity_is_the_gradient_of_potential_energy() -> None:
    for q in RNG.uniform(-3, 3, (25, 2)):
        eps = 1e-6
        def potential(a: float, b: float) -> float:
            return energy(TABLE1, a, b, 0.0, 0.0)

        grad = [
            (potential(q[0] + eps, q[1]) - potential(q[0] - eps, q[1])) / (2 * eps),
            (potential(q[0], q[1] + eps) - potential(q[0], q[1] - eps)) / (2 * eps),
        ]
        np.testing.assert_allclose(gravity_vector(TABLE1, q), grad, atol=1e-7)


def test_forward_dynamics_solves_equation_1() -> None:
    for q, v, tau in zip(*(RNG.uniform(-3, 3, (25, 2)) for _ in range(3)), strict=True):
        qdd = forward_dynamics(TABLE1, q, v, tau)
        lhs = mass_matrix(TABLE1, q) @ qdd + coriolis_matrix(TABLE1, q, v) @ v + gravity_vector(TABLE1, q)
        np.testing.assert_allclose(lhs, tau, atol=1e-12)


def _free_energy_drift(model: ArmModel, dt: float, seconds: float = 10.0) -> float:
    x = (0.4, -0.9, 2.0, -3.0)
    e0 = energy(model, *x)
    worst = 0.0
    for _ in range(round(seconds / dt)):
        x = rk4_step(model, x, 0.0, 0.0, dt)
        worst = max(worst, abs(energy(model, *x) - e0))
    return worst / abs(e0)


def test_torque_free_arm_keeps_its_energy_over_10_s() -> None:
    # RK4 at dt = 1 ms on a fast-swinging double pendulum: measured 1.6e-7 relative drift over
    # 10 s; the tolerance is 1e-6. Halving dt must shrink the drift about 2^4-fold, which shows
    # the drift is integration error and not a model that fails to conserve energy.
    coarse = _free_energy_drift(TABLE1, 1e-3)
    assert coarse < 1e-6
    assert coarse / _free_energy_drift(TABLE1, 5e-4) > 8


def test_papers_coriolis_does_not_conserve_energy() -> None:
    assert _free_energy_drift(ArmModel(ArmParams(coriolis="paper")), 1e-3, seconds=2.0) > 1e-3


def test_rk4_is_fourth_order() -> None:
    def end_state(dt: float) -> np.ndarray:
        x = (0.4, -0.9, 2.0, -3.0)
        for _ in range(round(0.5 / dt)):
            x = rk4_step(TABLE1, x, 0.7, -0.2, dt)
        return np.array(x)

    fine = end_state(1e-4)
    e1 = np.max(np.abs(end_state(4e-3) - fine))
    e2 = np.max(np.abs(end_state(2e-3) - fine))
    assert 12 < e1 / e2 < 20  # 2^4 = 16


def test_array_functions_name_a_bad_shape() -> None:
    with pytest.raises(ValueError, match=r"qdot must have shape \(2,\)"):
        coriolis_matrix(TABLE1, [0.0, 0.0], [1.0, 2.0, 3.0])


def test_fault_times_compare_in_whole_nanoseconds_and_refuse_what_they_cannot_hold() -> None:
    from ftc_arm_ros.core.errors import ConfigError
    from ftc_arm_ros.core.faults import step_fault
    from ftc_arm_ros.core.stamps import to_ns

    f = step_fault((0.5, 0.7), 4.0)
    assert f.alpha(to_ns(3.9999999994)) == (1.0, 1.0) and f.alpha(to_ns(3.9999999996)) == (0.5, 0.7)  # to the ns
    for huge in (math.inf, 1e308, -1e12):
        with pytest.raises(ConfigError, match="fault_time"):
            step_fault((0.5, 0.7), huge)


