"""URDF arms through pinocchio against independent truths, and the refusals of what cannot be driven.

Truths: the paper arm's closed form (AnalyticArm, itself the scalar ArmModel); for any arm, M
symmetric positive definite, Mdot - 2C skew-symmetric, 0.5 qdot' M qdot the kinetic energy, energy
conserved by an unforced arm, forward dynamics inverting M a + bias, and tau = Y(q, qdot, qddot) p
for the regressor. Mdot comes from central differences of M along qdot (the derivative of M(q(t))
at t = 0 for q(t) = q + t qdot): error O(eps^2) from truncation and O(1e-16 / eps) from rounding,
so with eps = 1e-6 the check holds to ~1e-9 of |M| |qdot|; a C that were not Christoffel-consistent
would miss it by O(1).
"""

from __future__ import annotations

import ast
import math
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio  # type: ignore[import-untyped, import-not-found, unused-ignore]
import pytest

from ftc_arm_ros.core.arm import ArmParams
from ftc_arm_ros.core.arms import AnalyticArm, rk4_step
from ftc_arm_ros.core.errors import ConfigError, RobotDescriptionError
from ftc_arm_ros.core.urdf import (
    TEXT_SOURCE,
    Robot,
    UrdfArm,
    dynamic_parameters,
    joint_torque_regressor,
    load_robot,
    scaled,
)

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
ROBOTS = REPO / "config" / "robots"
ARMS = ["three_dof", "panda_arm"]


@cache
def robot(name: str) -> Robot:
    return load_robot(ROBOTS / f"{name}.urdf")


def states(r: Robot, size: int, seed: int, speed: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Positions inside the joint limits, velocities up to ``speed``."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(r.position_limits).T
    return rng.uniform(lo, hi, (size, r.n)), rng.uniform(-speed, speed, (size, r.n))


def urdf_text(joints: str, links: str = "", name: str = "test_arm") -> str:
    """A small URDF: base link, then the given joints and links (each child link needs an inertial)."""
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n  <link name="base"/>\n{links}\n{joints}\n</robot>\n'


def link(name: str, extra: str = "") -> str:
    return (f'  <link name="{name}">{extra}<inertial><origin xyz="0 0 0.1"/><mass value="1"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>')


def joint(name: str, kind: str, child: str = "l1", parent: str = "base", limit: bool = True) -> str:
    lim = '<limit lower="-1" upper="1" effort="10" velocity="2"/>' if limit else ""
    return (f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<axis xyz="0 0 1"/>{lim}</joint>')


# --- the paper's arm from its URDF is the closed form ------------------------------------------------

def test_paper_urdf_is_the_analytic_arm() -> None:
    n = 1000
    rng = np.random.default_rng(2026)
    q, v = rng.uniform(-math.pi, math.pi, (n, 2)), rng.uniform(-5.0, 5.0, (n, 2))
    tau = rng.uniform(-20.0, 20.0, (n, 2))
    paper = load_robot(ROBOTS / "paper_2dof.urdf")
    pin_arm, closed = UrdfArm([paper] * n), AnalyticArm([ArmParams(coriolis="consistent")] * n)
    assert pin_arm.joint_names == closed.joint_names == ("joint1", "joint2")
    m, bias = pin_arm.terms(q, v)
    # absolute 1e-12 in kg m^2 and N m, on values up to ~0.5 and ~20
    np.testing.assert_allclose(m, closed.mass_matrix(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(bias, closed.bias(q, v), rtol=0, atol=1e-12)
    np.testing.assert_allclose(pin_arm.gravity(q), closed.gravity(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(pin_arm.acceleration(q, v, tau), closed.acceleration(q, v, tau), rtol=0, atol=1e-10)
    q1, v1 = rk4_step(pin_arm, q, v, tau, 1e-3)
    q2, v2 = rk4_step(closed, q, v, tau, 1e-3)
    np.testing.assert_allclose(q1, q2, rtol=0, atol=1e-14)
    np.testing.assert_allclose(v1, v2, rtol=0, atol=1e-12)


def test_the_rods_own_axis_inertia_does_not_enter() -> None:
    # ixx is about each rod's own axis (x); the arm only turns about y, so any ixx gives the same floats
    text = (ROBOTS / "paper_2dof.urdf").read_text()
    assert text.count('ixx="0"') == 2
    thin, thick = load_robot(text), load_robot(text.replace('ixx="0"', 'ixx="0.05"'))
    assert thin.source == thick.source == TEXT_SOURCE
    q, v = states(thin, 200, seed=5, speed=5.0)
    a, b = UrdfArm([thin] * 200), UrdfArm([thick] * 200)
    assert np.array_equal(a.mass_matrix(q), b.mass_matrix(q))
    assert np.array_equal(a.bias(q, v), b.bias(q, v))


# --- any arm: independent truths -----------------------------------------------------------------------

@pytest.mark.parametrize("name", ARMS)
def test_mass_matrix_is_symmetric_positive_definite(name: str) -> None:
    r = robot(name)
    q, _ = states(r, 200, seed=1)
    m = UrdfArm([r] * 200).mass_matrix(q)
    assert np.array_equal(m, m.transpose(0, 2, 1))
    assert (np.linalg.eigvalsh(m) > 0).all()


@pytest.mark.parametrize("name", ARMS)
def test_mdot_minus_2c_is_skew_and_c_qdot_is_the_bias_less_gravity(name: str) -> None:
    r = robot(name)
    size, eps = 50, 1e-6
    q, v = states(r, size, seed=2)
    arm = UrdfArm([r] * size)
    m, bias = arm.terms(q, v)
    c_qdot = bias - arm.gravity(q)
    mdot = (arm.mass_matrix(q + eps * v) - arm.mass_matrix(q - eps * v)) / (2 * eps)
    data = r.model.createData()
    for i in range(size):
        c = pinocchio.computeCoriolisMatrix(r.model, data, q[i], v[i])
        skew = mdot[i] - 2.0 * c
        scale = np.abs(m[i]).max() * np.abs(v[i]).max()
        assert np.abs(skew + skew.T).max() <= 1e-8 * scale, f"state {i}"
        np.testing.assert_allclose(c @ v[i], c_qdot[i], rtol=0, atol=1e-12 * (1.0 + np.abs(bias[i]).max()))


@pytest.mark.parametrize("name", ARMS)
def test_forward_dynamics_inverts_m_a_plus_bias(name: str) -> None:
    r = robot(name)
    size = 100
    q, v = states(r, size, seed=3)
    a = np.random.default_rng(4).uniform(-10.0, 10.0, (size, r.n))
    arm = UrdfArm([r] * size)
    m, bias = arm.terms(q, v)
    tau = np.einsum("bij,bj->bi", m, a) + bias
    # M's condition number stays below ~1e3 here: 1e-11 of |a| is ~50 times the rounding bound
    np.testing.assert_allclose(arm.acceleration(q, v, tau), a, rtol=0, atol=1e-11 * np.abs(a).max())


def energies(r: Robot, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and potential energy by pinocchio, lane by lane."""
    data = r.model.createData()
    kinetic = np.array([pinocchio.computeKineticEnergy(r.model, data, qi, vi) for qi, vi in zip(q, v, strict=True)])
    potential = np.array([pinocchio.computePotentialEnergy(r.model, data, qi) for qi in q])
    return kinetic, potential


@pytest.mark.parametrize("name", ARMS)
def test_kinetic_energy_is_half_qdot_m_qdot(name: str) -> None:
    r = robot(name)
    q, v = states(r, 100, seed=6)
    m = UrdfArm([r] * 100).mass_matrix(q)
    np.testing.assert_allclose(0.5 * np.einsum("bi,bij,bj->b", v, m, v), energies(r, q, v)[0], rtol=1e-13)


@pytest.mark.parametrize("name", ARMS)
def test_an_unforced_arm_conserves_energy(name: str) -> None:
    """Tau = 0 for 1 s: RK4's energy error is truncation, shrinking as dt^4.

    The arms fall from random states and reach 10-50 rad/s; RK4's relative energy error after 1 s
    is ~ (w dt)^4 w / 120 at rate w, 2e-6 at w = 50 rad/s and dt = 1 ms (measured: 5e-8 for the
    3-DoF arm, 7e-7 for the Panda). So the drift must stay below 1e-5 (dt / 1 ms)^4 of the largest
    kinetic energy of the run, and doubling dt must multiply it by about 2^4 = 16 (8 to 24; measured
    15 and 14): a wrong bias or mass matrix would show as a drift that does not shrink with dt.
    """
    r = robot(name)
    size = 8
    q0, v0 = states(r, size, seed=7, speed=1.0)
    arm = UrdfArm([r] * size)
    drift: dict[float, float] = {}
    for dt in (1e-3, 2e-3):
        q, v, tau = q0, v0, np.zeros_like(q0)
        e0 = np.sum(energies(r, q0, v0), axis=0)
        worst, top = np.zeros(size), np.zeros(size)
        for _ in range(round(1.0 / dt)):
            q, v = rk4_step(arm, q, v, tau, dt)
            kinetic, potential = energies(r, q, v)
            worst = np.maximum(worst, np.abs(kinetic + potential - e0))
            top = np.maximum(top, kinetic)
        assert (worst <= 1e-5 * (dt / 1e-3) ** 4 * top).all(), f"dt={dt}: drift {worst} J, largest kinetic {top} J"
        drift[dt] = float(worst.max())
    assert 8.0 <= drift[2e-3] / drift[1e-3] <= 24.0, drift


@pytest.mark.parametrize("name", ARMS)
def test_the_regressor_times_the_dynamic_parameters_is_rnea(name: str) -> None:
    r = robot(name)
    heavier = scaled(r, [1.0 + 0.25 * i for i in range(r.n)])
    q, v = states(r, 20, seed=8)
    a = np.random.default_rng(9).uniform(-5.0, 5.0, q.shape)
    p, p_heavier = dynamic_parameters(r), dynamic_parameters(heavier)
    assert p.shape == (10 * r.n,)
    for i in range(len(q)):
        y = joint_torque_regressor(r, q[i], v[i], a[i])
        assert y.shape == (r.n, 10 * r.n)
        for rob, params in ((r, p), (heavier, p_heavier)):
            tau = pinocchio.rnea(rob.model, rob.model.createData(), q[i], v[i], a[i])
            np.testing.assert_allclose(y @ params, tau, rtol=0, atol=1e-12 * (1.0 + np.abs(tau).max()))
        # the regressor does not depend on the masses
        assert np.array_equal(y, joint_torque_regressor(heavier, q[i], v[i], a[i]))


# --- scaled: the model error of a wrong-mass controller -------------------------------------------------

@pytest.mark.parametrize("name", ["paper_2dof", *ARMS])
def test_scaling_every_mass_by_k_scales_m_bias_and_g_by_k(name: str) -> None:
    r = load_robot(ROBOTS / f"{name}.urdf")
    k = 1.7
    heavier = scaled(r, [k] * r.n)
    assert heavier.mass_scale == (k,) * r.n and r.mass_scale == (1.0,) * r.n
    assert heavier != r and heavier.joint_names == r.joint_names
    q, v = states(r, 100, seed=10)
    base, arm = UrdfArm([r] * 100), UrdfArm([heavier] * 100)
    for got, want in ((arm.mass_matrix(q), base.mass_matrix(q)), (arm.bias(q, v), base.bias(q, v)),
                      (arm.gravity(q), base.gravity(q))):
        np.testing.assert_allclose(got, k * want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
    # the original is untouched, and a scale of ones changes nothing
    assert np.array_equal(UrdfArm([r] * 100).mass_matrix(q), base.mass_matrix(q))
    assert np.array_equal(UrdfArm([scaled(r, [1.0] * r.n)] * 100).bias(q, v), base.bias(q, v))
    assert scaled(heavier, [2.0] * r.n).mass_scale == (2.0 * k,) * r.n


def test_scaling_only_the_last_body_scales_only_what_it_carries() -> None:
    # the last joint's torque and M_nn come from the last body alone (the hand is merged into it)
    r = robot("panda_arm")
    k = 3.0
    heavier = scaled(r, [1.0] * (r.n - 1) + [k])
    q, _ = states(r, 50, seed=11)
    base, arm = UrdfArm([r] * 50), UrdfArm([heavier] * 50)
    np.testing.assert_allclose(arm.gravity(q)[:, -1], k * base.gravity(q)[:, -1], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(arm.mass_matrix(q)[:, -1, -1], k * base.mass_matrix(q)[:, -1, -1], rtol=1e-12)
    assert not np.allclose(arm.mass_matrix(q)[:, 0, 0], k * base.mass_matrix(q)[:, 0, 0])


# --- lanes of different robots ---------------------------------------------------------------------------

def test_each_lane_is_a_one_lane_arm_of_its_own_robot() -> None:
    r = robot("panda_arm")
    robots = [r, scaled(r, [1.3] * r.n), r, scaled(r, [0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8])]
    arm = UrdfArm(robots)
    q, v = states(r, len(robots), seed=12)
    tau = np.random.default_rng(13).uniform(-10.0, 10.0, q.shape)
    m, bias = arm.terms(q, v)
    outputs = (arm.mass_matrix(q), m, arm.bias(q, v), bias, arm.gravity(q), arm.acceleration(q, v, tau),
               *rk4_step(arm, q, v, tau, 1e-3))
    for i, rob in enumerate(robots):
        one = UrdfArm([rob])
        qi, vi, ti = q[i : i + 1], v[i : i + 1], tau[i : i + 1]
        m1, b1 = one.terms(qi, vi)
        alone = (one.mass_matrix(qi), m1, one.bias(qi, vi), b1, one.gravity(qi), one.acceleration(qi, vi, ti),
                 *rk4_step(one, qi, vi, ti, 1e-3))
        for got, want in zip(outputs, alone, strict=True):
            assert np.array_equal(got[i], want[0]), f"lane {i}"
    assert not np.array_equal(outputs[0][0], outputs[0][1])  # the scaled lane really differs


def test_a_robot_reads_the_same_from_its_file_as_from_its_text() -> None:
    path = ROBOTS / "three_dof.urdf"
    from_file, from_text, from_str = load_robot(path), load_robot(path.read_text()), load_robot(str(path))
    assert from_file.source == str(path) and from_text.source == TEXT_SOURCE
    assert from_file == from_str
    assert from_file.joint_names == from_text.joint_names == ("base_yaw", "shoulder_pitch", "elbow_pitch")
    assert from_file.effort_limits == (60.0, 60.0, 30.0) and from_file.velocity_limits == (2.0, 2.0, 2.5)
    assert from_file.position_limits == ((-2.9, 2.9), (-2.0, 2.0), (-2.5, 2.5))
    assert "model" not in repr(from_file) and hash(from_file) == hash(from_str)
    q, v = states(from_file, 10, seed=14)
    assert np.array_equal(UrdfArm([from_file] * 10).bias(q, v), UrdfArm([from_text] * 10).bias(q, v))


def test_the_panda_has_its_seven_arm_joints_and_its_masses() -> None:
    panda = robot("panda_arm")
    assert panda.name == "panda" and panda.n == 7 and panda.warnings == ()
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert panda.effort_limits == (87.0,) * 4 + (12.0,) * 3
    # the links' masses from the URDF, hand and fingers merged into the last body
    masses = [panda.model.inertias[i].mass for i in range(1, 8)]
    expected = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522 + 0.73 + 2 * 0.015]
    np.testing.assert_allclose(masses, expected, rtol=1e-15)
    assert (ROBOTS / "panda_arm.LICENSE").read_text().lstrip().startswith("Apache License")


# --- refusals: one line each, naming the file and the joint ---------------------------------------------

def refused(source: str | Path, *fragments: str) -> str:
    with pytest.raises(RobotDescriptionError) as info:
        load_robot(source)
    message = str(info.value)
    assert "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_a_missing_file_is_refused_by_name(tmp_path: Path) -> None:
    refused(tmp_path / "nope.urdf", f"{tmp_path / 'nope.urdf'}: no such file")


def test_malformed_xml_is_refused_with_its_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.urdf"
    path.write_text('<?xml version="1.0"?>\n<robot name="x">\n  <link name="a">\n</robot>\n')
    refused(path, str(path), "line 4", "not well-formed XML")
    refused("<robot><link></robot>", "robot_description: line 1", "not well-formed XML")
    refused("<sdf version='1.6'/>", "robot_description: the root element is <sdf>, not <robot>")


def test_a_floating_joint_is_refused_by_name(tmp_path: Path) -> None:
    path = tmp_path / "floating.urdf"
    path.write_text(urdf_text(joint("free_base", "floating", limit=False), link("l1")))
    refused(path, str(path), "joint 'free_base' is floating", "make it fixed")


def test_a_continuous_joint_is_refused_with_what_to_use_instead() -> None:
    refused(urdf_text(joint("wheel", "continuous", limit=False), link("l1")),
            "robot_description: joint 'wheel' is continuous", "nq=2 != nv=1", "make it revolute with <limit")


def test_a_planar_joint_or_an_unknown_type_or_no_limit_is_refused_by_name() -> None:
    refused(urdf_text(joint("slide", "planar", limit=False), link("l1")), "joint 'slide' is planar")
    refused(urdf_text(joint("ball", "spherical", limit=False), link("l1")), "joint 'ball' has type 'spherical'",
            "only revolute, prismatic")
    refused(urdf_text(joint("j1", "revolute", limit=False), link("l1")), "joint 'j1' (revolute) has no <limit>")
    refused(urdf_text(joint("j1", "revolute", child="ghost"), link("l1")),
            "joint 'j1' <child> names link 'ghost', which no <link> declares")


def test_only_fixed_joints_are_refused() -> None:
    refused(urdf_text(joint("weld", "fixed", limit=False), link("l1")), "robot_description: no actuated joint")
    refused(urdf_text(""), "no actuated joint")


def test_a_wrong_mass_scale_is_refused_with_the_joint_count() -> None:
    panda = robot("panda_arm")
    for bad in ([1.0] * 6, [1.0] * 8, "1111111"):
        with pytest.raises(ConfigError, match=r"^model_mass_scale: panda has n = 7 joints \(panda_joint1, .*\), "
                                              r"so it needs 7 factors, got "):
            scaled(panda, bad)  # type: ignore[arg-type]
    for value in (0.0, -1.0, math.nan, math.inf, True):
        with pytest.raises(ConfigError, match=r"^model_mass_scale\[2\] \(joint panda_joint3 of panda, n = 7\) = "):
            scaled(panda, [1.0, 1.0, value, 1.0, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="model_mass_scale"):  # a ConfigError is a ValueError
        scaled(panda, [])


def test_lanes_must_share_their_joints() -> None:
    with pytest.raises(ConfigError, match=r"^robots\[1\] \(three_dof, .*three_dof.urdf\) has joints \['base_yaw', "
                                          r".*robots\[0\] \(panda\) has \['panda_joint1'.*same joints"):
        UrdfArm([robot("panda_arm"), robot("three_dof")])
    with pytest.raises(ConfigError, match=r"^robots: .*at least one lane"):
        UrdfArm([])
    with pytest.raises(ValueError, match=r"^q must have shape \(2, 7\) \(lanes, joints\), got \(2, 3\)$"):
        UrdfArm([robot("panda_arm")] * 2).gravity(np.zeros((2, 3)))


def test_missing_meshes_are_warnings_and_the_robot_still_loads(tmp_path: Path) -> None:
    (tmp_path / "here.stl").write_bytes(b"solid x\nendsolid x\n")
    meshes = ('<visual><geometry><mesh filename="meshes/gone.dae"/></geometry></visual>'
              '<collision><geometry><mesh filename="package://some_pkg/meshes/l1.stl"/></geometry></collision>'
              '<visual><geometry><mesh filename="here.stl"/></geometry></visual>')
    path = tmp_path / "meshy.urdf"
    path.write_text(urdf_text(joint("j1", "revolute"), link("l1", meshes)))
    r = load_robot(path)
    assert r.joint_names == ("j1",)
    assert r.warnings == ("mesh meshes/gone.dae not found: dynamics do not need meshes; going on",
                          "mesh package://some_pkg/meshes/l1.stl not found: dynamics do not need meshes; going on")


# --- pinocchio stays optional for the core ----------------------------------------------------------------

def test_the_core_imports_pinocchio_only_inside_functions() -> None:
    core = REPO / "ftc_arm_ros" / "core"
    for path in core.glob("*.py"):
        tree = ast.parse(path.read_text())
        top = {alias.name.partition(".")[0] for node in tree.body if isinstance(node, ast.Import)
               for alias in node.names}
        top |= {(node.module or "").partition(".")[0] for node in tree.body if isinstance(node, ast.ImportFrom)}
        assert "pinocchio" not in top, f"{path.name} imports pinocchio at module level"


def test_a_missing_pinocchio_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pinocchio", None)  # what `import pinocchio` sees where it is absent
    how = r"pip install pin==4\.1\.0, or on ROS apt install ros-jazzy-pinocchio$"
    with pytest.raises(ModuleNotFoundError, match=how):
        load_robot(ROBOTS / "three_dof.urdf")
