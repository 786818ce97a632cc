"""Checkpoints: the record format, and laws and noise that continue exactly from a snapshot."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ftc_arm_ros.core import checkpoint
from ftc_arm_ros.core.arms import analytic_arm, rk4_step
from ftc_arm_ros.core.errors import CheckpointError
from ftc_arm_ros.core.faults import Disturbance, DisturbanceParams
from ftc_arm_ros.core.params import CONTROLLER_NAMES
from ftc_arm_ros.core.simulation import make_controller
from ftc_arm_ros.core.stamps import to_ns

from .conftest import scenario_with

pytestmark = pytest.mark.unit


def test_a_record_reads_back_exactly_and_a_shorter_one_hides_the_stale_tail(tmp_path: Path) -> None:
    path = tmp_path / "node.ckpt"
    writer = checkpoint.CheckpointWriter(path, "arm_plant", "abc")
    long_state = {"x": [0.1 + 0.2, math.pi, 1e-300, -0.0], "k": 2**70, "note": "é" * 50}
    writer.save(lambda: long_state)
    assert checkpoint.load(path) == checkpoint.Snapshot("arm_plant", "abc", False, long_state)
    writer.save(lambda: {"k": 1})  # shorter: the file still holds the old bytes after it
    assert path.stat().st_size > len(checkpoint.encode(checkpoint.Snapshot("arm_plant", "abc", False, {"k": 1})))
    assert checkpoint.load(path) == checkpoint.Snapshot("arm_plant", "abc", False, {"k": 1})
    assert checkpoint.resumable(path, "arm_plant", "abc") is not None  # open: its writer did not close it
    writer.close(lambda: {"k": 2})
    snap = checkpoint.load(path)
    assert snap is not None and snap.closed and snap.state == {"k": 2}
    assert path.stat().st_size == len(checkpoint.encode(snap))  # closed files carry no stale tail
    assert checkpoint.resumable(path, "arm_plant", "abc") is None  # closed: the next start is fresh


def test_the_per_step_doubles_read_back_exactly_and_the_json_part_follows_its_key(tmp_path: Path) -> None:
    path = tmp_path / "node.ckpt"
    writer = checkpoint.CheckpointWriter(path, "arm_plant", "")
    seldom = {"alpha": [0.5, 0.7]}
    writer.save(lambda: seldom, (0.1 + 0.2, math.pi, -0.0, 5e-324, 1e308), key=1)
    snap = checkpoint.load(path)
    assert snap is not None and snap.state == seldom
    assert snap.hot == (0.1 + 0.2, math.pi, -0.0, 5e-324, 1e308) and math.copysign(1.0, snap.hot[2]) < 0
    writer.save(lambda: {"not": "asked for"}, (1.0,), key=1)  # the same key: only the doubles change
    assert checkpoint.load(path) == checkpoint.Snapshot("arm_plant", "", False, seldom, (1.0,))
    writer.save(lambda: {"alpha": [1.0, 1.0]}, (2.0,), key=2)  # a new key: built and encoded again
    assert checkpoint.load(path) == checkpoint.Snapshot("arm_plant", "", False, {"alpha": [1.0, 1.0]}, (2.0,))


def test_no_file_or_an_empty_one_means_a_fresh_start(tmp_path: Path) -> None:
    assert checkpoint.resumable(tmp_path / "missing.ckpt", "arm_plant", "") is None
    (tmp_path / "empty.ckpt").write_bytes(b"")
    assert checkpoint.resumable(tmp_path / "empty.ckpt", "arm_plant", "") is None


def test_an_open_checkpoint_of_another_node_or_configuration_is_refused_with_the_way_out(tmp_path: Path) -> None:
    path = tmp_path / "node.ckpt"
    checkpoint.CheckpointWriter(path, "arm_plant", "abc").save(lambda: {"k": 1})
    with pytest.raises(CheckpointError, match="written by arm_plant, not ftc_controller"):
        checkpoint.resumable(path, "ftc_controller", "abc")
    with pytest.raises(CheckpointError, match=r"another configuration .*resume: 0") as exc:
        checkpoint.resumable(path, "arm_plant", "xyz")
    assert str(path) in str(exc.value)


@pytest.mark.parametrize("damage", ["flip", "truncate", "magic", "short"])
def test_damaged_records_are_refused_naming_the_file(tmp_path: Path, damage: str) -> None:
    path = tmp_path / "node.ckpt"
    checkpoint.CheckpointWriter(path, "arm_plant", "").save(lambda: {"x": [1.0, 2.0, 3.0]})
    raw = bytearray(path.read_bytes())
    if damage == "flip":
        raw[-3] ^= 0x01
    elif damage == "truncate":
        raw = raw[:-4]
    elif damage == "magic":
        raw[0:4] = b"JUNK"
    else:
        raw = raw[:5]
    path.write_bytes(bytes(raw))
    with pytest.raises(CheckpointError, match=str(path)):
        checkpoint.load(path)


def test_a_record_cannot_hold_what_json_cannot_restore_exactly(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        checkpoint.CheckpointWriter(tmp_path / "n.ckpt", "arm_plant", "").save(lambda: {"x": math.nan})


def _closed_loop(name: str, steps: int, split: int | None) -> list[tuple[float, ...]]:
    """Commands of ``name`` on the faulty arm; with ``split``, the law is replaced at that step by a
    fresh one restored from its snapshot taken apart as a checkpoint stores it (what a restarted
    controller does): the shape through JSON, the numbers through a record's doubles."""
    sc = scenario_with(fault_injector__fault_time=0.3, ftc_controller__controller=name)
    model = analytic_arm(sc.plant.arm)
    law = make_controller(sc.controller)
    law.know_fault(sc.fault)
    x = sc.plant.initial_state
    dt = sc.plant.dt
    out = []
    for k in range(steps):
        if k == split:
            shape, numbers = checkpoint.flatten(law.snapshot())
            record = checkpoint.decode(checkpoint.encode(checkpoint.Snapshot(
                "ftc_controller", "", False, {"shape": [list(s) for s in shape]}, tuple(numbers))), "test")
            saved, rest = checkpoint.unflatten([(str(a), int(b)) for a, b in record.state["shape"]],
                                               list(record.hot))
            assert rest == []
            law = make_controller(sc.controller)
            law.know_fault(sc.fault)
            law.restore(saved)
        t = k * dt
        u = law.command(t, x, sc.trajectory.sample(t))
        out.append(u)
        tau = np.array([sc.fault.alpha(to_ns(t))]) * np.array([u])  # eq. (5), no disturbance, no limit
        q, v = rk4_step(model, np.array([x[:2]]), np.array([x[2:]]), tau, dt)
        x = (*q[0].tolist(), *v[0].tolist())
    return out


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_a_law_restored_from_its_snapshot_continues_as_if_uninterrupted(name: str) -> None:
    # split after the fault (0.3 s), while the adaptive laws are still adapting
    assert _closed_loop(name, 800, split=450) == _closed_loop(name, 800, split=None)


def test_a_snapshot_of_one_law_does_not_restore_another() -> None:
    sc = scenario_with()
    ftc = make_controller(sc.controller, "ftc")
    with pytest.raises(CheckpointError, match="expected"):
        make_controller(sc.controller, "mrac_pid").restore(ftc.snapshot())


def _taken(d: Disturbance, t: float) -> tuple[float, ...]:
    """The disturbance of a step the plant takes (a taken step uses its draw up)."""
    out = d.at(t)
    d.commit()
    return out


def test_the_disturbance_noise_continues_from_its_snapshot() -> None:
    params = DisturbanceParams(amplitude=(1.0, 2.0), frequency=(3.0, 1.0), noise_std=(0.5, 0.2), seed=7)
    whole = Disturbance(params)
    expected = [_taken(whole, k * 1e-3) for k in range(100)]
    first = Disturbance(params)
    got = [_taken(first, k * 1e-3) for k in range(60)]
    first.at(60e-3)  # a step asked for and then refused: its draw is pending, and kept
    resumed = Disturbance(params)
    resumed.restore(json.loads(json.dumps(first.snapshot())))
    got += [_taken(resumed, k * 1e-3) for k in range(60, 100)]
    assert got == expected
    fresh = Disturbance(params)
    assert not np.allclose(got[60:], [_taken(fresh, k * 1e-3) for k in range(60, 100)])


def test_a_refused_step_retries_with_the_same_noise() -> None:
    params = DisturbanceParams(noise_std=(0.5, 0.2), seed=3)
    d = Disturbance(params)
    first = d.at(0.0)
    assert d.at(0.0) == first  # asked again before it was taken: the same draw
    d.commit()
    assert d.at(1e-3) != first


