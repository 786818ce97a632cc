"""A run's record, step by step: what the single-run core and the batch engine (one lane) return."""

from __future__ import annotations

from dataclasses import dataclass

from .types import FloatArray


@dataclass(frozen=True)
class Trace:
    """Per-step record of a run; arrays of shape (N + 1,) or (N + 1, 2)."""

    t: FloatArray
    q: FloatArray
    qdot: FloatArray
    q_ref: FloatArray
    qdot_ref: FloatArray
    u: FloatArray
    tau: FloatArray
    alpha: FloatArray
    alpha_hat: FloatArray
    q_measured: FloatArray
    """What the controller saw (equal to ``q`` without sensor noise)."""
    qdot_measured: FloatArray


@dataclass(frozen=True)
class SimulationResult:
    """A trace with the controller name and the wall time the loop took."""

    controller: str
    trace: Trace
    exec_time_s: float
