"""ftc_arm sweep: campaign expansion and refusals, results against the scalar core, summary, resume, emit-config."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import signal
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from ftc_arm_ros.cli import main
from ftc_arm_ros.core import rosyaml
from ftc_arm_ros.core.arm import ArmModel
from ftc_arm_ros.core.batch import BatchResult, simulate_batch
from ftc_arm_ros.core.config import Scenario, load_scenario, scenario_from_mapping
from ftc_arm_ros.core.detector import detection_metrics
from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.simulation import detect_trace, detection_report, result_report, simulate
from ftc_arm_ros.sweep import (
    CampaignError,
    ResumeError,
    SweepInterrupted,
    emit_config,
    load_campaign,
    metric_columns,
    run_sweep,
    scalar_engine,
)
from ftc_arm_ros.sweep import runner as sweep_runner
from ftc_arm_ros.sweep.campaign import build_scenario, grid_axes

from .conftest import PAPER_YAML, params

pytestmark = pytest.mark.unit

EXACT_EXCEPT = {"exec_time_s"}
"""The one column that is a measurement (wall time), not a result."""


def short_base(tmp_path: Path, duration: float = 0.5, fault_time: float = 0.2,
               learning_time: float | None = None) -> Path:
    """The paper scenario, short: a run costs milliseconds (``learning_time``: the detector's, else 1 s)."""
    text = PAPER_YAML.read_text().replace("duration: 10.0", f"duration: {duration!r}")
    text = text.replace("fault_time: 4.0", f"fault_time: {fault_time!r}")
    if learning_time is not None:
        text, found = re.subn(r"learning_time: [0-9.]+ ", f"learning_time: {learning_time!r} ", text)
        assert found == 1
    path = tmp_path / "base.yaml"
    path.write_text(text)
    return path


def write_campaign(tmp_path: Path, body: dict[str, Any], name: str = "campaign.yaml") -> Path:
    if "base" not in body:
        short_base(tmp_path, learning_time=0.1)  # the detector tests from 0.1 s, before the faults
        body = {"base": "base.yaml", **body}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(body, sort_keys=False))
    return path


SMALL: dict[str, Any] = {
    "controllers": ["ftc", "ctc"],
    "grid": {"fault_injector.fault_time": [0.2, 0.3], "fault_injector.alpha_fault": [[0.5, 0.7], [0.3, 0.3]]},
    "random": {"samples": 2, "seed": 1,
               "arm_plant.link_masses": {"uniform": [[0.8, 0.64], [1.2, 0.96]]},
               "arm_plant.noise_seed": {"integers": [0, 1000000]},
               "fault_injector.profile": {"choice": ["step", "ramp"]}},
}


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def comparable(rows: Sequence[dict[str, str]]) -> list[dict[str, str]]:
    return sorted(({k: v for k, v in r.items() if k not in EXACT_EXCEPT} for r in rows), key=lambda r: r["run_id"])


def never_called(scenarios: Sequence[Scenario], controller: str) -> list[BatchResult]:
    raise AssertionError("the engine ran, but the campaign should have been refused first")


# --- expansion ---------------------------------------------------------------------------------


def test_runs_are_grid_times_samples_times_controllers_with_stable_ids(tmp_path: Path) -> None:
    path = write_campaign(tmp_path, {**SMALL, "grid": {**SMALL["grid"], "trajectory_generator.duration": [0.5, 0.4,
                                                                                                             0.3]}})
    campaign = load_campaign(path)
    assert (campaign.grid_points, campaign.samples, len(campaign.controllers)) == (12, 2, 2)
    assert campaign.runs == 48
    runs = [campaign.run_id(p, c) for p, c in campaign.iter_runs()]
    assert runs[:3] == ["r000000-ftc", "r000000-ctc", "r000001-ftc"] and len(set(runs)) == 48
    # the grid's last parameter varies fastest, then the samples within a grid point
    v = [campaign.values(p) for p in range(campaign.points)]
    assert [x["trajectory_generator.duration"] for x in v[:6]] == [0.5, 0.5, 0.4, 0.4, 0.3, 0.3]
    assert v[0]["arm_plant.link_masses"] != v[1]["arm_plant.link_masses"]
    assert v[0]["arm_plant.link_masses"] == v[2]["arm_plant.link_masses"]  # sample 0 again
    for x in v:
        m1, m2 = x["arm_plant.link_masses"]
        assert 0.8 <= m1 < 1.2 and 0.64 <= m2 < 0.96
        assert isinstance(x["arm_plant.noise_seed"], int) and 0 <= x["arm_plant.noise_seed"] < 1000000
        assert x["fault_injector.profile"] in ("step", "ramp")
    again = load_campaign(path)  # the same file: the same runs, values and fingerprint
    assert again.fingerprint == campaign.fingerprint
    assert [again.values(p) for p in range(again.points)] == v
    # another seed: other draws and another fingerprint; the grid is untouched
    other = load_campaign(write_campaign(tmp_path, {**SMALL, "random": {**SMALL["random"], "seed": 2}}, "b.yaml"))
    assert other.fingerprint != campaign.fingerprint
    assert other.values(0)["arm_plant.link_masses"] != v[0]["arm_plant.link_masses"]
    # a parameter's draws are its own: removing another leaves them
    fewer = {k: w for k, w in SMALL["random"].items() if k != "arm_plant.noise_seed"}
    third = load_campaign(write_campaign(tmp_path, {**SMALL, "random": fewer}, "c.yaml"))
    assert third.values(1)["arm_plant.link_masses"] == load_campaign(
        write_campaign(tmp_path, SMALL, "d.yaml")).values(1)["arm_plant.link_masses"]


REFUSALS: list[tuple[str, dict[str, Any], list[str]]] = [
    ("unknown node", {"grid": {"fault_injectr.fault_time": [1.0]}},
     ["fault_injectr.fault_time: unknown node 'fault_injectr'", "fault_injector"]),
    ("unknown parameter", {"grid": {"fault_injector.fault_tim": [1.0]}},
     ["fault_injector has no parameter 'fault_tim'", "fault_time"]),
    ("schema refuses a value", {"grid": {"fault_injector.alpha_fault": [[0.5, 0.7], [1.5, 0.7]]}},
     ["fault_injector.alpha_fault: an element is out of range (got [1.5, 0.7])"]),
    ("an integer for a double", {"grid": {"fault_injector.fault_time": [2, 4.0]}},
     ["fault_injector.fault_time: 2 is read as an integer", "write 2.0"]),
    ("a single value for a list parameter", {"grid": {"fault_injector.alpha_fault": [0.5, 0.7]}},
     ["not a list", "[0.5] as one element"]),
    ("malformed distribution", {"random": {"samples": 2, "arm_plant.link_masses": {"normal": [1.0, 0.1]}}},
     ["random: arm_plant.link_masses: expected one of {uniform: [lo, hi]}"]),
    ("bounds of the wrong shape", {"random": {"samples": 2, "arm_plant.link_masses": {"uniform": [0.8, 1.2]}}},
     ["uniform: expected [low, high] as two lists of 2 numbers"]),
    ("bounds the schema refuses", {"random": {"samples": 2,
                                              "arm_plant.link_masses": {"uniform": [[0.0, 0.64], [1.2, 0.96]]}}},
     ["uniform: the low bound is refused: arm_plant.link_masses: an element is out of range"]),
    ("low above high", {"random": {"samples": 2, "fault_injector.fault_time": {"uniform": [3.0, 2.0]}}},
     ["each low bound must be below its high bound"]),
    ("integers for a double", {"random": {"samples": 2, "fault_injector.fault_time": {"integers": [1, 3]}}},
     ["integers draws integers", "use uniform"]),
    ("a choice the schema refuses", {"random": {"samples": 2, "fault_injector.profile": {"choice": ["step", "sag"]}}},
     ["fault_injector.profile: unknown value (got 'sag')"]),
    ("unknown controller", {"controllers": ["ftc", "lqr"]}, ["unknown law 'lqr'", "mrac_pid"]),
    ("the first run of a categorical value", {"random": {"samples": 6,
                                                          "fault_injector.profile": {"choice": ["step", "sequence"]}}},
     ["(the first with fault_injector.profile = \"sequence\") is refused", "fault_injector.events: 0 values"]),
    ("unknown key", {"gird": {}}, ["unknown key 'gird'"]),
]


@pytest.mark.parametrize(("case", "body", "words"), REFUSALS, ids=[r[0] for r in REFUSALS])
def test_a_bad_campaign_is_refused_before_any_run(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch, case: str, body: dict[str, Any],
                                                  words: list[str]) -> None:
    path = write_campaign(tmp_path, {"controllers": ["ftc"], **body})
    with pytest.raises(CampaignError) as err:
        run_sweep(load_campaign(path), tmp_path / "api", engine=never_called)
    assert isinstance(err.value, ValueError)
    for w in words:
        assert w in str(err.value), str(err.value)
    monkeypatch.setattr(sweep_runner, "simulate_batch", never_called)  # the CLI's default engine
    assert main(["sweep", str(path), "--out", str(tmp_path / "cli")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ftc_arm sweep: error: ") and words[0] in lines[0]
    assert not (tmp_path / "api").exists() and not (tmp_path / "cli").exists()


def test_more_runs_than_max_runs_are_refused_with_the_count(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_campaign(tmp_path, SMALL)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--max-runs", "15"]) == 2
    err = capsys.readouterr().err
    assert "16 runs (4 grid points x 2 samples x 2 controllers) are more than --max-runs 15" in err
    with pytest.raises(CampaignError, match="100,000"):
        load_campaign(write_campaign(tmp_path, {"grid": {"fault_injector.fault_time": [0.1 + i / 1e4 for i in
                                                                                          range(1001)]},
                                                "random": {"samples": 100, "fault_injector.alpha_fault":
                                                           {"uniform": [[0.2, 0.2], [0.9, 0.9]]}}}, "big.yaml"))


# --- results -------------------------------------------------------------------------------------


def independent_scenario(base: Path, row: dict[str, str]) -> Scenario:
    """The row's run built without the sweep: the base file, the row's values, scenario_from_mapping."""
    doc: dict[str, Any] = rosyaml.load(base).document()
    params(doc, "fault_injector")["fault_time"] = float(row["fault_injector.fault_time"])
    params(doc, "fault_injector")["alpha_fault"] = [float(row[f"fault_injector.alpha_fault_{j}"]) for j in (1, 2)]
    params(doc, "arm_plant")["link_masses"] = [float(row[f"arm_plant.link_masses_{j}"]) for j in (1, 2)]
    params(doc, "arm_plant")["noise_seed"] = int(row["arm_plant.noise_seed"])
    params(doc, "fault_injector")["profile"] = row["fault_injector.profile"]
    params(doc, "ftc_controller")["controller"] = row["controller"]
    return scenario_from_mapping(doc, row["run_id"], ros_typed=True)


DETECTION_COLUMNS = ["detected_at_s_1", "detected_at_s_2", "fault_onset_s_1", "fault_onset_s_2"]


def scalar_run(scenario: Scenario, controller: str) -> dict[str, Any]:
    """The scalar core's report of a run: ``result_report``, ``detection_report`` and the detector's times."""
    result = simulate(scenario, controller)
    tr = result.trace
    detected = detect_trace(tr, ArmModel(scenario.detector.arm), scenario.detector.params, scenario.plant.dt)
    onset = detection_metrics(detected, scenario.fault, [round(float(t) * 1e9) for t in tr.t]).onset_s
    return {**result_report(result, scenario.fault.fault_time), **detection_report(result, scenario),
            "detected_at_s": list(detected), "fault_onset_s": onset}


def expected_cells(report: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for column in [*metric_columns(), *DETECTION_COLUMNS]:
        key, _, joint = column.rpartition("_")
        if joint in ("1", "2") and isinstance(report.get(key), list):
            out[column] = report[key][int(joint) - 1]
        else:
            out[column] = report[column]
    return out


def cell_value(text: str) -> float | None:
    return float(text) if text else None


@pytest.mark.parametrize("engine", ["scalar", "batch"])
def test_rows_equal_the_scalar_core_on_the_same_configuration(tmp_path: Path, engine: str) -> None:
    path = write_campaign(tmp_path, SMALL)
    chosen = scalar_engine if engine == "scalar" else simulate_batch
    run_sweep(load_campaign(path), tmp_path / "out", engine=chosen, batch_size=3, progress=None, plots=False)
    rows = read_rows(tmp_path / "out" / "results.csv")
    assert len(rows) == 16 and len({r["run_id"] for r in rows}) == 16
    diverged = 0
    detections = {"delay": 0, "missed": 0, "false_alarm": 0}
    for row in rows:
        scenario = independent_scenario(tmp_path / "base.yaml", row)
        try:
            report = scalar_run(scenario, row["controller"])
        except SimulationError as exc:  # a diverged run: the same stop, and the same words as the scalar core's
            assert (row["diverged"], float(row["stopped_at_s"]), row["rmse_q"]) == ("true", exc.at, "")
            assert row["reason"] == str(exc) if engine == "scalar" else row["reason"].split(";")[0] == \
                str(exc).split(";")[0]
            assert [row[c] for c in ("detection_delay_s_1", "false_alarm", *DETECTION_COLUMNS)] == [""] * 6
            diverged += 1
            continue
        for column, want in expected_cells(report).items():
            if column in EXACT_EXCEPT:
                continue
            if column == "false_alarm":  # a boolean, as diverged is written
                assert row[column] == ("true" if want else "false"), row["run_id"]
                continue
            got = cell_value(row[column])
            if engine == "scalar" or want is None or got is None or column.startswith("detect") or \
                    column.startswith("fault_onset"):  # the reference engine, and detection times: bit for bit
                assert got == want, (row["run_id"], column)
            else:  # core/batch.py's guarantee: to a relative 1e-9
                assert got == pytest.approx(want, rel=1e-9, abs=1e-15), (row["run_id"], column)
        assert (row["diverged"], row["stopped_at_s"], row["reason"]) == ("false", "", "")
        detections["delay"] += sum(d is not None for d in report["detection_delay_s"])
        detections["missed"] += sum(o is not None and a is None
                                    for o, a in zip(report["fault_onset_s"], report["detected_at_s"], strict=True))
        detections["false_alarm"] += report["false_alarm"]
    assert 0 < diverged < len(rows)  # SMALL has one (ftc at alpha 0.3 from 0.2 s, heavy arm: a command > 1000 N m)
    assert detections["delay"] > 0, detections  # the detector found faults: the rows compare its times


def test_summary_statistics_are_numpys_over_the_csv_and_a_diverged_run_fails(tmp_path: Path) -> None:
    body = {"controllers": ["ftc", "ctc"],
            "grid": {"fault_injector.alpha_fault": [[0.5, 0.7], [0.6, 0.8], [0.7, 0.9]],
                     "arm_plant.max_command": [1000.0, 1.0]}}  # 1 N m: the first command is refused
    result = run_sweep(load_campaign(write_campaign(tmp_path, body)), tmp_path / "out", batch_size=4,
                       progress=None, plots=False)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary == json.loads(json.dumps(result.summary)) and summary["complete"] and summary["done"] == 12
    rows = read_rows(tmp_path / "out" / "results.csv")
    for controller in ("ftc", "ctc"):
        mine = [r for r in rows if r["controller"] == controller]
        stats = summary["controllers"][controller]
        diverged = [r for r in mine if r["diverged"] == "true"]
        assert len(diverged) == 3 and all("beyond max_command" in r["reason"] for r in diverged)
        assert all(r["stopped_at_s"] == "0.0" for r in diverged)
        assert stats["runs"] == 6 and stats["diverged"] == 3 and stats["failure_rate"] == 0.5
        for column in ("rmse_q", "peak_q", "rmse_q_joint_2", "alpha_mae_1", "exec_time_s"):
            values = np.array([float(r[column]) for r in mine if r[column]])
            assert values.size == 3
            got = stats["metrics"][column]
            assert got["median"] == float(np.median(values))
            assert got["p95"] == float(np.percentile(values, 95))
            assert got["worst"] == float(np.max(values))
            assert got["n"] == 3
    assert summary["controllers"]["ctc"]["metrics"]["alpha_settling_s_1"]["missing"] == 3  # ctc never settles
    for stats in summary["controllers"].values():  # a flag is a rate (below), not a statistic
        assert "false_alarm" not in stats["metrics"] and stats["detection"]["runs"] == 3


def test_summary_detection_rates_are_counted_from_the_rows(tmp_path: Path) -> None:
    """A fault too small to see is missed; the nominal model with a model error alarms early (onset at 0.2 s)."""
    body = {"controllers": ["ftc", "ctc"],
            "grid": {"fault_injector.alpha_fault": [[0.5, 0.7], [0.95, 1.0]],
                     "fault_detector.learning_time": [0.1, 0.0],
                     "fault_detector.link_masses": [[1.0, 0.8], [1.3, 0.6]]}}
    result = run_sweep(load_campaign(write_campaign(tmp_path, body)), tmp_path / "out", batch_size=5,
                       progress=None, plots=False)
    rows = read_rows(tmp_path / "out" / "results.csv")
    for controller, stats in result.summary["controllers"].items():
        mine = [r for r in rows if r["controller"] == controller and r["diverged"] == "false" and not r["reason"]]
        det = stats["detection"]
        alarms = [r["false_alarm"] == "true" for r in mine]
        assert {r["false_alarm"] for r in mine} == {"true", "false"}  # both outcomes, written as booleans
        assert (det["runs"], det["false_alarms"], det["false_alarm_rate"]) == (8, sum(alarms), sum(alarms) / 8)
        faulted = [[r for r in mine if r[f"fault_onset_s_{j}"]] for j in (1, 2)]
        missed = [[r for r in f if not r[f"detected_at_s_{j}"]] for j, f in zip((1, 2), faulted, strict=True)]
        assert det["faulted"] == [len(f) for f in faulted] == [8, 4]
        assert det["missed"] == [len(m) for m in missed] and det["missed"][0] > 0  # alpha 0.95: not seen
        assert det["missed_rate"] == sum(map(len, missed)) / sum(map(len, faulted))
        assert det["missed_rate_joint"] == [len(m) / len(f) for m, f in zip(missed, faulted, strict=True)]
        # an early detection (before the onset) is a false alarm with no delay, not a miss
        early = [r for r in mine if r["detected_at_s_2"] and r["fault_onset_s_2"]
                 and float(r["detected_at_s_2"]) < float(r["fault_onset_s_2"])]
        assert early and all(r["false_alarm"] == "true" and not r["detection_delay_s_2"] for r in early)
        for j in (1, 2):
            delays = np.array([float(r[f"detection_delay_s_{j}"]) for r in mine if r[f"detection_delay_s_{j}"]])
            got = det["detection_delay_s"][j - 1]
            assert got == stats["metrics"][f"detection_delay_s_{j}"]
            assert (got["median"], got["p95"], got["worst"], got["n"], got["missing"]) == (
                float(np.median(delays)), float(np.percentile(delays, 95)), float(np.max(delays)), delays.size,
                8 - delays.size)


def test_a_per_run_refusal_is_a_row_not_a_crash(tmp_path: Path) -> None:
    base = short_base(tmp_path)
    text = base.read_text()
    sequence = text.replace("profile: step", "profile: sequence\n    events: [0.25, 0.5, 0.6]")
    (tmp_path / "sequence.yaml").write_text(sequence)
    body = {"base": "sequence.yaml", "controllers": ["ftc"], "grid": {"fault_injector.fault_time": [0.2, 0.3]}}
    run_sweep(load_campaign(write_campaign(tmp_path, body)), tmp_path / "out", progress=None, plots=False)
    rows = {r["run_id"]: r for r in read_rows(tmp_path / "out" / "results.csv")}
    assert rows["r000000-ftc"]["reason"] == "" and rows["r000000-ftc"]["rmse_q"]
    late = rows["r000001-ftc"]  # the event at 0.25 s lies before the fault at 0.3 s
    assert late["diverged"] == "false" and late["rmse_q"] == ""
    assert late["reason"].startswith("refused: fault_injector.events: event 0 at t = 0.25 s is before fault_time")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())["controllers"]["ftc"]
    assert (summary["refused"], summary["diverged"], summary["failure_rate"]) == (1, 0, 0.0)
    # a fault after the end of a 0.5-s run leaves the metrics no window: refused per run too
    body = {"base": "base.yaml", "controllers": ["ftc"], "grid": {"fault_injector.fault_time": [0.2, 0.7]}}
    run_sweep(load_campaign(write_campaign(tmp_path, body, "late.yaml")), tmp_path / "late", progress=None,
              plots=False)
    rows = {r["run_id"]: r for r in read_rows(tmp_path / "late" / "results.csv")}
    assert rows["r000000-ftc"]["reason"] == ""
    assert rows["r000001-ftc"]["reason"] == ("refused: fault_injector.fault_time: 0.7 s is after the end of the "
                                             "run (0.5 s): the metrics have no post-fault window")
    # a detector that cannot run at the run's dt (ftc_arm sim refuses it): refused per run, not a crash
    body = {"base": "base.yaml", "controllers": ["ftc"], "grid": {"fault_detector.filter_bandwidth": [50.0, 4000.0]}}
    run_sweep(load_campaign(write_campaign(tmp_path, body, "nyquist.yaml")), tmp_path / "nyquist", progress=None,
              plots=False)
    rows = {r["run_id"]: r for r in read_rows(tmp_path / "nyquist" / "results.csv")}
    assert rows["r000000-ftc"]["reason"] == "" and rows["r000000-ftc"]["false_alarm"] == "false"
    refused = rows["r000001-ftc"]
    assert refused["reason"].startswith("refused: fault_detector.filter_bandwidth: 4000 rad/s is above the Nyquist")
    assert (refused["false_alarm"], refused["detection_delay_s_1"], refused["fault_onset_s_1"]) == ("", "", "")


def test_figures_for_a_two_parameter_grid(tmp_path: Path) -> None:
    body = {"controllers": ["ftc", "ctc"],
            "grid": {"fault_injector.fault_time": [0.1, 0.2], "fault_injector.alpha_fault": [[0.5, 0.7], [0.3, 0.3]]}}
    result = run_sweep(load_campaign(write_campaign(tmp_path, body)), tmp_path / "out", progress=None)
    names = {p.name for p in result.figures}
    assert {"heatmap_rmse_q_ftc.png", "heatmap_rmse_q_ctc.png", "heatmap_rmse_q.png", "distribution_rmse_q.png",
            "distribution_peak_q.png", "distribution_alpha_settling_s.png"} <= names
    assert all(p.stat().st_size > 1000 for p in result.figures)
    one = load_campaign(write_campaign(tmp_path, {"grid": {"fault_injector.fault_time": [0.1, 0.2]}}, "one.yaml"))
    assert len(grid_axes(one)) == 1  # one varied parameter: write_figures draws no heat map (its first test)


# --- resume ---------------------------------------------------------------------------------------


class OnSecondCall:
    """The default engine, but ``stop`` happens during its second call (Ctrl-C unless told otherwise)."""

    def __init__(self, stop: Callable[[], None] | None = None) -> None:
        self.calls = 0
        self.stop = stop or self.ctrl_c

    @staticmethod
    def ctrl_c() -> None:
        raise KeyboardInterrupt

    def __call__(self, scenarios: Sequence[Scenario], controller: str) -> list[BatchResult]:
        self.calls += 1
        if self.calls == 2:
            self.stop()
        return simulate_batch(scenarios, controller)


def test_an_interrupted_sweep_resumes_to_what_a_fresh_one_gives(tmp_path: Path) -> None:
    campaign = load_campaign(write_campaign(tmp_path, SMALL))
    out = tmp_path / "out"
    with pytest.raises(SweepInterrupted) as stop:
        run_sweep(campaign, out, engine=OnSecondCall(), batch_size=3, progress=None, plots=False)
    assert isinstance(stop.value, KeyboardInterrupt)
    assert (stop.value.done, stop.value.total) == (3, 16)
    first = read_rows(out / "results.csv")
    assert len(first) == 3 and not (out / "summary.json").exists()
    with (out / "results.csv").open("a") as f:  # a row cut by a kill mid-write: dropped on resume
        f.write("r000007-ctc,ctc,0.3,0.")
    again = run_sweep(load_campaign(write_campaign(tmp_path, SMALL)), out, batch_size=3, progress=None, plots=False)
    assert (again.done, again.ran) == (16, 13)
    resumed = read_rows(out / "results.csv")
    assert len({r["run_id"] for r in resumed}) == len(resumed) == 16
    assert resumed[:3] == first
    run_sweep(campaign, tmp_path / "fresh", batch_size=3, progress=None, plots=False)
    assert comparable(resumed) == comparable(read_rows(tmp_path / "fresh" / "results.csv"))
    assert json.loads((out / "summary.json").read_text())["complete"]


def test_another_campaign_on_the_same_folder_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    body = {"grid": {"fault_injector.fault_time": [0.1, 0.2]}}
    run_sweep(load_campaign(write_campaign(tmp_path, body)), out, progress=None, plots=False)
    before = (out / "results.csv").read_text()
    other = write_campaign(tmp_path, {"grid": {"fault_injector.fault_time": [0.1, 0.3]}}, "other.yaml")
    with pytest.raises(ResumeError, match="holds the results of another campaign"):
        run_sweep(load_campaign(other), out, engine=never_called, progress=None)
    assert main(["sweep", str(other), "--out", str(out)]) == 2
    assert "ftc_arm sweep: error: --out" in capsys.readouterr().err
    assert (out / "results.csv").read_text() == before


def test_ctrl_c_in_the_command_says_how_far_and_how_to_resume(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    path = write_campaign(tmp_path, {"controllers": ["ftc", "ctc"], "grid": {"fault_injector.fault_time": [0.1]}})
    monkeypatch.setattr(sweep_runner, "simulate_batch", OnSecondCall())
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 130
    err = capsys.readouterr().err
    assert "interrupted: 1 of 2 runs are done" in err and "run the same command again to resume" in err
    monkeypatch.setattr(sweep_runner, "simulate_batch", simulate_batch)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["done"] == 2 and "(1 now;" in out.err


class UnhandledSigtermError(Exception):
    """What SIGTERM raises here unless the sweep handles it (the default would end pytest itself)."""


def test_sigterm_in_the_command_says_how_far_and_how_to_resume_as_ctrl_c_does(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    def unhandled(signum: int, frame: object) -> None:
        raise UnhandledSigtermError(signum)

    path = write_campaign(tmp_path, {"controllers": ["ftc", "ctc"], "grid": {"fault_injector.fault_time": [0.1]}})
    monkeypatch.setattr(sweep_runner, "simulate_batch", OnSecondCall(lambda: os.kill(os.getpid(), signal.SIGTERM)))
    previous = signal.signal(signal.SIGTERM, unhandled)
    try:
        assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 128 + signal.SIGTERM
        assert signal.getsignal(signal.SIGTERM) is unhandled  # the sweep's own handler is gone again
    finally:
        signal.signal(signal.SIGTERM, previous)
    err = capsys.readouterr().err
    assert "interrupted: 1 of 2 runs are done" in err and "run the same command again to resume" in err
    assert len(read_rows(tmp_path / "out" / "results.csv")) == 1


def test_a_handled_sigterm_waits_until_the_batch_is_written() -> None:
    from ftc_arm_ros.sweep.results import _sigint_deferred

    seen: list[int] = []
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: seen.append(signum))
    try:
        with _sigint_deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            assert seen == []  # held: a raise here could leave half a batch in results.csv
        assert seen == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGTERM, previous)


# --- emit-config ----------------------------------------------------------------------------------


def test_emit_config_writes_the_runs_parameter_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    campaign = load_campaign(write_campaign(tmp_path, SMALL))
    run_sweep(campaign, tmp_path / "out", batch_size=5, progress=None, plots=False)
    for run_id in ("r000005-ctc", "r000002-ftc"):
        target = tmp_path / f"{run_id}.yaml"
        assert main(["sweep", "--emit-config", str(tmp_path / "out"), run_id, "-o", str(target)]) == 0
        point, controller = campaign.parse_run_id(run_id)
        expected = build_scenario(campaign.document(point, controller), run_id)
        loaded = load_scenario(target)
        assert replace(loaded, source=None) == expected
        assert loaded.controller.controller == controller
        assert rosyaml.load(target).document() == campaign.document(point, controller)
        row = next(r for r in read_rows(tmp_path / "out" / "results.csv") if r["run_id"] == run_id)
        report = result_report(simulate(loaded, controller), loaded.fault.fault_time)
        assert math.isclose(float(row["rmse_q"]), report["rmse_q"], rel_tol=1e-9)
    capsys.readouterr()
    assert main(["sweep", "--emit-config", str(tmp_path / "out"), "r000002-ftc"]) == 0
    assert capsys.readouterr().out == emit_config(tmp_path / "out", "r000002-ftc")
    assert main(["sweep", "--emit-config", str(tmp_path / "out"), "r000099-ftc"]) == 2
    assert "its run ids are r000000-ftc .. r000007-ctc" in capsys.readouterr().err


# --- the command, end to end ----------------------------------------------------------------------


def test_the_sweep_command_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_campaign(tmp_path, {"controllers": ["ftc", "ctc"],
                                     "grid": {"fault_injector.fault_time": [0.1, 0.2]},
                                     "random": {"samples": 2, "arm_plant.link_masses":
                                                {"uniform": [[0.9, 0.7], [1.1, 0.9]]}}})
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--json"]) == 0  # the verb, in this process
    done = capsys.readouterr()
    summary = json.loads(done.out)
    assert summary["done"] == 8 and set(summary["controllers"]) == {"ftc", "ctc"}
    assert summary == json.loads((out / "summary.json").read_text())
    assert "8/8 runs (100.0 %)" in done.err and "runs/s" in done.err
    assert {"results.csv", "summary.json", "campaign.json", "distribution_rmse_q.png"} <= {p.name for p in
                                                                                          out.iterdir()}
    head = read_rows(out / "results.csv")[0]
    assert list(head)[:6] == ["run_id", "controller", "fault_injector.fault_time", "arm_plant.link_masses_1",
                              "arm_plant.link_masses_2", "rmse_q"]
    assert list(head)[-10:] == ["detection_delay_s_1", "detection_delay_s_2", "false_alarm", *DETECTION_COLUMNS,
                                "diverged", "stopped_at_s", "reason"]
    resolved = json.loads((out / "campaign.json").read_text())
    assert resolved["fingerprint"] == load_campaign(path).fingerprint and resolved["runs"] == 8
