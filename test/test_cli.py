"""The ftc_arm command as a user runs it.

Marked test by test: most run the offline core in this process (unit); the bench's graph and
realtime measurements start node processes (graph).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest
import yaml

from ftc_arm_ros.analysis.paper import TABLE3
from ftc_arm_ros.bringup import NODE_EXECUTABLES
from ftc_arm_ros.cli import main

from .conftest import PAPER_YAML, params

METRIC_KEYS = {
    "controller", "rmse_q", "rmse_qdot", "peak_q", "ss_mae_q", "exec_time_s", "alpha_settling_s",
    "alpha_mae", "alpha_rel_mae_pct", "rmse_q_joint", "rmse_qdot_joint", "peak_q_joint", "ss_mae_q_joint",
    "detection_delay_s", "false_alarm",
}


@pytest.mark.unit
def test_sim_json_has_the_design_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", "--config", str(PAPER_YAML), "--controller", "ftc", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert set(rep) == METRIC_KEYS
    assert rep["controller"] == "ftc" and len(rep["alpha_settling_s"]) == 2


@pytest.mark.unit
def test_sim_table_prints_ours_beside_the_papers(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", "--controller", "ftc", "ctc"]) == 0
    out = capsys.readouterr().out
    for label in ("Proposed FTC (ours)", "Proposed FTC (paper)", "No FTC (ours)", "No FTC (paper)",
                  "alpha_hat_1 (paper)", "alpha_hat_2 (ours)"):
        assert label in out
    assert f"{TABLE3['ctc'].rmse_q:.4g}" in out


@pytest.mark.unit
def test_bad_config_is_a_clear_error_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(PAPER_YAML.read_text().replace("gamma: [50.0, 50.0]", "gamma: [50.0]"))
    assert main(["sim", "--config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "ftc_arm sim: error:" in err and "ftc_controller.gamma: wrong length 1" in err


@pytest.mark.bench
def test_bench_offline_reports_medians_and_ratio(capsys: pytest.CaptureFixture[str]) -> None:
    short = ["--config", str(PAPER_YAML), "--repeat", "5", "--json"]
    assert main(["bench", "--offline", *short]) == 0
    res = json.loads(capsys.readouterr().out)["offline"]
    assert set(res["controllers"]) == {"ctc", "ftc"}
    rows = res["controllers"]
    for name, r in rows.items():
        assert r["runs"] == 5 and 0 < r["min_s"] <= r["median_s"] <= r["max_s"], name
        assert r["steps_per_s"] == pytest.approx(res["steps"] / r["median_s"], rel=1e-12), name
    # ftc against ctc from the two medians the JSON gives (the ratio the README's target is on)
    assert res["ratio_to_ctc"] == pytest.approx(
        {"ftc": rows["ftc"]["median_s"] / rows["ctc"]["median_s"], "ctc": 1.0}, rel=1e-12)


@pytest.mark.unit
def test_bench_refuses_too_few_runs(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["bench", "--repeat", "2"])
    assert exc.value.code == 2
    assert "at least 5 runs" in capsys.readouterr().err


@pytest.mark.unit
def test_bench_graph_refuses_fewer_than_three_runs(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["bench", "--graph", "--repeat", "2"])
    assert exc.value.code == 2
    assert "at least 3 runs" in capsys.readouterr().err


@pytest.mark.graph
def test_bench_graph_measures_both_layouts_and_every_process(tmp_path: Path) -> None:
    from ftc_arm_ros import bench

    doc = yaml.safe_load(PAPER_YAML.read_text())
    params(doc, "trajectory_generator")["duration"] = 0.4
    params(doc, "fault_injector")["fault_time"] = 0.2
    short = tmp_path / "short.yaml"
    short.write_text(yaml.safe_dump(doc))
    res = bench.graph(short, repeat=1, executors=("events",), domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                      progress=None)
    rows = {r["layout"]: r for r in res["graph"]}
    assert set(rows) == {"separate", "respawn", "pinned", "composed"}
    assert all(r["real_time_factor"] > 0 and r["recording"] for r in rows.values()), rows
    for layout in ("separate", "respawn", "pinned"):
        assert set(rows[layout]["cpu_percent"]) == {"ftc_arm", *NODE_EXECUTABLES}
    assert set(rows["composed"]["cpu_percent"]) == {"composed"}
    assert rows["composed"]["cpu_percent"]["composed"] > 0
    assert res["offline_core"]["median_s"] > 0
    text = bench.format_graph(res)
    assert all(name in text for name in ("separate", "respawn", "pinned", "composed", "offline core", "checkpoints"))


@pytest.mark.bench
def test_bench_table3_has_all_five_methods_ratios_and_fig5(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--table3", "--offline-only", "--repeat", "5", "--plots", str(tmp_path), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)["table3"]
    methods = res["methods"]
    assert list(methods) == ["ftc", "ctc", "pid_fc", "mrac_pid", "ftsmc_fc", "ftc_rls"]
    assert all(m["report"]["exec_time_s"] > 0 and m["chattering_nm_per_s"] > 0 for m in methods.values())
    ctc_s = methods["ctc"]["report"]["exec_time_s"]
    for name, m in methods.items():  # each ratio from the two exec times the JSON gives
        assert m["ratio_to_ctc"] == pytest.approx(m["report"]["exec_time_s"] / ctc_s, rel=1e-12), name
    assert (tmp_path / "fig5_comparison.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.graph
def test_bench_realtime_reports_late_steps_and_latency(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from ftc_arm_ros import bench, graph

    watches: list[graph.Progress] = []  # the bench's watch, for the plant's own counts it collected
    real_progress = graph.Progress

    def recording_progress(*args: Any, **kwargs: Any) -> graph.Progress:
        watches.append(real_progress(*args, **kwargs))
        return watches[-1]

    monkeypatch.setattr(graph, "Progress", recording_progress)

    # Gentle gains: at 500 Hz the paper's (Ks 8, Lambda 5) leave the light joint 2 little margin
    # for the 1-3 steps a command can lag here, and a loop that goes unstable on a busy machine
    # says nothing about the bench's figures. Measured: about 1 run in 3 diverged with them.
    doc = yaml.safe_load(PAPER_YAML.read_text())
    params(doc, "ftc_controller").update({"ks": [2.0, 2.0], "lambda": [2.0, 2.0]})
    gentle = tmp_path / "gentle.yaml"
    gentle.write_text(yaml.safe_dump(doc))
    res = bench.realtime(gentle, duration=1.5, rate_hz=500.0, load=False,
                         domain_id=int(os.environ["ROS_DOMAIN_ID"]), progress=None)
    assert not res["diverged"]
    assert res["steps"] > 300  # about 750; the plant's own count, from /diagnostics
    (watch,) = watches
    counts = watch.diagnostics["arm_plant: commands"]
    steps, late = int(counts["steps"]), int(counts["late_steps"])
    assert res["steps"] == steps and 0 <= late <= steps
    # the percentage from the counts, independently (the plant reports it to 3 decimals)
    assert res["late_steps_pct"] == pytest.approx(100.0 * late / steps, abs=5e-4)
    assert 0.0 < res["latency_p50_ms"] <= res["latency_p99_ms"]
    assert "command latency p50" in bench.format_realtime(res)


@pytest.mark.unit
@pytest.mark.parametrize(("argv", "words"), [
    (["--respawn", "-1"], "--respawn: -1 is negative"),
    (["--respawn", "2", "--composed"], "--respawn: only for separate processes"),
    (["--pin", "0", "--composed"], "--pin: only for separate processes"),
    (["--namespace", "arm 1"], "--namespace: namespace 'arm 1': token 'arm 1' may hold only letters"),
    (["--namespace", "/a//b"], "--namespace: namespace '/a//b': empty token"),
])
def test_run_refuses_options_that_cannot_apply_before_making_anything(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], words: str) -> None:
    assert main(["run", "--out", str(tmp_path / "run"), *argv]) == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


@pytest.mark.unit
def test_sim_runs_the_configs_controller_when_none_is_given(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    doc = yaml.safe_load(PAPER_YAML.read_text())
    params(doc, "ftc_controller")["controller"] = "pid_fc"
    params(doc, "trajectory_generator")["duration"] = 4.5
    path = tmp_path / "pid.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert main(["sim", "--config", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["controller"] == "pid_fc"
