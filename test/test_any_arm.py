"""Any URDF arm through the whole core: the batch engine, the detector, ``ftc_arm sim --robot``.

Truths: the paper's arm written as a URDF (config/robots/paper_2dof.urdf) and run through
pinocchio gives the analytic arm's runs; pinocchio's RNEA is the torque the base-parameter
regressor must reproduce; a fault on one actuator of the Panda is found on that one alone; an
FTC keeps a faulted arm closer to its reference than the same law without the estimate.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ftc_arm_ros.core.batch import simulate_batch
from ftc_arm_ros.core.config import Scenario, load_scenario
from ftc_arm_ros.core.params import CONTROLLER_NAMES
from ftc_arm_ros.core.urdf import BaseRegressor, load_robot, scaled

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ROOT / "config" / "robots"
TRACKING = ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q")


def _short(scenario: Scenario, duration: float = 6.0) -> Scenario:
    return dataclasses.replace(scenario, duration=duration)


@pytest.fixture(scope="module")
def paper_pair() -> tuple[Scenario, Scenario]:
    analytic = _short(load_scenario(ROOT / "config" / "paper.yaml"))
    urdf = _short(load_scenario(ROOT / "config" / "paper.yaml", robot=ROBOTS / "paper_2dof.urdf"))
    return analytic, urdf


@pytest.mark.parametrize("law", CONTROLLER_NAMES)
def test_the_paper_arm_as_a_urdf_runs_as_the_analytic_arm(paper_pair: tuple[Scenario, Scenario], law: str) -> None:
    analytic, urdf = paper_pair
    assert urdf.plant.robot is not None and urdf.controller.robot is not None and urdf.joints == 2
    a, u = simulate_batch([analytic, urdf], law)
    assert a.report is not None and u.report is not None
    for key in TRACKING:
        assert u.report[key] == pytest.approx(a.report[key], rel=1e-9, abs=1e-15), key
    for key in ("rmse_q_joint", "alpha_mae"):
        np.testing.assert_allclose(u.report[key], a.report[key], rtol=1e-9, atol=1e-15)
    # the detector fits six base parameters instead of five: another fit, so other delays, the
    # same verdicts (each fault found within the detector's 0.3-s target, no false alarm)
    assert not u.report["false_alarm"] and not a.report["false_alarm"]
    for mine, theirs in zip(u.report["detection_delay_s"], a.report["detection_delay_s"], strict=True):
        assert mine is not None and theirs is not None and 0.0 < mine < 0.3 and 0.0 < theirs < 0.3


@pytest.mark.parametrize("name", ["paper_2dof", "three_dof", "panda_arm"])
def test_the_base_regressor_reproduces_rnea(name: str) -> None:
    import pinocchio as pin

    robot = load_robot(ROBOTS / f"{name}.urdf")
    heavy = scaled(robot, [1.0 + 0.1 * j for j in range(robot.n)])
    regress = BaseRegressor([robot, heavy])
    assert 0 < regress.parameters < 10 * robot.n
    rng = np.random.default_rng(3)
    q, v, a = (rng.uniform(-3.0, 3.0, (2, robot.n)) for _ in range(3))
    tau = np.einsum("bnp,bp->bn", regress(q, v, a), regress.theta_nom)
    for lane, r in enumerate((robot, heavy)):
        want = pin.rnea(r.model, r.model.createData(), q[lane], v[lane], a[lane])
        np.testing.assert_allclose(tau[lane], want, rtol=1e-10, atol=1e-10)


def _panda(alpha: list[float] | None, duration: float = 5.0) -> Scenario:
    s = _short(load_scenario(ROOT / "config" / "panda.yaml"), duration)
    if alpha is None:
        return dataclasses.replace(s, fault=dataclasses.replace(s.fault, fault_time_ns=-1))
    return dataclasses.replace(s, fault=dataclasses.replace(s.fault, alpha_fault=tuple(alpha)))


def test_a_fault_on_one_panda_actuator_is_found_on_that_one_alone() -> None:
    third = [1.0, 1.0, 0.5, 1.0, 1.0, 1.0, 1.0]
    faulted, healthy = simulate_batch([_panda(third), _panda(None)], "ctc")
    assert faulted.detected_at_s is not None and healthy.detected_at_s is not None
    assert [at is not None for at in faulted.detected_at_s] == [j == 2 for j in range(7)]
    onset, found = (faulted.fault_onset_s or [None] * 7)[2], faulted.detected_at_s[2]
    assert onset is not None and found is not None and 0.0 < found - onset < 0.3
    assert healthy.detected_at_s == [None] * 7


@pytest.mark.parametrize("config", ["three_dof", "panda"])
def test_the_ftc_estimate_keeps_a_faulted_arm_closer_to_its_reference(config: str) -> None:
    scenario = _short(load_scenario(ROOT / "config" / f"{config}.yaml"), 8.0)
    ftc, ctc, rls = (simulate_batch([scenario], law)[0] for law in ("ftc", "ctc", "ftc_rls"))
    for run in (ftc, ctc, rls):
        assert run.report is not None, run.reason
    assert ftc.report is not None and ctc.report is not None and rls.report is not None
    assert len(ftc.report["rmse_q_joint"]) == scenario.joints
    assert ftc.report["rmse_q"] < 0.1 * ctc.report["rmse_q"]
    assert rls.report["rmse_q"] < 0.1 * ctc.report["rmse_q"]
    # the faulted actuators' estimates end near the truth; the healthy ones near 1
    truth = scenario.fault.alpha_fault
    assert abs(ftc.report["alpha_mae"][1] - 0.0) < 0.05 * truth[1]


def _sim(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "ftc_arm_ros.cli", "sim", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300, check=False)


def test_sim_runs_any_urdf_with_a_configs_other_values(tmp_path: Path) -> None:
    out = _sim("--config", str(ROOT / "config" / "paper.yaml"), "--robot", str(ROBOTS / "paper_2dof.urdf"),
               "--controller", "ctc", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "rmse_q" in out.stdout and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("text", "words"), [
    (None, "no such file"),
    ("<robot name='x'><link name='a'/>", "not well-formed xml"),
    ("<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='floating'><parent link='a'/>"
     "<child link='b'/></joint></robot>", "floating"),
    ("<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='fixed'><parent link='a'/>"
     "<child link='b'/></joint></robot>", "no actuated joint"),
])
def test_a_urdf_that_cannot_run_is_refused_in_one_line(tmp_path: Path, text: str | None, words: str) -> None:
    urdf = tmp_path / "arm.urdf"
    if text is not None:
        urdf.write_text(text)
    work = tmp_path / "work"
    work.mkdir()
    out = _sim("--config", str(ROOT / "config" / "paper.yaml"), "--robot", str(urdf), cwd=work)
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "arm.urdf" in lines[0] and words in lines[0].lower(), lines
    assert list(work.iterdir()) == [] and out.stdout == ""


def test_a_config_sized_for_two_joints_names_the_arms_joint_count(tmp_path: Path) -> None:
    out = _sim("--config", str(ROOT / "config" / "paper.yaml"), "--robot", str(ROBOTS / "three_dof.urdf"),
               cwd=tmp_path)
    assert out.returncode == 2
    line = out.stderr.strip()
    assert "\n" not in line and "3" in line and "one per joint" in line


TRACE_FIELDS = ("t", "q", "qdot", "q_ref", "qdot_ref", "u", "tau", "alpha", "alpha_hat", "q_measured", "qdot_measured")


@pytest.mark.parametrize("profile", ["step", "stuck", "bias"])
@pytest.mark.parametrize("law", CONTROLLER_NAMES)
def test_the_engines_one_lane_trace_is_the_single_run_cores(law: str, profile: str) -> None:
    """simulate_one (the batch engine, B = 1) against simulate (the scalar core): the whole trace, or the same stop."""
    from ftc_arm_ros.core.batch import simulate_one
    from ftc_arm_ros.core.errors import SimulationError
    from ftc_arm_ros.core.simulation import simulate

    scenario = _short(load_scenario(ROOT / "config" / "faults" / f"{profile}.yaml"), 5.0)
    try:
        want = simulate(scenario, law)
    except SimulationError as exc:
        with pytest.raises(SimulationError) as stop:
            simulate_one(scenario, law)
        assert (str(stop.value), stop.value.at, stop.value.unsafe) == (str(exc), exc.at, exc.unsafe)
        return
    got = simulate_one(scenario, law)
    assert got.controller == want.controller == law
    for field in TRACE_FIELDS:  # bit for bit but ftsmc_fc's np.power against **, an ulp apart at some samples
        np.testing.assert_allclose(getattr(got.trace, field), getattr(want.trace, field), rtol=1e-12, atol=1e-15,
                                   err_msg=field)


def test_simulate_runs_a_urdf_arm_with_a_trace_per_joint() -> None:
    from ftc_arm_ros.core.simulation import detection_report, result_report, simulate

    scenario = _short(load_scenario(ROOT / "config" / "three_dof.yaml"), 5.0)
    result = simulate(scenario, "ftc")
    assert result.trace.q.shape == (scenario.steps + 1, 3) and result.trace.alpha_hat.shape[1] == 3
    report = {**result_report(result, scenario.fault.fault_time), **detection_report(result, scenario)}
    (batch,) = simulate_batch([scenario], "ftc")
    assert batch.report is not None
    for key in (*TRACKING, "false_alarm"):
        assert report[key] == pytest.approx(batch.report[key], rel=1e-9), key
    assert report["detection_delay_s"] == batch.report["detection_delay_s"]


def test_table3_per_joint_shows_each_joints_figures() -> None:
    from ftc_arm_ros.analysis.tables import table3_joints

    report = {"controller": "ftc", "rmse_q_joint": [1e-3, 2e-3, 3e-3], "peak_q_joint": [4e-3, 5e-3, 6e-3],
              "rmse_qdot_joint": [7e-3, 8e-3, 9e-3]}
    lines = (table3_joints([report]) or "").splitlines()
    assert lines[0].split()[-6:] == ["joint", "1", "joint", "2", "joint", "3"] and len(lines) == 4
    assert [float(v) for v in lines[1].split()[-3:]] == report["rmse_q_joint"]
    assert [float(v) for v in lines[2].split()[-3:]] == report["peak_q_joint"]
    assert table3_joints([{"controller": "ftc"}]) is None


def test_a_missing_mesh_is_noted_and_the_run_goes_on(tmp_path: Path) -> None:
    text = (ROBOTS / "three_dof.urdf").read_text()
    link = text.index("<link name=")
    close = text.index(">", link) + 1
    mesh = '<visual><geometry><mesh filename="meshes/not_here.stl"/></geometry></visual>'
    urdf = tmp_path / "meshed.urdf"
    urdf.write_text(text[:close] + mesh + text[close:])
    work = tmp_path / "work"
    work.mkdir()
    out = _sim("--config", str(ROOT / "config" / "three_dof.yaml"), "--robot", str(urdf), "--controller", "ctc",
               "--json", cwd=work)
    assert out.returncode == 0, out.stderr
    assert "not_here.stl" in out.stderr and "note" in out.stderr and "rmse_q" in out.stdout


def test_runs_whose_laws_use_different_kinds_of_arm_batch_apart(paper_pair: tuple[Scenario, Scenario]) -> None:
    """A URDF plant with the law's model analytic in one run and a URDF in another: each as when run alone."""
    _, urdf = paper_pair
    analytic_model = dataclasses.replace(urdf, controller=dataclasses.replace(urdf.controller, robot=None))
    together = simulate_batch([urdf, analytic_model], "ctc")
    alone = [simulate_batch([s], "ctc")[0] for s in (urdf, analytic_model)]
    for got, want in zip(together, alone, strict=True):
        assert got.report is not None and want.report is not None
        assert [got.report[k] for k in TRACKING] == [want.report[k] for k in TRACKING]
