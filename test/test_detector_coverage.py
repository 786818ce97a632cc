"""``detector_coverage`` of ftc_arm metrics: how much of the run fault_detector took, from its statuses in the bag.

The bags are written here (rosbags, no ROS graph) from a core trace, with or without the
detector's statuses, so the truth is what was written: the count the node said it missed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from ftc_arm_ros.cli import main
from ftc_arm_ros.core.config import load_scenario
from ftc_arm_ros.core.simulation import simulate

from .conftest import root_topics as topics
from .test_partial import ALPHA_FAULT, ARRAY, DT_NS, FAULT, JS, LAST, _array, _joint_state, write_config

pytestmark = pytest.mark.unit

TS = get_typestore(Stores.ROS2_JAZZY)
DIAG = "diagnostic_msgs/msg/DiagnosticArray"


def _status(ns: int, detected_at: tuple[str, str], missed: str) -> bytes:
    """A fault_detector status as the node sends it: one DiagnosticStatus per actuator."""
    types = TS.types
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](
        sec=ns // 10**9, nanosec=ns % 10**9), frame_id="")
    statuses = [types["diagnostic_msgs/msg/DiagnosticStatus"](
        level=0, name=f"fault_detector: {name}", message="", hardware_id="ftc_arm",
        values=[types["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in (
            ("actuator", name), ("detected_at", at), ("estimated_alpha", ""), ("coverage", ""),
            ("missed_intervals", missed))])
        for name, at in zip(topics.JOINT_NAMES, detected_at, strict=True)]
    return bytes(TS.serialize_cdr(types[DIAG](header=header, status=statuses), DIAG))


def _bag(path: Path, trace: Any, statuses: list[tuple[int, tuple[str, str], str]]) -> Path:
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    conn = {t: w.add_connection(t, ty, typestore=TS) for t, ty in (
        (topics.JOINT_STATES, JS), (topics.ALPHA_HAT, ARRAY), (topics.COMMANDS, ARRAY), (topics.REFERENCE, JS),
        (topics.FAULT_SCHEDULE, ARRAY), (topics.ACTUATOR_EFFECTIVENESS, ARRAY), (topics.DETECTOR_STATUS, DIAG))}
    w.write(conn[topics.FAULT_SCHEDULE], 0, _array([FAULT, *ALPHA_FAULT]))
    w.write(conn[topics.ACTUATOR_EFFECTIVENESS], round(FAULT * 1e9), _array(ALPHA_FAULT))
    for k in range(LAST + 1):
        ns = k * DT_NS
        w.write(conn[topics.JOINT_STATES], ns, _joint_state(ns, trace.q[k], trace.qdot[k], trace.tau[k]))
        w.write(conn[topics.ALPHA_HAT], ns, _array(trace.alpha_hat[k]))
        w.write(conn[topics.COMMANDS], ns, _array(trace.u[k]))
        w.write(conn[topics.REFERENCE], ns, _joint_state(ns, trace.q_ref[k], trace.qdot_ref[k], trace.u[k]))
        for at_ns, detected, missed in statuses:
            if at_ns == ns:
                w.write(conn[topics.DETECTOR_STATUS], ns, _status(ns, detected, missed))
    w.close()
    return path


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    config = write_config(tmp_path_factory.mktemp("coverage") / "short.yaml", ALPHA_FAULT)
    return config, simulate(load_scenario(config), "ftc").trace


def _metrics(capsys: pytest.CaptureFixture[str], bag: Path, config: Path, *extra: str) -> str:
    assert main(["metrics", str(bag), "--controller", "ftc", "--config", str(config), *extra]) == 0
    return capsys.readouterr().out


@pytest.mark.parametrize(("missed", "coverage"), [("0", 1.0), ("1000", 0.75), ("", 0.0)])
def test_the_coverage_is_what_the_node_says_it_missed_of_the_bags_intervals(
        setup: tuple[Path, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str], missed: str,
        coverage: float) -> None:
    config, trace = setup
    # an early status that missed nothing, then the last: the metrics go by the last one
    bag = _bag(tmp_path / "bag", trace, [(0, ("", ""), ""), (500 * DT_NS, ("", ""), "0"),
                                         (1500 * DT_NS, ("1.05", ""), missed)])
    rep = json.loads(_metrics(capsys, bag, config, "--json"))
    assert rep["detector_coverage"] == pytest.approx(coverage, abs=1e-12)  # of the LAST = 4000 intervals
    line = _metrics(capsys, bag, config).splitlines()[-1]
    assert ("DETECTOR COVERAGE" in line) == (coverage < 1.0), line
    assert ("detector coverage 1" in line) == (coverage == 1.0), line


def test_a_bag_without_the_nodes_statuses_is_covered_by_the_replayed_rule(
        setup: tuple[Path, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config, trace = setup
    rep = json.loads(_metrics(capsys, _bag(tmp_path / "bag", trace, []), config, "--json"))
    assert rep["detector_coverage"] == 1.0
