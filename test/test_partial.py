"""ftc_arm metrics on bags that do not hold a whole run, and on bags given the wrong controller.

The bags are written here from a core simulation trace, step by step as the graph records
them (issue 12 items 4 and 5), so the truth is what was written: which steps, up to which
one, under which controller. No ROS graph runs; rosbags writes the files.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.typesys import Stores, get_typestore

from ftc_arm_ros.analysis.tables import detection_table, table2, table3, table3_joints
from ftc_arm_ros.cli import main
from ftc_arm_ros.core.config import load_scenario
from ftc_arm_ros.core.simulation import Trace, simulate

from .conftest import paper_document, params
from .conftest import root_topics as topics

pytestmark = pytest.mark.unit

TS = get_typestore(Stores.ROS2_JAZZY)
JS, ARRAY = "sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray"
DT_NS = 1_000_000  # the paper's dt = 1 ms
DURATION = 4.0
FAULT = 1.0  # early, so that half a run still has post-fault data
ALPHA_FAULT = [0.5, 0.7]
LAST = round(DURATION * 1e9) // DT_NS  # step N: t = duration
COVERAGE_KEYS = {"span_s", "duration_s", "gaps", "complete"}


def write_config(path: Path, alpha_fault: list[float]) -> Path:
    doc = paper_document()
    params(doc, "trajectory_generator")["duration"] = DURATION
    params(doc, "fault_injector")["fault_time"] = FAULT
    params(doc, "fault_injector")["alpha_fault"] = alpha_fault
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The config files and core traces: ftc and ctc with the fault, ctc where the fault changes nothing."""
    root = tmp_path_factory.mktemp("partial")
    config = write_config(root / "short.yaml", ALPHA_FAULT)
    no_fault = write_config(root / "no_fault.yaml", [1.0, 1.0])
    return {"config": config, "no_fault": no_fault,
            "ftc": simulate(load_scenario(config), "ftc").trace,
            "ctc": simulate(load_scenario(config), "ctc").trace,
            "ctc_no_fault": simulate(load_scenario(no_fault), "ctc").trace}


def _joint_state(ns: int, position: Any, velocity: Any, effort: Any) -> bytes:
    header = TS.types["std_msgs/msg/Header"](
        stamp=TS.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id="")
    msg = TS.types[JS](header=header, name=list(topics.JOINT_NAMES), position=np.asarray(position, float),
                       velocity=np.asarray(velocity, float), effort=np.asarray(effort, float))
    return bytes(TS.serialize_cdr(msg, JS))


def _array(values: Any) -> bytes:
    layout = TS.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return bytes(TS.serialize_cdr(TS.types[ARRAY](layout=layout, data=np.asarray(values, float)), ARRAY))


def write_bag(bag: Path, trace: Trace, steps: Iterable[int], alpha_fault: list[float],
              killed: bool = False) -> list[int]:
    """An mcap bag of the trace's ``steps`` as bag_recorder stores a lockstep run; returns the stamps.

    Per step, in the nodes' order: /joint_states, then the controller's alpha_hat, command and
    reference, all at the step's sim time; the fault schedule at 0 and the injector's
    effectiveness at t_f. ``killed``: left as a SIGKILL leaves it (flushed chunks, no summary,
    no footer, no metadata.yaml).
    """
    w = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    conn = {t: w.add_connection(t, ty, typestore=TS) for t, ty in (
        (topics.JOINT_STATES, JS), (topics.ALPHA_HAT, ARRAY), (topics.COMMANDS, ARRAY),
        (topics.REFERENCE, JS), (topics.FAULT_SCHEDULE, ARRAY), (topics.ACTUATOR_EFFECTIVENESS, ARRAY))}
    storage = w.storage
    assert isinstance(storage, McapWriter)
    w.write(conn[topics.FAULT_SCHEDULE], 0, _array([FAULT, *alpha_fault]))
    fault_ns = round(FAULT * 1e9)
    stamps: list[int] = []
    for k in steps:
        ns = k * DT_NS
        if ns >= fault_ns and not any(s >= fault_ns for s in stamps):
            w.write(conn[topics.ACTUATOR_EFFECTIVENESS], fault_ns, _array(alpha_fault))
        w.write(conn[topics.JOINT_STATES], ns, _joint_state(ns, trace.q[k], trace.qdot[k], trace.tau[k]))
        w.write(conn[topics.ALPHA_HAT], ns, _array(trace.alpha_hat[k]))
        w.write(conn[topics.COMMANDS], ns, _array(trace.u[k]))
        w.write(conn[topics.REFERENCE], ns, _joint_state(ns, trace.q_ref[k], trace.qdot_ref[k], trace.u[k]))
        stamps.append(ns)
        if k % 100 == 99:
            storage.close_chunk()
    if killed:
        storage.close_chunk()
        storage.bio.close()
    else:
        w.close()
    return stamps


def metrics(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(["metrics", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


# --- item 4: partial data is marked -----------------------------------------------------------


def test_a_run_killed_half_way_is_analysed_but_marked_incomplete(runs: dict[str, Any], tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    stamps = write_bag(bag, runs["ftc"], range(LAST // 2 + 1), ALPHA_FAULT, killed=True)  # steps 0..2000
    assert not (bag / "metadata.yaml").exists()
    first, last = stamps[0] * 1e-9, stamps[-1] * 1e-9
    assert (first, last) == (0.0, 2.0)
    code, out, err = metrics(capsys, str(bag), "--controller", "ftc", "--config", str(runs["config"]), "--json")
    assert code == 0  # still useful ...
    rep = json.loads(out)
    assert rep["span_s"] == pytest.approx([first, last], abs=1e-12)
    assert rep["complete"] is False and rep["gaps"] == [] and rep["duration_s"] == DURATION
    assert "metadata missing" in err and "recovered" in err  # ... recovered ...
    assert f"{bag}: INCOMPLETE run, data covers 0.000-2.000 s of 4 s" in err  # ... and marked

    # the tables (metrics.json of --plots holds the same report as --json: not drawn here, for speed)
    code, out, err = metrics(capsys, str(bag), "--controller", "ftc", "--config", str(runs["config"]))
    assert code == 0
    table3_text, joints_text, table2_text, detection_text = out.split("\n\n")
    assert detection_text.startswith("Fault detection") and joints_text.startswith("Table 3 per joint")
    mark = "INCOMPLETE Proposed FTC: data covers 0.000-2.000 s of 4 s"
    assert all(mark in text.splitlines()[-1] for text in (table3_text, joints_text, table2_text))


def test_missing_steps_are_gaps(runs: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    lost = range(1500, 1550)
    stamps = write_bag(bag, runs["ftc"], [k for k in range(LAST + 1) if k not in lost], ALPHA_FAULT)
    before, after = stamps[lost.start - 1] * 1e-9, stamps[lost.start] * 1e-9  # around the hole
    assert (before, after) == (1.499, 1.55)
    code, out, err = metrics(capsys, str(bag), "--controller", "ftc", "--config", str(runs["config"]), "--json")
    assert code == 0
    rep = json.loads(out)
    assert rep["gaps"] == [pytest.approx([before, after], abs=1e-12)]
    assert rep["span_s"] == pytest.approx([0.0, DURATION], abs=1e-12) and rep["complete"] is False
    assert "1 gap: 1.499-1.550 s" in err


def test_a_whole_run_is_complete_and_prints_as_before(runs: dict[str, Any], tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    write_bag(bag, runs["ftc"], range(LAST + 1), ALPHA_FAULT)
    code, out, err = metrics(capsys, str(bag), "--controller", "ftc", "--config", str(runs["config"]), "--json")
    assert code == 0 and err == ""
    rep = json.loads(out)
    assert rep["complete"] is True and rep["gaps"] == []
    assert rep["span_s"] == pytest.approx([0.0, DURATION], abs=1e-12)
    code, out, err = metrics(capsys, str(bag), "--controller", "ftc", "--config", str(runs["config"]))
    assert code == 0 and err == "" and "INCOMPLETE" not in out
    # the tables of a report without the coverage keys are what was printed before they existed,
    # then the detector's line
    old = {k: v for k, v in rep.items() if k not in COVERAGE_KEYS}
    assert out == f"{table3([old])}\n\n{table3_joints([old])}\n\n{table2(old)}\n\n{detection_table([old])}\n"


def test_a_recovery_is_reported_even_when_the_analysis_then_fails(runs: dict[str, Any], tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    write_bag(bag, runs["ftc"], range(500), ALPHA_FAULT, killed=True)  # killed at 0.5 s, before the fault
    code, _, err = metrics(capsys, str(bag), "--controller", "ftc", "--config", str(runs["config"]))
    assert code == 2
    lines = err.splitlines()
    recovered = [i for i, line in enumerate(lines) if "metadata missing" in line]
    errors = [i for i, line in enumerate(lines) if line.startswith("ftc_arm metrics: error:")]
    assert recovered and errors and recovered[0] < errors[0], err  # salvaged first, then why it failed
    assert str(tmp_path / "bag.recovered") in lines[recovered[0]]
    # the schedule says the fault is at 1 s, and the data ends before it: nothing to measure
    assert f"no samples in the post-fault window (t >= {FAULT:g} s" in lines[errors[0]]


# --- item 5: --controller must fit the run ----------------------------------------------------


def test_a_controller_other_than_run_json_is_refused(runs: dict[str, Any], tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "run" / "bag"
    write_bag(bag, runs["ctc"], range(LAST + 1), ALPHA_FAULT)
    (bag.parent / "run.json").write_text(json.dumps({"controller": "ctc", "config": str(runs["config"])}))
    code, out, err = metrics(capsys, str(bag), "--controller", "ftc")
    assert code == 2 and out == ""
    (line,) = err.splitlines()
    assert str(bag) in line and "run.json" in line and "--controller ftc" in line and "ctc" in line
    assert metrics(capsys, str(bag), "--controller", "ctc")[0] == 0  # agreeing is fine


def test_ftc_is_refused_on_a_bag_whose_alpha_hat_never_moved_through_a_fault(
        runs: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    write_bag(bag, runs["ctc"], range(LAST + 1), ALPHA_FAULT)  # no run.json beside it
    code, out, err = metrics(capsys, str(bag), "--controller", "ftc", "--config", str(runs["config"]))
    assert code == 2 and "Proposed FTC" not in out
    (line,) = err.splitlines()
    assert str(bag) in line and "--controller ftc" in line and "alpha_hat stays [1.0, 1.0]" in line
    assert metrics(capsys, str(bag), "--controller", "ctc", "--config", str(runs["config"]))[0] == 0


def test_ctc_is_refused_on_a_bag_with_an_estimate(runs: dict[str, Any], tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    write_bag(bag, runs["ftc"], range(LAST + 1), ALPHA_FAULT)
    code, _, err = metrics(capsys, str(bag), "--controller", "ctc", "--config", str(runs["config"]))
    assert code == 2
    assert str(bag) in err and "--controller ctc" in err and "constant [1, 1]" in err


def test_a_constant_alpha_hat_without_a_fault_is_only_a_warning(runs: dict[str, Any], tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    write_bag(bag, runs["ctc_no_fault"], range(LAST + 1), [1.0, 1.0])  # the "fault" changes nothing
    code, out, err = metrics(capsys, str(bag), "--controller", "ftc", "--config", str(runs["no_fault"]), "--json")
    assert code == 0 and json.loads(out)["controller"] == "ftc"
    assert "warning" in err and str(bag) in err and "may not be an ftc run" in err
