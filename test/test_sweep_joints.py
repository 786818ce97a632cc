"""ftc_arm sweep on arms of n joints: a column per joint, summaries and figures per joint, a detector per actuator.

The 3-joint campaign runs config/three_dof.yaml (short: 0.5 s, the fault at 0.2 s) through the
batch engine; its rows are checked against the engine run on scenarios loaded from a text-edited
copy of the base file (not through the sweep's documents), its summary against numpy over the rows.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import struct
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftc_arm_ros.analysis.plots import joint_grid as panel_grid
from ftc_arm_ros.core.batch import BatchResult, simulate_batch
from ftc_arm_ros.core.config import Scenario, load_scenario
from ftc_arm_ros.sweep import (
    Campaign,
    CampaignError,
    SweepError,
    SweepResult,
    campaign_from_mapping,
    load_resolved,
    metric_columns,
    run_sweep,
)
from ftc_arm_ros.sweep.plots import joint_names
from ftc_arm_ros.sweep.results import header

from .conftest import PAPER_YAML

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
THREE_DOF = ROOT / "config" / "three_dof.yaml"
PANDA = ROOT / "config" / "panda.yaml"
ALPHAS = ([0.5, 0.7, 1.0], [0.3, 1.0, 0.6])
"""The grid's two points: the fault depth per actuator of the 3-joint arm."""
CONTROLLERS = ("ftc", "ctc")
SHORT = {"trajectory_generator.duration": [0.5], "fault_injector.fault_time": [0.2]}

_spec = importlib.util.spec_from_file_location("ftc_arm_tools_detection_table", ROOT / "tools" / "detection_table.py")
assert _spec is not None and _spec.loader is not None
detection_table = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = detection_table
_spec.loader.exec_module(detection_table)


def three_joint_campaign() -> Campaign:
    return campaign_from_mapping({"base": str(THREE_DOF), "controllers": list(CONTROLLERS),
                                  "grid": {**SHORT, "fault_injector.alpha_fault": list(ALPHAS)}})


@pytest.fixture(scope="module")
def swept(tmp_path_factory: pytest.TempPathFactory) -> tuple[Campaign, SweepResult]:
    """The 3-joint campaign, run once for the module (a batch per run: the engine sees one scenario at a time)."""
    campaign = three_joint_campaign()
    out = tmp_path_factory.mktemp("three") / "out"
    return campaign, run_sweep(campaign, out, batch_size=1, progress=None)


def read_rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def replace_once(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def independent_scenario(tmp_path: Path, alpha: Sequence[float], controller: str) -> Scenario:
    """The run's scenario from the base file's text, edited as the campaign varies it, read by load_scenario."""
    text = THREE_DOF.read_text()
    text = replace_once(text, "robot_description: robots/three_dof.urdf",
                        f"robot_description: {THREE_DOF.parent / 'robots' / 'three_dof.urdf'}")
    text = replace_once(text, "duration: 10.0", "duration: 0.5")
    text = replace_once(text, "fault_time: 4.0", "fault_time: 0.2")
    text = replace_once(text, "alpha_fault: [0.5, 0.7, 1.0]", f"alpha_fault: {list(alpha)}")
    text = replace_once(text, "controller: ftc", f"controller: {controller}")
    path = tmp_path / f"run_{controller}_{'_'.join(map(str, alpha))}.yaml"
    path.write_text(text)
    return load_scenario(path)


def cell_of(value: Any) -> float | None:
    return None if value is None else float(value)


def number(text: str) -> float | None:
    return float(text) if text else None


# --- results.csv ----------------------------------------------------------------------------------


def test_a_three_joint_campaign_has_a_column_per_joint(swept: tuple[Campaign, SweepResult]) -> None:
    campaign, result = swept
    assert campaign.joints == 3
    columns, rows = read_rows(result.out / "results.csv")
    for key in ("rmse_q_joint", "rmse_qdot_joint", "peak_q_joint", "ss_mae_q_joint", "alpha_settling_s", "alpha_mae",
                "alpha_rel_mae_pct", "detection_delay_s", "detected_at_s", "fault_onset_s"):
        assert [c for c in columns if c.startswith(f"{key}_")] == [f"{key}_1", f"{key}_2", f"{key}_3"], key
    assert columns == header(campaign)
    assert len(rows) == 4 and {r["run_id"] for r in rows} == {"r000000-ftc", "r000000-ctc", "r000001-ftc",
                                                                "r000001-ctc"}
    assert all(r["diverged"] == "false" and r["reason"] == "" for r in rows)


def test_the_rows_equal_the_batch_engine_on_the_same_scenario(swept: tuple[Campaign, SweepResult],
                                                              tmp_path: Path) -> None:
    _, result = swept
    _, rows = read_rows(result.out / "results.csv")
    for row in rows:
        point = int(row["run_id"][1:7])
        controller = row["controller"]
        assert [float(row[f"fault_injector.alpha_fault_{j}"]) for j in (1, 2, 3)] == ALPHAS[point]
        scenario = independent_scenario(tmp_path, ALPHAS[point], controller)
        assert scenario.joints == 3
        truth = simulate_batch([scenario], controller)[0]
        assert truth.report is not None and not truth.diverged
        compared = 0
        for key, value in truth.report.items():
            if key in ("controller", "exec_time_s"):  # a column of its own; a wall time
                continue
            if isinstance(value, bool):
                assert row[key] == ("true" if value else "false"), (row["run_id"], key)
            elif isinstance(value, list):
                assert len(value) == 3, key
                assert [number(row[f"{key}_{j}"]) for j in (1, 2, 3)] == [cell_of(v) for v in value], (row["run_id"],
                                                                                                    key)
            else:
                assert number(row[key]) == cell_of(value), (row["run_id"], key)
            compared += 1
        assert compared >= 13  # 4 scalars, 4 per-joint tracking lists, 3 estimation lists, 2 detection keys
        # the detector's times per actuator (a URDF arm's detector fits its base parameters)
        assert truth.detected_at_s is not None and truth.fault_onset_s is not None
        assert [number(row[f"detected_at_s_{j}"]) for j in (1, 2, 3)] == truth.detected_at_s
        assert [number(row[f"fault_onset_s_{j}"]) for j in (1, 2, 3)] == truth.fault_onset_s
        assert [number(row[f"fault_onset_s_{j}"]) is not None for j in (1, 2, 3)] == [a != 1.0 for a in ALPHAS[point]]


def test_a_report_with_another_joint_count_is_refused_not_cut(tmp_path: Path) -> None:
    def two_joint_engine(scenarios: Sequence[Scenario], controller: str) -> list[BatchResult]:
        report = {"rmse_q": 0.1, "rmse_q_joint": [0.1, 0.2]}
        return [BatchResult(controller, dict(report), False, None) for _ in scenarios]

    with pytest.raises(SweepError, match=r"^the engine's rmse_q_joint has 2 values; the campaign's arm has 3 joints"):
        run_sweep(three_joint_campaign(), tmp_path / "out", engine=two_joint_engine, progress=None, plots=False)


def test_a_two_joint_campaign_keeps_its_columns(tmp_path: Path) -> None:
    base = tmp_path / "base.yaml"
    base.write_text(PAPER_YAML.read_text().replace("duration: 10.0", "duration: 0.5")
                    .replace("fault_time: 4.0", "fault_time: 0.2"))
    campaign = campaign_from_mapping({"base": str(base), "controllers": ["ftc", "ctc"],
                                      "grid": {"fault_injector.fault_time": [0.2, 0.3],
                                               "fault_injector.alpha_fault": [[0.5, 0.7], [0.3, 0.3]]}})
    assert campaign.joints == 2
    expected = [
        "run_id", "controller", "fault_injector.fault_time", "fault_injector.alpha_fault_1",
        "fault_injector.alpha_fault_2",
        "rmse_q", "rmse_qdot", "peak_q", "ss_mae_q",
        "rmse_q_joint_1", "rmse_q_joint_2", "rmse_qdot_joint_1", "rmse_qdot_joint_2",
        "peak_q_joint_1", "peak_q_joint_2", "ss_mae_q_joint_1", "ss_mae_q_joint_2",
        "exec_time_s",
        "alpha_settling_s_1", "alpha_settling_s_2", "alpha_mae_1", "alpha_mae_2",
        "alpha_rel_mae_pct_1", "alpha_rel_mae_pct_2",
        "detection_delay_s_1", "detection_delay_s_2", "false_alarm",
        "detected_at_s_1", "detected_at_s_2", "fault_onset_s_1", "fault_onset_s_2",
        "diverged", "stopped_at_s", "reason",
    ]
    assert header(campaign) == expected
    assert metric_columns() == metric_columns(2) == expected[5:27]
    result = run_sweep(campaign, tmp_path / "out", progress=None, plots=False)
    columns, rows = read_rows(tmp_path / "out" / "results.csv")
    assert columns == expected and len(rows) == 8
    completed = [r for r in rows if r["controller"] == "ftc" and r["diverged"] == "false" and not r["reason"]]
    assert completed and all(r["false_alarm"] in ("true", "false") for r in completed)  # the paper arm's detector
    detection = result.summary["controllers"]["ftc"]["detection"]
    assert detection["runs"] == len(completed)
    assert len(detection["faulted"]) == len(detection["missed_rate_joint"]) == len(detection["detection_delay_s"]) == 2


# --- summary.json ------------------------------------------------------------------------------------


def test_the_summary_has_three_entries_per_joint(swept: tuple[Campaign, SweepResult]) -> None:
    _, result = swept
    summary = json.loads((result.out / "summary.json").read_text())
    assert summary == json.loads(json.dumps(result.summary)) and summary["complete"] and summary["done"] == 4
    _, rows = read_rows(result.out / "results.csv")
    for controller in CONTROLLERS:
        stats = summary["controllers"][controller]
        assert (stats["runs"], stats["completed"], stats["diverged"], stats["failure_rate"]) == (2, 2, 0, 0.0)
        metrics = stats["metrics"]
        for key in ("rmse_q_joint", "alpha_mae", "detection_delay_s"):
            assert [c for c in metrics if c.startswith(f"{key}_")] == [f"{key}_1", f"{key}_2", f"{key}_3"]
        mine = [r for r in rows if r["controller"] == controller]
        for column in ("rmse_q", "rmse_q_joint_3", "peak_q_joint_2", "alpha_mae_3"):
            values = np.array([float(r[column]) for r in mine])
            assert metrics[column] == {"median": float(np.median(values)), "p95": float(np.percentile(values, 95)),
                                       "worst": float(np.max(values)), "n": 2, "missing": 0}, column
        # each run's detector judged it: the faulted actuators per joint are those the grid faults
        detection = stats["detection"]
        assert detection["runs"] == 2
        assert detection["faulted"] == [sum(a[j] != 1.0 for a in ALPHAS) for j in range(3)]
        assert len(detection["missed_rate_joint"]) == len(detection["detection_delay_s"]) == 3
        assert "false_alarm" not in metrics


# --- figures -----------------------------------------------------------------------------------------


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    return int(width), int(height)


def test_the_figures_have_a_panel_per_joint(swept: tuple[Campaign, SweepResult]) -> None:
    campaign, result = swept
    names = {p.name for p in result.figures}
    assert names == {"distribution_rmse_q.png", "distribution_peak_q.png", "distribution_alpha_settling_s.png",
                     "distribution_detection_delay_s.png"}
    assert all(p.is_file() and p.stat().st_size > 1000 for p in result.figures)
    one = png_size(result.out / "distribution_rmse_q.png")
    per_joint = png_size(result.out / "distribution_alpha_settling_s.png")
    assert per_joint == (3 * one[0], one[1])  # three panels in a row, each as wide as the scalar's one
    assert joint_names(campaign) == ("base_yaw", "shoulder_pitch", "elbow_pitch")  # config/robots/three_dof.urdf


def test_a_seven_joint_arm_gets_a_grid_of_panels(tmp_path: Path) -> None:
    campaign = campaign_from_mapping({"base": str(PANDA), "controllers": ["ftc"], "grid": SHORT})
    assert campaign.joints == 7
    result = run_sweep(campaign, tmp_path / "out", progress=None)
    columns, rows = read_rows(tmp_path / "out" / "results.csv")
    assert [c for c in columns if c.startswith("alpha_mae_")] == [f"alpha_mae_{j}" for j in range(1, 8)]
    assert len(rows) == 1 and all(rows[0][f"alpha_mae_{j}"] for j in range(1, 8))
    assert len(result.summary["controllers"]["ftc"]["detection"]["missed_rate_joint"]) == 7
    one = png_size(tmp_path / "out" / "distribution_rmse_q.png")
    per_joint = png_size(tmp_path / "out" / "distribution_alpha_settling_s.png")
    assert per_joint == (3 * one[0], 3 * one[1])  # 7 panels: 3 rows of 3 (two left empty)
    assert joint_names(campaign) == tuple(f"panda_joint{j}" for j in range(1, 8))


def test_the_panel_grid() -> None:
    assert [panel_grid(n) for n in (1, 2, 3, 4, 6, 7)] == [(1, 1), (1, 2), (1, 3), (2, 3), (2, 3), (3, 3)]
    assert all(r * c >= n > (r - 1) * c for n in range(1, 20) for r, c in [panel_grid(n)])
    assert all(math.ceil(n / 3) == panel_grid(n)[0] for n in range(3, 20))


# --- campaign.json and resume ----------------------------------------------------------------------


def test_campaign_json_keeps_the_joint_count(swept: tuple[Campaign, SweepResult]) -> None:
    campaign, result = swept
    stored = json.loads((result.out / "campaign.json").read_text())
    assert stored["joints"] == 3
    back = load_resolved(result.out)
    assert (back.joints, back.fingerprint) == (3, campaign.fingerprint)
    assert header(back) == header(campaign)
    older = {k: v for k, v in stored.items() if k != "joints"}  # written before the count was kept: the paper arm
    assert Campaign.from_resolved(older).joints == 2
    for bad in ("three", 0, True):
        with pytest.raises(CampaignError, match=r"^campaign.json: joints: .*expected the base arm's joint count"):
            Campaign.from_resolved({**stored, "joints": bad})


def test_a_rerun_of_a_three_joint_campaign_resumes(swept: tuple[Campaign, SweepResult]) -> None:
    _, result = swept
    before = (result.out / "results.csv").read_bytes()
    again = run_sweep(three_joint_campaign(), result.out, progress=None, plots=False)
    assert (again.ran, again.done) == (0, 4)
    assert (result.out / "results.csv").read_bytes() == before
    assert again.summary == result.summary


# --- tools/detection_table.py --------------------------------------------------------------------


def test_the_detection_table_of_a_three_joint_sweep_has_three_actuators(swept: tuple[Campaign, SweepResult]) -> None:
    _, result = swept
    lines = detection_table.table(result.out).splitlines()
    assert "missed (act. 1 / 2 / 3)" in lines[0] and "delay act. 3, ms" in lines[0]
    assert len(lines) == 2 + len(CONTROLLERS)


def test_the_detection_table_has_a_column_per_actuator(tmp_path: Path) -> None:
    columns = ["run_id", "controller", "false_alarm", *(f"{k}_{j}" for k in ("detection_delay_s", "detected_at_s",
                                                                              "fault_onset_s") for j in (1, 2, 3)),
               "diverged", "reason"]
    rows = [  # actuator 1 detected 50 ms after its onset, 2 missed, 3 healthy; one run without a detector
        ["r0-ftc", "ftc", "false", "0.05", "", "", "0.25", "", "", "0.2", "0.2", "", "false", ""],
        ["r1-ftc", "ftc", "", "", "", "", "", "", "", "", "", "", "false", ""],
    ]
    (tmp_path / "results.csv").write_text("\n".join(",".join(r) for r in [columns, *rows]) + "\n")
    lines = detection_table.table(tmp_path).splitlines()
    assert lines[0] == ("| profile | controller | runs | false alarms | missed (act. 1 / 2 / 3) "
                        "| delay act. 1, ms (median / p95 / worst) | delay act. 2, ms | delay act. 3, ms |")
    assert lines[1] == "|---|---|---|---|---|---|---|---|"
    assert lines[2:] == ["| step | `ftc` | 1 | 0 | 0 of 1 / 1 of 1 / - | 50 / 50 / 50 | - | - |"]


def test_a_urdf_campaign_runs_in_small_batches(tmp_path: Path) -> None:
    from ftc_arm_ros.sweep.runner import BATCH_SIZE, URDF_BATCH_SIZE, default_batch_size

    assert default_batch_size(three_joint_campaign()) == URDF_BATCH_SIZE < BATCH_SIZE
    paper = campaign_from_mapping({"base": str(PAPER_YAML), "controllers": ["ftc"]}, campaign_dir=tmp_path)
    assert default_batch_size(paper) == BATCH_SIZE


def test_a_grid_value_sized_for_another_arm_is_refused_naming_the_joint_count(tmp_path: Path) -> None:
    from ftc_arm_ros.sweep import CampaignError

    with pytest.raises(CampaignError) as info:
        campaign_from_mapping({"base": str(THREE_DOF), "controllers": ["ftc"],
                               "grid": {"ftc_controller.lambda": [[5.0, 5.0]]}}, campaign_dir=tmp_path)
    message = str(info.value)
    assert "\n" not in message and "ftc_controller.lambda" in message and "3" in message
    assert list(tmp_path.iterdir()) == []


def test_a_campaign_on_an_arm_with_a_missing_mesh_notes_it_once(tmp_path: Path) -> None:
    text = (THREE_DOF.parent / "robots" / "three_dof.urdf").read_text()
    close = text.index(">", text.index("<link name=")) + 1
    urdf = tmp_path / "meshed.urdf"
    urdf.write_text(text[:close] + '<visual><geometry><mesh filename="not_here.stl"/></geometry></visual>'
                    + text[close:])
    base = tmp_path / "base.yaml"
    base.write_text(replace_once(THREE_DOF.read_text(), "robot_description: robots/three_dof.urdf",
                                 f"robot_description: {urdf}"))
    campaign = campaign_from_mapping({"base": str(base), "controllers": ["ctc"], "grid": SHORT},
                                     campaign_dir=tmp_path)
    assert len(campaign.notes) == 1 and "not_here.stl" in campaign.notes[0]
