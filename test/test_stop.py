"""``ftc_arm run`` stopped from outside, sharing a domain by mistake, or losing its disk.

Each case runs the real command in a process of its own (a new session, as a shell job
would be), on this test run's domain with localhost discovery, and every node process it
starts is found through the parent pid ``ftc_arm run`` hands them, so none outlives the test.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from ftc_arm_ros.bringup import NODE_EXECUTABLES
from ftc_arm_ros.graph import executable
from ftc_arm_ros.nodes.lifecycle import PARENT_PID_ENV

from .conftest import PAPER_YAML, params

pytestmark = pytest.mark.crash

LONG_S = 600.0
"""A scenario far longer than any test waits: every stop here comes mid-run."""
WAIT_S = 120.0
"""Generous bounds for a busy machine; nothing is asserted about how fast things happen."""


def _config(tmp_path: Path, duration: float) -> Path:
    doc = yaml.safe_load(PAPER_YAML.read_text())
    params(doc, "trajectory_generator")["duration"] = duration
    params(doc, "fault_injector")["fault_time"] = min(1.5, duration / 2)
    path = tmp_path / f"scenario-{duration:g}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _nodes_of(parent: int) -> list[int]:
    """Pids of live node processes started by the ``ftc_arm run`` with this pid (even reparented)."""
    mark = f"{PARENT_PID_ENV}={parent}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            environ = (entry / "environ").read_bytes()
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if mark in environ.split(b"\0") and state != "Z":
            found.append(int(entry.name))
    return found


def _wait_gone(parent: int) -> list[int]:
    deadline = time.monotonic() + WAIT_S
    while (left := _nodes_of(parent)) and time.monotonic() < deadline:
        time.sleep(0.2)
    return left


def _kill_all(parent: int) -> None:
    for pid in _nodes_of(parent):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


@contextlib.contextmanager
def _run(config: Path, out: Path, log: Path, *extra: str,
         ignore_sigint: bool = False) -> Iterator[subprocess.Popen[bytes]]:
    def child_setup() -> None:
        if ignore_sigint:  # what `ftc_arm run ... &` in a script inherits
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    with log.open("wb") as handle:
        proc = subprocess.Popen([executable("ftc_arm"), "run", "--config", str(config), "--out", str(out), *extra],
                                stdout=handle, stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=child_setup)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        _kill_all(proc.pid)


def _wait_stepping(proc: subprocess.Popen[bytes], out: Path, log: Path) -> None:
    """Until the recorder has flushed some steps: the graph is running."""
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"ftc_arm run ended early ({proc.returncode}):\n{log.read_text()[-3000:]}"
        files = list((out / "bag").glob("*.mcap"))
        if files and files[0].stat().st_size > 20_000:
            return
        time.sleep(0.2)
    pytest.fail(f"the run recorded nothing within {WAIT_S:g} s:\n{log.read_text()[-3000:]}")


@pytest.mark.parametrize("how", ["SIGTERM", "SIGINT, started with SIGINT ignored", "SIGKILL"])
def test_a_stopped_run_leaves_no_node_running_and_a_closed_bag(how: str, tmp_path: Path) -> None:
    sig = signal.Signals[how.split(",")[0]]
    out, log = tmp_path / "run", tmp_path / "console.log"
    with _run(_config(tmp_path, LONG_S), out, log, ignore_sigint="ignored" in how) as proc:
        _wait_stepping(proc, out, log)
        nodes = _nodes_of(proc.pid)
        assert len(nodes) == len(NODE_EXECUTABLES), f"expected one process per node, found {nodes}"
        proc.send_signal(sig)
        code = proc.wait(timeout=WAIT_S)
        left = _wait_gone(proc.pid)
        console = log.read_text()
        assert not left, f"node processes still running after {sig.name} of ftc_arm run: {left}\n{console[-3000:]}"
        assert code == -signal.SIGKILL if sig == signal.SIGKILL else code == 128 + sig, console[-3000:]
        assert (out / "bag" / "metadata.yaml").exists(), f"the recorder did not close the bag:\n{console[-3000:]}"
        info = json.loads((out / "run.json").read_text())
        assert info["controller"] == "ftc"
        if sig != signal.SIGKILL:
            assert info["status"] == "interrupted" and info["reason"] == f"stopped by {sig.name}"
            assert f"stopped by {sig.name}" in console and str(out) in console
        else:  # killed: nobody could update it, and it says so
            assert info["status"] == "running"


@pytest.mark.parametrize("layout", [[], ["--composed"]], ids=["separate", "composed"])
def test_a_second_run_on_the_same_domain_and_namespace_is_refused(tmp_path: Path, layout: list[str]) -> None:
    config = _config(tmp_path, LONG_S)
    with _run(config, tmp_path / "first", tmp_path / "first.log") as first:
        _wait_stepping(first, tmp_path / "first", tmp_path / "first.log")
        second = subprocess.run([executable("ftc_arm"), "run", "--config", str(config), "--out",
                                 str(tmp_path / "second"), *layout], capture_output=True, text=True,
                                timeout=WAIT_S, start_new_session=True)
        assert second.returncode == 2, second.stderr
        error = [line for line in second.stderr.splitlines() if "error:" in line]
        assert len(error) == 1, second.stderr
        assert " already runs " in error[0], f"refused for another reason than the other graph:\n{second.stderr}"
        named = set(re.findall(r"(/\w+)[,:]", error[0].split(" already runs ", 1)[1].split(": a second", 1)[0] + ":"))
        ours = {f"/{name}" for name in NODE_EXECUTABLES} | {"/ftc_arm_run"}
        assert named and named <= ours, error[0]  # the other graph's nodes, as discovery had found them
        domain = int(os.environ["ROS_DOMAIN_ID"])
        assert f"ROS_DOMAIN_ID {domain}" in error[0]
        suggested = re.search(r"--domain-id (\d+)", error[0])
        assert suggested is not None and int(suggested.group(1)) != domain, error[0]
        assert not (tmp_path / "second" / "bag").exists(), "the refused run started a recorder"
        assert first.poll() is None, "the first run did not survive the refused second one"


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 300 KiB tmpfs: a recording fills it within the first simulated second."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root")
    where = tmp_path / "small"
    where.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(where)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


@pytest.mark.parametrize("layout", [[], ["--composed"]], ids=["separate", "composed"])
def test_a_full_disk_stops_the_run_loudly_and_keeps_what_was_flushed(small_disk: Path, tmp_path: Path,
                                                                     layout: list[str]) -> None:
    from ftc_arm_ros.analysis.bag import read_bag
    from ftc_arm_ros.analysis.recover import recover_bag

    out, log = small_disk / "run", tmp_path / "console.log"
    with _run(_config(tmp_path, 4.0), out, log, *layout) as proc:
        code = proc.wait(timeout=WAIT_S * 2)
        left = _wait_gone(proc.pid)
    console = log.read_text()
    assert not left, f"node processes left running: {left}"
    assert code != 0, f"ftc_arm run reported success on a full disk:\n{console[-3000:]}"
    assert "Traceback" not in console, console[-3000:]
    assert "No space left on device" in console, console[-3000:]
    # how far the bag is good: up to its last flush, or nothing if the disk filled before the first one
    # (a composed run on a loaded host wrote more than the 300 kB before its first flush)
    good = re.search(r"the bag holds every message up to sim t = ([0-9.]+) s|nothing was flushed to it", console)
    assert good is not None, console[-3000:]
    reason = re.search(r"recording to \S+ failed: .*nothing more is recorded", console)
    assert reason is not None, console[-3000:]
    assert console.count(reason[0]) == 1 and console.count("nothing more is recorded") == 1, console[-3000:]
    assert f"what was recorded is kept in {out / 'bag'}" in console, console[-3000:]
    # the run stopped: it did not carry on to the end of the 4-s scenario (the bring-up prints a
    # progress line on its first pass through the loop, so there is always one to read)
    sims = [float(s) for s in re.findall(r"sim t = +([0-9.]+) / 4 s", console)]
    assert sims, f"no progress line:\n{console[-3000:]}"
    assert max(sims) < 4.0, console[-3000:]
    if good.group(1) is None:
        return  # nothing was flushed: nothing to recover
    copy = tmp_path / "bag"
    shutil.copytree(out / "bag", copy)
    data = read_bag(recover_bag(copy).recovered, required=["joint_states"])  # the fault came later
    assert data.joint_states.t_ns[-1] * 1e-9 >= float(good.group(1)) - 1e-9


def test_a_recorder_on_its_own_that_cannot_write_says_so_and_exits_3(small_disk: Path, context: Any) -> None:
    """As ``ros2 run`` starts it: the failure on its console at once, and a non-zero exit."""
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from ftc_arm_ros import topics

    from .test_bag_recorder import PUB_QOS, clock_msg, joint_msg, q_of, run_recorder, stamp_ns, stop

    proc = run_recorder("-p", f"output:={small_disk / 'bag'}", "-p", "storage:=mcap")
    node = Node("full_disk_publisher", context=context)
    clock = node.create_publisher(Clock, topics.CLOCK, PUB_QOS)
    js = node.create_publisher(JointState, topics.JOINT_STATES, PUB_QOS)
    try:
        deadline = time.monotonic() + WAIT_S
        k = 0
        while proc.poll() is None and time.monotonic() < deadline:  # until the disk is full
            if js.get_subscription_count() and clock.get_subscription_count():
                for _ in range(200):
                    clock.publish(clock_msg(stamp_ns(k)))
                    js.publish(joint_msg(stamp_ns(k), q_of(k), [0.0, 0.0], [0.0, 0.0]))
                    k += 1
            time.sleep(0.05)
        out, _ = proc.communicate(timeout=WAIT_S)
    finally:
        stop(proc)
    assert proc.returncode == 3, out[-3000:]
    assert "Traceback" not in out and "Exception in" not in out, out[-3000:]  # no callback raised
    logged = re.findall(r"\[ERROR\] \[[0-9.]+\] \[bag_recorder\]: recording to \S+ failed: .*nothing more is recorded",
                        out)
    assert len(logged) == 1 and out.count("nothing more is recorded") == 1, out[-3000:]  # said once
    exit_line = next(line for line in out.splitlines() if line.startswith("error: "))
    assert "failed:" not in exit_line and "exit 3" in exit_line, out[-3000:]  # and the exit line does not repeat it
    assert "Traceback" not in out
    assert "No space left on device" in out and "nothing more is recorded" in out
    assert re.search(r"the bag holds every message up to sim t = [0-9.]+ s|nothing was flushed to it", out)
