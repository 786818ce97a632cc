"""AnalyticArm over a batch against the scalar reference: lane i is reference_arm's floats for params[i] bit for bit.

The truth here is the scalar closed form in reference_arm.py (test_arm.py checks it against the
Christoffel symbols, energy and the paper's equations); the batch must give its floats exactly,
not merely close ones.
"""

from __future__ import annotations

import math
from contextlib import AbstractContextManager
from typing import cast

import numpy as np
import pytest

from ftc_arm_ros.core.arm import ArmModel, ArmParams
from ftc_arm_ros.core.arms import AnalyticArm, Arm, SteppingArm, analytic_arm, lanes, rk4_step
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.core.kernels import arm as arm_kernels

from . import reference_arm

pytestmark = pytest.mark.unit

B = 64


def random_params(rng: np.random.Generator, size: int) -> list[ArmParams]:
    """Each lane its own arm, the two Coriolis forms alternating."""
    return [ArmParams(m1=float(rng.uniform(0.3, 3.0)), m2=float(rng.uniform(0.2, 2.0)),
                      l1=float(rng.uniform(0.2, 1.0)), l2=float(rng.uniform(0.1, 0.8)),
                      g=float(rng.uniform(0.0, 12.0)), coriolis="paper" if i % 2 else "consistent")
            for i in range(size)]


def random_states(rng: np.random.Generator, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (rng.uniform(-math.pi, math.pi, (size, 2)), rng.uniform(-5.0, 5.0, (size, 2)),
            rng.uniform(-20.0, 20.0, (size, 2)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_lane_is_the_scalar_model_exactly(seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = random_params(rng, B)
    arm = AnalyticArm(params)
    q, v, tau = random_states(rng, B)
    m, bias = arm.terms(q, v)
    mass, bias_alone, gravity, acc = arm.mass_matrix(q), arm.bias(q, v), arm.gravity(q), arm.acceleration(q, v, tau)
    for i, p in enumerate(params):
        model = ArmModel(p)
        q1, q2, v1, v2 = float(q[i, 0]), float(q[i, 1]), float(v[i, 0]), float(v[i, 1])
        m11, m12, m22, cq1, cq2, g1, g2 = reference_arm.terms(model, q1, q2, v1, v2)
        # .tolist() gives Python floats: == is exact equality, lane by lane
        assert m[i].tolist() == [[m11, m12], [m12, m22]], f"lane {i}"
        assert mass[i].tolist() == [[m11, m12], [m12, m22]], f"lane {i}"
        assert bias[i].tolist() == [cq1 + g1, cq2 + g2], f"lane {i}"
        assert bias_alone[i].tolist() == [cq1 + g1, cq2 + g2], f"lane {i}"
        assert gravity[i].tolist() == [g1, g2], f"lane {i}"
        want = reference_arm.acceleration(model, q1, q2, v1, v2, float(tau[i, 0]), float(tau[i, 1]))
        assert acc[i].tolist() == list(want), f"lane {i}"


@pytest.mark.parametrize("dt", [1e-3, 0.005])
def test_rk4_step_repeats_the_scalar_steps_exactly(dt: float) -> None:
    rng = np.random.default_rng(11)
    params = random_params(rng, B)
    arm = AnalyticArm(params)
    q, v, tau = random_states(rng, B)
    tau *= 0.1  # 2 N m at most: no light lane is flung to a non-finite state (NaN != NaN)
    models = [ArmModel(p) for p in params]
    states = [(float(q[i, 0]), float(q[i, 1]), float(v[i, 0]), float(v[i, 1])) for i in range(B)]
    for _ in range(200):  # 200 steps: any difference in grouping would show and grow
        q, v = rk4_step(arm, q, v, tau, dt)
        states = [reference_arm.rk4_step(m, x, float(tau[i, 0]), float(tau[i, 1]), dt)
                  for i, (m, x) in enumerate(zip(models, states, strict=True))]
    assert np.isfinite(q).all() and np.isfinite(v).all()
    for i, x in enumerate(states):
        assert [*q[i].tolist(), *v[i].tolist()] == list(x), f"lane {i}"


def test_the_coriolis_form_is_per_lane() -> None:
    # "paper" prints h = m2 l1 l2 sin q2, twice the consistent form's: C qdot doubles, M and G do not move
    q, v = np.array([[0.3, 1.1], [0.3, 1.1]]), np.array([[0.7, -1.9], [0.7, -1.9]])
    arm = AnalyticArm([ArmParams(coriolis="consistent"), ArmParams(coriolis="paper")])
    m, bias = arm.terms(q, v)
    c = bias - arm.gravity(q)
    assert np.array_equal(m[0], m[1])
    np.testing.assert_allclose(c[1], 2.0 * c[0], rtol=1e-12)


def test_it_is_an_arm_of_two_joints_and_b_lanes() -> None:
    arm = AnalyticArm([ArmParams()] * 3)
    assert isinstance(arm, Arm)
    assert (arm.n, arm.size, arm.joint_names) == (2, 3, ("joint1", "joint2"))
    assert arm.mass_matrix(np.zeros((3, 2))).shape == (3, 2, 2)
    assert analytic_arm(ArmParams()).size == 1
    assert analytic_arm([ArmParams(), ArmParams(m1=2.0)]).params == (ArmParams(), ArmParams(m1=2.0))
    assert AnalyticArm([ArmParams()]) == AnalyticArm((ArmParams(),))  # equal by their parameters


def test_bad_shapes_and_lanes_are_refused_by_name() -> None:
    arm = AnalyticArm([ArmParams()] * 3)
    with pytest.raises(ValueError, match=r"^q must have shape \(3, 2\) \(lanes, joints\), got \(2, 2\)$"):
        arm.mass_matrix(np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"^tau must have shape \(3, 2\)"):
        rk4_step(arm, np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(2), 1e-3)
    with pytest.raises(ConfigError, match=r"^params: .*at least one lane"):
        AnalyticArm([])
    with pytest.raises(TypeError, match=r"^params\[1\] must be an ArmParams, got dict$"):
        AnalyticArm([ArmParams(), {"m1": 1.0}])  # type: ignore[list-item]


class OnlyAcceleration:
    """The analytic arm behind nothing but what the generic rk4_step reads: it is no SteppingArm."""

    def __init__(self, arm: AnalyticArm) -> None:
        self.arm = arm
        self.n, self.size = arm.n, arm.size

    def acceleration(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return self.arm.acceleration(q, qdot, tau)


def bits(x: np.ndarray) -> bytes:
    """The float64 bit patterns: equal bits, not merely == (which takes -0.0 for 0.0)."""
    return np.ascontiguousarray(x).tobytes()


@pytest.mark.parametrize("size", [1, 7, 300])
def test_the_fused_step_is_the_generic_stage_by_stage_step_exactly(size: int) -> None:
    rng = np.random.default_rng(size)
    arm = AnalyticArm(random_params(rng, size))
    generic = cast(Arm, OnlyAcceleration(arm))  # rk4_step reads n, size and acceleration alone
    assert isinstance(arm, SteppingArm) and not isinstance(generic, SteppingArm)
    q, v, tau = random_states(rng, size)
    tau *= 0.1
    x_fused = x_generic = np.hstack([q, v])
    for dt in (1e-3, 0.005):
        for _ in range(100):  # the engine's way: views of the (B, 2n) state, non-contiguous for B > 1
            qf, vf = rk4_step(arm, x_fused[:, :2], x_fused[:, 2:], tau, dt)
            assert bits(np.hstack(arm.rk4(x_fused[:, :2], x_fused[:, 2:], tau, dt))) == bits(np.hstack([qf, vf]))
            qg, vg = rk4_step(generic, x_generic[:, :2], x_generic[:, 2:], tau, dt)
            x_fused, x_generic = np.hstack([qf, vf]), np.hstack([qg, vg])
            assert bits(x_fused) == bits(x_generic)
    assert np.isfinite(x_fused).all()


def test_views_read_only_and_lists_give_the_contiguous_arrays_bits() -> None:
    rng = np.random.default_rng(5)
    arm = AnalyticArm(random_params(rng, B))
    q, v, tau = random_states(rng, B)
    wide = np.hstack([q, v, tau])  # (B, 6): its column pairs are strided views
    frozen = [a.copy() for a in (q, v, tau)]
    for a in frozen:
        a.flags.writeable = False
    fortran = [np.asfortranarray(a) for a in (q, v, tau)]
    for qx, vx, ux in ((wide[:, :2], wide[:, 2:4], wide[:, 4:]), frozen, fortran,
                       (q.tolist(), v.tolist(), tau.tolist())):
        assert bits(arm.mass_matrix(qx)) == bits(arm.mass_matrix(q))
        assert bits(arm.gravity(qx)) == bits(arm.gravity(q))
        assert all(bits(a) == bits(b) for a, b in zip(arm.terms(qx, vx), arm.terms(q, v), strict=True))
        assert bits(arm.inverse_dynamics(qx, vx, ux)) == bits(arm.inverse_dynamics(q, v, tau))
        assert bits(arm.acceleration(qx, vx, ux)) == bits(arm.acceleration(q, v, tau))
        assert bits(np.hstack(arm.rk4(qx, vx, ux, 1e-3))) == bits(np.hstack(arm.rk4(q, v, tau, 1e-3)))


def test_the_mass_matrix_is_exactly_symmetric() -> None:
    rng = np.random.default_rng(9)
    arm = AnalyticArm(random_params(rng, 1000))
    q, v, _ = random_states(rng, 1000)
    for m in (arm.mass_matrix(q), arm.terms(q, v)[0]):
        assert bits(m[:, 0, 1]) == bits(m[:, 1, 0])


def test_lanes_passes_a_float64_array_of_the_right_shape_through_uncopied() -> None:
    x = np.zeros((3, 4))
    view = x[:, :2]
    assert lanes(view, "q", 3, 2) is view
    converted = lanes(np.zeros((3, 2), dtype=np.float32), "q", 3, 2)
    assert converted.dtype == np.float64 and converted.shape == (3, 2)
    with pytest.raises(ValueError, match=r"^q must have shape \(3, 2\) \(lanes, joints\), got \(2, 3\)$"):
        lanes(np.zeros((2, 3)), "q", 3, 2)


def test_every_method_and_both_steps_refuse_a_bad_shape_by_name() -> None:
    arm = AnalyticArm([ArmParams()] * 3)
    ok, bad = np.zeros((3, 2)), np.zeros((3, 4))[:, :3]

    def refused(name: str) -> AbstractContextManager[pytest.ExceptionInfo[ValueError]]:
        return pytest.raises(ValueError, match=rf"^{name} must have shape \(3, 2\) \(lanes, joints\), got \(3, 3\)$")

    with refused("q"):
        arm.gravity(bad)
    with refused("qdot"):
        arm.terms(ok, bad)
    with refused("qdot"):
        arm.bias(ok, bad)
    with refused("qddot"):
        arm.inverse_dynamics(ok, ok, bad)
    with refused("tau"):
        arm.acceleration(ok, ok, bad)
    with refused("q"):
        arm.rk4(bad, ok, ok, 1e-3)
    for stepped in (arm, cast(Arm, OnlyAcceleration(arm))):
        with refused("qdot"):
            rk4_step(stepped, ok, bad, ok, 1e-3)


def test_a_kernel_called_directly_refuses_arrays_it_would_read_past() -> None:
    k = AnalyticArm([ArmParams()] * 3)._k
    ok = np.zeros((3, 2))
    for short in (np.zeros((2, 2)), np.zeros((3, 1))):
        with pytest.raises(ValueError, match=r"^an arm kernel's input must be \(B, 2\)"):
            arm_kernels.rk4(k, ok, ok, short, 1e-3)
    with pytest.raises(ValueError, match=r"^an arm kernel's constants must be \(B, 6\)$"):
        arm_kernels.gravity(k[:, :5], ok)
