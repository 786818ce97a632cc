"""A ROS domain id no participant can use is refused in one line, before anything starts.

The rule is :func:`ftc_arm_ros.domain.check_domain_id`; every verb that touches ROS applies it to
``--domain-id`` or ``ROS_DOMAIN_ID``. In-process cases replace the graph bring-ups with a stand-in
that fails the test if it is reached, so a domain that slipped through starts no node anywhere.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from ftc_arm_ros import domain
from ftc_arm_ros.cli import main
from ftc_arm_ros.errors import DomainIdError

WAIT_S = 120.0
"""A bound for a hang on a busy machine; a refusal takes well under a second."""
RANGE = f"0-{domain.MAX_DOMAIN_ID}"


@pytest.fixture
def no_graph(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if a graph, a bench measurement or a fault session is started at all."""
    from ftc_arm_ros import bench, faultcli, graph

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("started before the domain id was checked")

    for module, name in ((graph, "run_processes"), (graph, "run_composed"), (faultcli, "_Session"),
                         (bench, "offline"), (bench, "batch")):
        monkeypatch.setattr(module, name, refuse)


def one_error_line(err: str, verb: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"ftc_arm {verb}: error: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.unit
def test_the_limit_is_the_highest_domain_whose_every_port_fits() -> None:
    top = domain.MAX_PARTICIPANTS - 1
    highest = domain.discovery_port(domain.MAX_DOMAIN_ID, top) + 1  # the participant's user unicast port
    assert highest <= domain.PORT_LIMIT < domain.discovery_port(domain.MAX_DOMAIN_ID + 1, top) + 1
    assert domain.MAX_DOMAIN_ID == 231 and domain.SAFE_DOMAINS[-1] < domain.MAX_DOMAIN_ID
    assert domain.reservation_port(domain.MAX_DOMAIN_ID) <= domain.PORT_LIMIT


@pytest.mark.unit
@pytest.mark.parametrize(("text", "value"), [("0", 0), ("231", 231), (" 7 ", 7), ("101", 101)])
def test_a_plain_decimal_in_range_is_accepted(text: str, value: int) -> None:
    assert domain.check_domain_id(text, domain.FROM_OPTION) == value
    assert domain.domain_of({"ROS_DOMAIN_ID": text}) == value


@pytest.mark.unit
@pytest.mark.parametrize(("text", "why"), [
    ("232", "out of range"), ("300", "out of range"), ("999", "out of range"), ("-1", "negative"),
    ("abc", "not a whole number"), ("1.5", "not a whole number"), ("0x10", "not a whole number"),
    ("010", "a leading zero: rcl reads it as octal, domain 8"), ("+5", "a sign"),
])
def test_anything_else_is_refused_naming_the_source_and_the_range(text: str, why: str) -> None:
    with pytest.raises(DomainIdError) as flag:
        domain.check_domain_id(text, domain.FROM_OPTION)
    assert str(flag.value).startswith(f"--domain-id {text}: {why}; give a whole number in {RANGE}")
    with pytest.raises(DomainIdError) as env:
        domain.domain_of({"ROS_DOMAIN_ID": text})
    assert str(env.value).startswith(f"the ROS_DOMAIN_ID environment variable is {text}: {why}; set it to")
    assert "unset it for domain 0" in str(env.value)
    assert isinstance(env.value, ValueError) and "\n" not in str(env.value)


@pytest.mark.unit
def test_unset_or_empty_is_domain_0_as_rcl_reads_it() -> None:
    assert domain.domain_of({}) == 0
    assert domain.domain_of({"ROS_DOMAIN_ID": ""}) == domain.domain_of({"ROS_DOMAIN_ID": " "}) == 0
    assert domain.domain_for(None, {"ROS_DOMAIN_ID": "12"}) == 12
    assert domain.domain_for("13", {"ROS_DOMAIN_ID": "abc"}) == 13  # --domain-id replaces the environment's


@pytest.mark.unit
def test_the_port_probes_refuse_a_domain_whose_ports_do_not_exist() -> None:
    with pytest.raises(DomainIdError, match="out of range"):
        domain.participants_on(300)  # was OverflowError: bind(): port must be 0-65535
    with pytest.raises(DomainIdError, match="negative"):
        domain.reserve(-1)


@pytest.mark.unit
@pytest.mark.parametrize("bad", ["-1", "300", "232", "abc"])
@pytest.mark.parametrize("layout", [[], ["--composed"]], ids=["separate", "composed"])
def test_run_refuses_a_bad_domain_id_option_before_making_anything(
        bad: str, layout: list[str], no_graph: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--out", str(tmp_path / "run"), "--domain-id", bad, *layout]) == 2
    line = one_error_line(capsys.readouterr().err, "run")
    assert f"--domain-id {bad}: " in line and RANGE in line
    assert not (tmp_path / "run").exists()


@pytest.mark.unit
@pytest.mark.parametrize("bad", ["-1", "abc", "999"])
def test_run_and_fault_refuse_a_bad_ros_domain_id_before_any_ros_call(
        bad: str, no_graph: None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", bad)
    assert main(["run", "--out", str(tmp_path / "run")]) == 2
    line = one_error_line(capsys.readouterr().err, "run")
    assert f"the ROS_DOMAIN_ID environment variable is {bad}: " in line and RANGE in line
    assert not (tmp_path / "run").exists()
    for action in (["status"], ["inject", "--alpha", "0.5", "0.5"], ["clear"]):
        assert main(["fault", *action]) == 2
        captured = capsys.readouterr()
        assert captured.out == ""
        assert f"the ROS_DOMAIN_ID environment variable is {bad}: " in one_error_line(captured.err, "fault")
    # --domain-id replaces the environment's: then only the option counts
    assert main(["run", "--out", str(tmp_path / "run"), "--domain-id", "400"]) == 2
    assert "--domain-id 400: out of range" in one_error_line(capsys.readouterr().err, "run")


@pytest.mark.unit
@pytest.mark.parametrize("mode", [["--graph"], ["--realtime"], ["--table3"], ["--offline", "--graph"]])
def test_bench_checks_the_domain_of_its_graph_modes_before_measuring_anything(
        mode: list[str], no_graph: None, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", *mode, "--domain-id", "-1"]) == 2
    assert "--domain-id -1: negative" in one_error_line(capsys.readouterr().err, "bench")
    monkeypatch.setenv("ROS_DOMAIN_ID", "abc")
    assert main(["bench", *mode]) == 2
    assert "the ROS_DOMAIN_ID environment variable is abc" in one_error_line(capsys.readouterr().err, "bench")


@pytest.mark.unit
@pytest.mark.parametrize(("argv", "words"), [
    (["--duration", "-1"], "--duration -1: expected a number > 0, the seconds the realtime bench runs"),
    (["--duration", "nan"], "--duration nan: expected a number > 0"),
    (["--rate", "0"], "--rate 0: the plant steps every 1 / rate s"),
    (["--rate", "5"], "give a rate of at least 10 Hz"),
])
def test_bench_realtime_checks_its_options_before_starting_anything(
        argv: list[str], words: str, no_graph: None, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--realtime", "--no-load", *argv]) == 2
    line = one_error_line(capsys.readouterr().err, "bench")
    assert words in line and "--respawn" not in line


def _cli(argv: list[str], **env: str) -> subprocess.CompletedProcess[str]:
    """``ftc_arm ARGV`` as a user runs it, with ``env`` on top of the test's environment."""
    from ftc_arm_ros.graph import executable

    return subprocess.run([executable("ftc_arm"), *argv], env={**os.environ, **env},
                          capture_output=True, text=True, timeout=WAIT_S, start_new_session=True)


@pytest.mark.graph
@pytest.mark.parametrize(("argv", "env", "named"), [
    (["run"], {"ROS_DOMAIN_ID": "abc"}, "the ROS_DOMAIN_ID environment variable is abc: not a whole number"),
    (["run", "--domain-id", "300"], {}, "--domain-id 300: out of range"),
    (["fault", "status", "--timeout", "1"], {"ROS_DOMAIN_ID": "abc"},
     "the ROS_DOMAIN_ID environment variable is abc: not a whole number"),
    (["fault", "status", "--timeout", "1"], {"ROS_DOMAIN_ID": "999"},
     "the ROS_DOMAIN_ID environment variable is 999: out of range"),
], ids=["run-env-abc", "run-option-300", "fault-env-abc", "fault-env-999"])
def test_the_command_refuses_a_bad_domain_in_one_line_with_exit_2(
        tmp_path: Path, argv: list[str], env: dict[str, str], named: str) -> None:
    if argv[0] == "run":
        argv = [*argv, "--out", str(tmp_path / "run")]
    done = _cli(argv, **env)
    assert done.returncode == 2, done.stderr
    line = one_error_line(done.stderr, argv[0])
    assert named in line and RANGE in line
    assert not (tmp_path / "run").exists()


@pytest.mark.graph
@pytest.mark.parametrize(("node", "value", "why"), [
    ("fault_injector", "300", "out of range"), ("arm_plant", "abc", "not a whole number"),
    ("ftc_controller", "-1", "negative")])
def test_a_node_executable_refuses_a_bad_domain_in_one_line_with_exit_2(node: str, value: str, why: str) -> None:
    """As ``ros2 run`` starts it: before rclpy, which answers with a traceback or only Fast DDS's log line."""
    from ftc_arm_ros.graph import executable

    done = subprocess.run([executable(node)], env={**os.environ, "ROS_DOMAIN_ID": value}, capture_output=True,
                          text=True, timeout=WAIT_S, start_new_session=True)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {node}: "), done.stderr
    assert f"ROS_DOMAIN_ID environment variable is {value}: {why}" in lines[0] and RANGE in lines[0]
