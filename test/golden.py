"""Record the core's traces as test data: the reference a rewrite of the core must reproduce.

    python -m test.golden             # writes test/data/golden_traces.npz

Runs the paper scenario (config/paper.yaml) for the six laws under each fault profile of
config/faults/, then ftc with sensor noise and ftc with the controller's model 20 % off.
Every ``STRIDE``-th sample of q, qdot, u, alpha_hat and the applied torque is kept (float64),
with the last sample and, for a run the core stops, the stop time and message.
test/test_golden.py replays each case and compares to 1e-9 relative.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from ftc_arm_ros.core.config import Scenario, load_scenario
from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.faults import PROFILES
from ftc_arm_ros.core.plant import SensorNoiseParams
from ftc_arm_ros.core.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "test" / "data" / "golden_traces.npz"
STRIDE = 20
FIELDS = ("q", "qdot", "u", "alpha_hat", "tau")
NOISE = SensorNoiseParams(position_std=(2e-4, 2e-4), velocity_std=(2e-3, 2e-3), seed=7)
MODEL_SCALE = (1.2, 0.8)
"""The controller's link masses times these: +20 % on link 1, -20 % on link 2."""


RECORDED_LAWS = ("ftc", "ctc", "pid_fc", "mrac_pid", "ftsmc_fc", "ftc_rls")
"""The laws the traces were recorded for, before issue 22 (ctc_i and ftc_i came after it)."""


def cases() -> dict[str, tuple[Scenario, str]]:
    """Name -> (scenario, controller) of every recorded case."""
    out: dict[str, tuple[Scenario, str]] = {}
    for profile in PROFILES:
        scenario = load_scenario(ROOT / "config" / "faults" / f"{profile}.yaml")
        for law in RECORDED_LAWS:
            out[f"{law}/{profile}"] = (scenario, law)
    paper = load_scenario(ROOT / "config" / "paper.yaml")
    noisy = dataclasses.replace(paper, plant=dataclasses.replace(paper.plant, sensor_noise=NOISE))
    out["ftc/step+noise"] = (noisy, "ftc")
    arm = paper.controller.arm
    wrong = dataclasses.replace(arm, m1=arm.m1 * MODEL_SCALE[0], m2=arm.m2 * MODEL_SCALE[1])
    off = dataclasses.replace(paper, controller=dataclasses.replace(paper.controller, arm=wrong))
    out["ftc/step+model_error"] = (off, "ftc")
    return out


def record(scenario: Scenario, law: str) -> dict[str, np.ndarray]:
    """One case's arrays (or its stop time and message)."""
    try:
        trace = simulate(scenario, law).trace
    except SimulationError as exc:
        return {"stopped_at": np.array(exc.at), "reason": np.array(str(exc))}
    rows = np.r_[np.arange(0, trace.t.size, STRIDE), trace.t.size - 1]
    return {"rows": rows, **{f: np.asarray(getattr(trace, f))[rows] for f in FIELDS}}


def main() -> None:
    """Write every case to OUT."""
    arrays: dict[str, np.ndarray] = {}
    index = {}
    for name, (scenario, law) in cases().items():
        got = record(scenario, law)
        index[name] = sorted(got)
        for key, value in got.items():
            arrays[f"{name}:{key}"] = value
        print(name, "stopped at" if "reason" in got else "rows", got.get("stopped_at", len(got.get("rows", []))))
    arrays["index"] = np.array(json.dumps(index))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(OUT, allow_pickle=False, **arrays)
    print(f"wrote {OUT} ({OUT.stat().st_size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
