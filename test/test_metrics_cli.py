"""ftc_arm metrics: from bags to the tables, the metrics JSON (docs/analysis.md) and the figures.

One composed graph run of a short scenario gives the bag; ``ftc_arm sim`` on the same
scenario is the independent value the bag's metrics must reproduce.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml

from ftc_arm_ros.cli import main
from ftc_arm_ros.graph import Progress, run_composed

from .conftest import PAPER_YAML, params

pytestmark = pytest.mark.graph

DURATION = 4.5  # crosses the fault at 4 s and leaves 0.5 s after it
FAULT = 4.0
COVERAGE_KEYS = {"span_s", "duration_s", "gaps", "complete"}
"""Keys a bag's report has beyond the core's: how much of the run it covers."""


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A short paper scenario file and the bag of one composed ftc run of it."""
    root = tmp_path_factory.mktemp("metrics_cli")
    doc = yaml.safe_load(PAPER_YAML.read_text())
    params(doc, "trajectory_generator")["duration"] = DURATION
    config = root / "short.yaml"
    config.write_text(yaml.safe_dump(doc))
    run_composed(config, ["ftc_controller:controller:=ftc"], Progress(duration=DURATION, out=None),
                 root / "run" / "bag", quiet=True)
    return config, root / "run" / "bag"


def test_bag_metrics_equal_the_core_simulation(recorded: tuple[Path, Path],
                                               capsys: pytest.CaptureFixture[str]) -> None:
    config, bag = recorded
    assert main(["sim", "--config", str(config), "--controller", "ftc", "--json"]) == 0
    core = json.loads(capsys.readouterr().out)
    assert main(["metrics", str(bag), "--controller", "ftc", "--config", str(config), "--json"]) == 0
    ours = json.loads(capsys.readouterr().out)
    assert set(ours) == set(core) | COVERAGE_KEYS | {"detector_coverage"}
    assert ours["detector_coverage"] == 1.0  # the composed run's detector took every interval
    # the whole scenario was run and recorded: steps 0 .. duration, none missing
    assert ours["span_s"] == pytest.approx([0.0, DURATION], abs=1e-9) and ours["gaps"] == []
    assert ours["complete"] is True and ours["duration_s"] == DURATION
    for key in ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q"):
        assert ours[key] == pytest.approx(core[key], rel=1e-9), key
        assert ours[key + "_joint"] == pytest.approx(core[key + "_joint"], rel=1e-9), key
    assert ours["alpha_mae"] == pytest.approx(core["alpha_mae"], rel=1e-9)
    for got, want in zip(ours["alpha_settling_s"], core["alpha_settling_s"], strict=True):
        assert abs(got - want) <= 1e-3 + 1e-12  # within one step
    assert ours["exec_time_s"] is None and core["exec_time_s"] > 0


def test_metrics_writes_the_figures_and_json(recorded: tuple[Path, Path], tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    config, bag = recorded
    out = tmp_path / "plots"
    assert main(["metrics", str(bag), "--controller", "ftc", "--config", str(config), "--plots", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Proposed FTC (ours)" in text and "Proposed FTC (paper)" in text and "alpha_hat_1 (paper)" in text
    for name in ("fig3_tracking.png", "fig4_alpha_hat.png", "fig5_comparison.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000, name
    assert json.loads((out / "metrics.json").read_text())[0]["controller"] == "ftc"


def test_controller_comes_from_run_json_or_is_asked_for(recorded: tuple[Path, Path], tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    _, bag = recorded
    copy = tmp_path / "run" / "bag"
    shutil.copytree(bag, copy)
    assert main(["metrics", str(copy)]) == 2
    assert "cannot tell which controller" in capsys.readouterr().err
    # no run.json: ctc is ruled out by the bag itself, whose alpha_hat moves
    assert main(["metrics", str(copy), "--controller", "ctc"]) == 2
    err = capsys.readouterr().err
    assert str(copy) in err and "--controller ctc" in err and "constant [1, 1]" in err
    (copy.parent / "run.json").write_text(json.dumps({"controller": "ftc"}))
    assert main(["metrics", str(copy), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["controller"] == "ftc"
    assert main(["metrics", str(copy), "--controller", "pid_fc"]) == 2  # run.json says otherwise
    (line,) = capsys.readouterr().err.splitlines()
    assert str(copy) in line and "run.json" in line and "--controller pid_fc" in line and "used ftc" in line


def test_a_killed_recorders_bag_is_recovered_and_says_how_many(recorded: tuple[Path, Path], tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    config, bag = recorded
    copy = tmp_path / "bag"
    shutil.copytree(bag, copy)
    (copy / "metadata.yaml").unlink()  # what a SIGKILL leaves (the storage file itself is complete here)
    assert main(["metrics", str(copy), "--controller", "ftc", "--config", str(config), "--json"]) == 0
    captured = capsys.readouterr()
    assert "metadata missing" in captured.err and "recovered" in captured.err
    assert (tmp_path / "bag.recovered").is_dir() and not (copy / "metadata.yaml").exists()
    assert json.loads(captured.out)["controller"] == "ftc"


def test_bad_paths_and_missing_topics_are_clear_errors(recorded: tuple[Path, Path], tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["metrics", str(tmp_path / "nowhere"), "--controller", "ftc"]) == 2
    assert "nowhere: no such bag" in capsys.readouterr().err
    _, bag = recorded
    assert main(["metrics", str(bag), str(bag), "--controller", "ftc"]) == 2
    assert "--controller: 1 names for 2 bags" in capsys.readouterr().err
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Writer

    partial = tmp_path / "partial"
    with AnyReader([bag]) as reader, Writer(partial, version=9) as writer:
        conns = {}
        for c in reader.connections:
            if c.topic != "/ftc_controller/alpha_hat":
                conns[c.id] = writer.add_connection(c.topic, c.msgtype, typestore=reader.typestore)
        for c, t, raw in reader.messages():
            if c.id in conns:
                writer.write(conns[c.id], t, raw)
    assert main(["metrics", str(partial), "--controller", "ftc"]) == 2
    err = capsys.readouterr().err
    assert "/ftc_controller/alpha_hat" in err and str(partial) in err


def test_run_leaves_bag_metrics_and_figures_in_one_folder(recorded: tuple[Path, Path], tmp_path: Path,
                                                          capfd: pytest.CaptureFixture[str]) -> None:
    # capfd, not capsys: EventsExecutor enables faulthandler, which needs a real stderr fd
    config, _ = recorded
    out = tmp_path / "run"
    assert main(["run", "--config", str(config), "--controller", "ctc", "--out", str(out), "--composed"]) == 0
    assert "No FTC (ours)" in capfd.readouterr().out
    assert (out / "bag" / "metadata.yaml").is_file()
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["controller"] == "ctc"
    # judged against the config run.json names: the run covers all of it
    assert saved["complete"] is True and saved["span_s"] == pytest.approx([0.0, DURATION], abs=1e-9)
    assert saved["duration_s"] == DURATION
    assert json.loads((out / "run.json").read_text())["layout"] == "composed"
    assert (out / "fig3_tracking.png").is_file() and (out / "fig5_comparison.png").is_file()
    assert not (out / "fig4_alpha_hat.png").exists()  # ctc has no estimate to plot
    assert main(["metrics", str(out / "bag"), "--json"]) == 0  # the controller comes from run.json
    assert json.loads(capfd.readouterr().out)["controller"] == "ctc"
    assert main(["metrics", str(out / "bag"), "--controller", "ftc"]) == 2  # not what run.json says
    captured = capfd.readouterr()
    assert "Proposed FTC" not in captured.out and "run.json says the run used ctc" in captured.err
    alone = tmp_path / "alone" / "bag"  # without run.json the bag itself shows no estimate
    shutil.copytree(out / "bag", alone)
    assert main(["metrics", str(alone), "--controller", "ftc", "--config", str(config)]) == 2
    err = capfd.readouterr().err
    assert str(alone) in err and "alpha_hat stays [1.0, 1.0]" in err
