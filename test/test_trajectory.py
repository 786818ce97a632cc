"""core/trajectory: the quintic interpolant the controller follows, against independent truths.

The truths: the end conditions each segment is defined by, polynomials the interpolant must
reproduce exactly (degree <= 5) or miss by the known Hermite remainder (degree 6), and the
analytic sinusoid of config/paper.yaml for the trajectory the generator publishes.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
import pytest

from ftc_arm_ros.core.config import load_scenario
from ftc_arm_ros.core.trajectory import QuinticTrajectory, Reference, SinusoidalTrajectory, sample_points

from .conftest import PAPER_YAML

pytestmark = pytest.mark.unit

Pair = tuple[float, float]
Truth = Callable[[float], tuple[float, float, float]]
"""A function's value, first and second derivative at t."""
RNG = np.random.default_rng(13)

# The README ("Reference in time") states the interpolation error against the analytic
# sinusoid; each figure is the max over both joints of |position|, |velocity|, |acceleration|
# error at every plant step of the paper run (the acceleration's dominates).
CONTROLLER_ERROR = 5.1e-11
"""Through the JointTrajectory message: the knot times whole nanoseconds, as the controller reads them."""
EXACT_TIMES_ERROR = 4.5e-12
"""The same points with the knot times as sample_points makes them (floats, not through a stamp)."""


def _pairs(rows: list[Reference], k: int) -> list[Pair]:
    return [(r[k], r[k + 1]) for r in rows]


def _from_samples(times: list[float], rows: list[Reference]) -> QuinticTrajectory:
    return QuinticTrajectory(times, _pairs(rows, 0), _pairs(rows, 2), _pairs(rows, 4))


def _polynomial(coeffs: list[float]) -> Truth:
    """p(t) = sum c_i t^i with its exact first and second derivatives."""
    p = np.polynomial.Polynomial(coeffs)
    dp, ddp = p.deriv(1), p.deriv(2)
    return lambda t: (float(p(t)), float(dp(t)), float(ddp(t)))


def _trajectory_of(joints: list[Truth], knots: list[float]) -> QuinticTrajectory:
    """The interpolant through ``joints`` sampled (value, first, second derivative) at ``knots``."""
    rows = [[f(t) for f in joints] for t in knots]
    return QuinticTrajectory(knots, [(a[0], b[0]) for a, b in rows], [(a[1], b[1]) for a, b in rows],
                             [(a[2], b[2]) for a, b in rows])


KNOTS = [0.0, 0.3, 0.75, 1.2, 2.0, 2.15, 3.0]  # uneven on purpose: h from 0.15 to 0.85 s


def test_each_segment_meets_the_given_position_velocity_and_acceleration_at_both_knots() -> None:
    n = len(KNOTS)
    pos = [(float(a), float(b)) for a, b in RNG.uniform(-1, 1, (n, 2))]
    vel = [(float(a), float(b)) for a, b in RNG.uniform(-3, 3, (n, 2))]
    acc = [(float(a), float(b)) for a, b in RNG.uniform(-10, 10, (n, 2))]
    whole = QuinticTrajectory(KNOTS, pos, vel, acc)
    for i in range(n - 1):
        # a segment depends only on its two knots: on its own, its right end is sampled at tau = h
        seg = QuinticTrajectory(KNOTS[i:i + 2], pos[i:i + 2], vel[i:i + 2], acc[i:i + 2])
        for end in (i, i + 1):
            want = (*pos[end], *vel[end], *acc[end])
            np.testing.assert_allclose(seg.sample(KNOTS[end]), want, rtol=0, atol=1e-12,
                                       err_msg=f"segment {i}, knot {end}")
        # and the whole trajectory is that segment between the knots
        for t in np.linspace(KNOTS[i], KNOTS[i + 1], 7)[1:-1]:
            np.testing.assert_allclose(whole.sample(float(t)), seg.sample(float(t)), rtol=0, atol=1e-13)
    np.testing.assert_allclose(whole.sample(KNOTS[0]), (*pos[0], *vel[0], *acc[0]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(whole.sample(KNOTS[-1]), (*pos[-1], *vel[-1], *acc[-1]), rtol=0, atol=1e-12)


def test_a_quintic_polynomial_is_reproduced_exactly_with_its_derivatives() -> None:
    joints = [_polynomial([0.3, -1.2, 0.8, 0.5, -0.4, 0.07]), _polynomial([-0.5, 0.25, -2.0, 1.1, 0.2, -0.05])]
    traj = _trajectory_of(joints, KNOTS)
    for t in np.linspace(KNOTS[0], KNOTS[-1], 601):
        got = traj.sample(float(t))
        (p1, v1, a1), (p2, v2, a2) = (f(float(t)) for f in joints)
        np.testing.assert_allclose(got, (p1, p2, v1, v2, a1, a2), rtol=0, atol=1e-12, err_msg=f"t = {t}")


def test_a_sextic_misses_by_exactly_the_hermite_remainder() -> None:
    """For p = t^6 the error on a segment [a, a + h] is tau^3 (tau - h)^3 (tau = t - a), the one monic
    sextic with triple roots at both knots: a check that the test above can tell degrees apart."""
    sextic = _polynomial([0.0] * 6 + [1.0])
    traj = _trajectory_of([sextic, sextic], KNOTS)
    for a, b in itertools.pairwise(KNOTS):
        h = b - a
        misses = []
        for t in np.linspace(a, b, 9)[1:-1]:
            tau = float(t) - a
            p, v, acc = sextic(float(t))
            err = tau**3 * (tau - h) ** 3
            derr = 3 * tau**2 * (tau - h) ** 3 + 3 * tau**3 * (tau - h) ** 2
            dderr = 6 * tau * (tau - h) ** 3 + 18 * tau**2 * (tau - h) ** 2 + 6 * tau**3 * (tau - h)
            got = traj.sample(float(t))
            np.testing.assert_allclose((got[0], got[2], got[4]), (p - err, v - derr, acc - dderr),
                                       rtol=0, atol=1e-9, err_msg=f"t = {t}")
            misses.append(abs(err))
        assert max(misses) > 100 * 1e-9  # a real miss on every segment, far above the tolerance


def test_a_single_point_is_held_and_the_span_is_the_points() -> None:
    one = QuinticTrajectory([2.0], [(0.1, 0.2)], [(0.3, 0.4)], [(0.5, 0.6)])
    assert one.sample(2.0) == (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
    assert (one.start, one.end) == (2.0, 2.0) and one.covers(2.0) and not one.covers(2.0 + 1e-9)
    traj = _trajectory_of([_polynomial([1.0]), _polynomial([2.0])], KNOTS)
    assert (traj.start, traj.end) == (KNOTS[0], KNOTS[-1])
    assert traj.covers(KNOTS[0]) and traj.covers(KNOTS[-1])
    assert not traj.covers(KNOTS[0] - 1e-9) and not traj.covers(KNOTS[-1] + 1e-9)


def test_sample_points_are_every_period_with_the_last_exactly_at_the_end() -> None:
    source = SinusoidalTrajectory((0.5, 0.2), (1.0, 3.0), (0.1, 0.0), (0.0, -0.3))
    times, refs = sample_points(source, 1.0, 1.95, 0.1)
    assert len(times) == 11 and times[-1] == 1.95
    np.testing.assert_allclose(np.diff(times[:-1]), 0.1, rtol=0, atol=1e-12)
    assert times[-1] - times[-2] == pytest.approx(0.05, abs=1e-12)
    assert refs == [source.sample(t) for t in times]
    assert sample_points(source, 0.0, 1.0, 0.25)[0] == [0.0, 0.25, 0.5, 0.75, 1.0]  # no near-duplicate end


def _max_error(traj: QuinticTrajectory, source: SinusoidalTrajectory, times: list[float]) -> float:
    got = np.array([traj.sample(t) for t in times])
    want = np.array([source.sample(t) for t in times])
    return float(np.abs(got - want).max())


def test_the_published_trajectory_as_the_controller_reads_it_meets_the_readmes_figure() -> None:
    # the generator's message and the controller's parser: no node is made
    from ftc_arm_ros.core.config import node_values
    from ftc_arm_ros.nodes.ftc_controller import parse_trajectory
    from ftc_arm_ros.nodes.trajectory_generator import trajectory_message

    from .conftest import paper_document, params

    sc = load_scenario(PAPER_YAML)
    values = node_values("trajectory_generator", params(paper_document(), "trajectory_generator"))
    traj = parse_trajectory(trajectory_message(values, 0.0), 0.0)
    assert isinstance(traj, QuinticTrajectory), traj
    assert (traj.start, traj.end) == (0.0, sc.duration) and len(traj.times) == 1001  # 10 ms points
    steps = [k * sc.plant.dt for k in range(sc.steps + 1)]  # every step the controller answers
    err = _max_error(traj, sc.trajectory, steps)
    assert CONTROLLER_ERROR / 2 < err < 2 * CONTROLLER_ERROR, f"max error {err:.3g}"


def test_the_generators_points_at_exact_times_meet_the_readmes_figure() -> None:
    sc = load_scenario(PAPER_YAML)
    times, refs = sample_points(sc.trajectory, 0.0, sc.duration, 0.01)  # point_period's default
    steps = [k * sc.plant.dt for k in range(sc.steps + 1)]
    err = _max_error(_from_samples(times, refs), sc.trajectory, steps)
    assert EXACT_TIMES_ERROR / 2 < err < 2 * EXACT_TIMES_ERROR, f"max error {err:.3g}"
