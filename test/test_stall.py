"""A run whose sim time stops: it ends within a bound, naming the node that stopped answering.

The nodes run as their console scripts on a domain of this test's own; a node is frozen with
SIGSTOP mid-run (alive and on the graph, but answering nothing), which is what a deadlocked or
confused node looks like from outside. The bring-up must not wait for its 600-s limit.
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
from pathlib import Path

import pytest
import yaml

from ftc_arm_ros.graph import GraphError, Progress, isolated_env, run_processes

from .conftest import PAPER_YAML, params, signal_at, spare_domain

pytestmark = pytest.mark.graph


def test_progress_counts_a_stall_from_the_last_step_and_not_after_the_end() -> None:
    progress = Progress(duration=10.0, out=None, stall_s=5.0, start_s=60.0)
    t0 = progress.started_wall
    assert progress.stalled(t0 + 59.0) is None
    assert "no step within 61 s of the start" in (progress.stalled(t0 + 61.0) or "")
    progress.first_wall = progress.last_wall = t0 + 10.0  # the first state, held by the start gates
    progress.first_sim = progress.sim_time = 0.0
    assert progress.stalled(t0 + 59.0) is None
    progress.sim_time = 0.2  # stepping
    assert progress.stalled(t0 + 14.9) is None
    assert progress.stalled(t0 + 15.5) == "sim time stopped at t = 0.200 s: no step for 5.5 s (limit 5 s)"
    progress.finished = True  # the trajectory ended: sim time stops by design
    assert progress.stalled(t0 + 100.0) is None


def test_a_hold_lets_a_respawned_node_start_before_a_stall_counts() -> None:
    progress = Progress(duration=10.0, out=None, stall_s=5.0)
    progress.first_wall = progress.last_wall = time.monotonic() - 10.0
    progress.sim_time = 0.1
    assert progress.stalled(time.monotonic()) is not None
    progress.hold(30.0)
    assert progress.stalled(time.monotonic()) is None
    assert progress.stalled(time.monotonic() + 34.0) is None
    assert progress.stalled(time.monotonic() + 36.0) is not None


@pytest.mark.parametrize(("victim", "index"), [("ftc_controller", 12), ("arm_plant", 13)])
def test_a_frozen_node_ends_the_run_with_its_name(tmp_path: Path, victim: str, index: int) -> None:
    doc = yaml.safe_load(PAPER_YAML.read_text())
    params(doc, "trajectory_generator")["duration"] = 1000.0
    config = tmp_path / f"stall-{victim}.yaml"  # a unique path: it identifies this test's processes
    config.write_text(yaml.safe_dump(doc))
    progress = Progress(duration=1000.0, out=None, stall_s=5.0)
    thread, frozen = signal_at(lambda: progress.sim_time, 1.0, victim, config, signal.SIGSTOP, 120)
    try:
        with pytest.raises(GraphError) as exc:
            run_processes(config, [], progress, tmp_path / "bag", tmp_path / "logs",
                          isolated_env(spare_domain(index)), timeout_s=300)
    finally:
        thread.join()
        for pid in frozen:  # the bring-up resumes and stops them; a leftover must not stay frozen
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
    assert frozen, f"{victim} was never seen running: {exc.value}"
    text = str(exc.value)
    assert "sim time stopped at t = " in text and "(limit 5 s)" in text
    assert f"{victim} stopped answering" in text
    # the run stopped well before its 300-s limit (not a timing figure: the limit is the other message)
    assert "did not finish within" not in text


