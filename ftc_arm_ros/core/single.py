"""One run's control law in plain floats: a law of :mod:`~ftc_arm_ros.core.laws` with one lane.

Why. ``ftc_controller`` answers one state at a time and checkpoints its law; campaigns run
thousands of lanes at once. Both run the same law: this class gives the node's view of it
(tuples in and out, the time since the last sample kept here, the known fault's compensation
looked up on the timeline, the state as JSON-able values) and adds no arithmetic of its own,
so a graph run, an offline run and a campaign lane compute the same floats.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .errors import CheckpointError
from .faults import FaultTimeline
from .law_config import ControllerConfig
from .lawplugin import build_law, guarded_command
from .laws import BatchLaw, Sample
from .registry import get_law
from .stamps import to_ns
from .urdf import lane_arm


def check_law(name: str) -> None:
    """:class:`~ftc_arm_ros.core.lawplugin.PluginError` (a ConfigError) for no installed law, or a broken one.

    Every entry point refuses alike.
    """
    get_law(name)


def _row(values: Sequence[float]) -> np.ndarray:
    return np.array(values, dtype=np.float64).reshape(1, -1)


class SingleLaw:
    """The law ``name`` (default: the config's) for one run of the config's arm."""

    def __init__(self, config: ControllerConfig, name: str | None = None) -> None:
        chosen = config.controller if name is None else name
        check_law(chosen)
        self.name = chosen
        self.config = config
        self._model = lane_arm([config.arm], [config.robot])
        self.n = self._model.n
        self.plugin = get_law(chosen)
        self.law: BatchLaw = build_law(self.plugin, [config], self._model)
        self._last_t: float | None = None
        self._fault: FaultTimeline | None = None
        self._ones = (1.0,) * self.n

    @property
    def alpha_hat(self) -> tuple[float, ...]:
        """The effectiveness the law assumes at its latest sample."""
        return tuple(self.law.alpha_hat[0].tolist())

    @property
    def known_fault(self) -> FaultTimeline | None:
        """The fault schedule the law was told of (None: none)."""
        return self._fault

    def know_fault(self, fault: FaultTimeline | None) -> None:
        """The fault schedule the fault-compensated laws divide by (Table 3 assumes it known)."""
        self._fault = fault

    def command(self, t: float, x: Sequence[float], ref: Sequence[float]) -> tuple[float, ...]:
        """Commanded torques for the measured state ``x`` = (q, qdot) and reference (q_d, qdot_d, qddot_d) at t."""
        n = self.n
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        fault = self._fault
        compensation = self._ones if fault is None or not self.law.KNOWS_FAULT else fault.compensation(to_ns(t))
        rows = np.array((ref[:n], ref[n:2 * n], ref[2 * n:3 * n], compensation), dtype=np.float64)  # one array
        sample = Sample(t, dt, rows[0:1], rows[1:2], rows[2:3], rows[3:4])
        state = _row(x)
        u = guarded_command(self.law, state[:, :n], state[:, n:], sample)
        return tuple(u[0].tolist())

    def reset(self) -> None:
        """Start afresh: the law's initial state and no time base."""
        self.law = build_law(self.plugin, [self.config], self._model)
        self._last_t = None

    def carry_over(self, previous: object) -> None:
        """Continue from ``previous``'s state after a gain change (same law; another law starts afresh)."""
        if isinstance(previous, SingleLaw) and previous.name == self.name and previous.n == self.n:
            self.restore(previous.snapshot())

    def snapshot(self) -> dict[str, Any]:
        """The law's state (its ``STATE`` attributes) and the time base, JSON-able, for a checkpoint."""
        out: dict[str, Any] = {"last_t": self._last_t}
        for name in self.law.STATE:
            value = getattr(self.law, name)
            out[name] = None if value is None else value.ravel().tolist()
        return out

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from a :meth:`snapshot` of the same law; a state of another law or version is refused."""
        expected = {"last_t", *self.law.STATE}
        if set(state) != expected:
            raise CheckpointError(f"{self.name}: checkpoint state has fields {sorted(state)}, expected "
                                  f"{sorted(expected)} (written by another controller or version)")
        values = {name: None if state[name] is None else self._array(state[name], getattr(self.law, name))
                  for name in self.law.STATE}
        for name, value in values.items():
            setattr(self.law, name, value)
        self._last_t = None if state["last_t"] is None else float(state["last_t"])

    def _array(self, values: Sequence[float], like: object) -> np.ndarray:
        dtype = like.dtype if isinstance(like, np.ndarray) else np.float64
        arr = np.array(values, dtype=dtype)
        if arr.size != self.n:
            raise CheckpointError(f"{self.name}: checkpoint state holds {arr.size} values per field, "
                                  f"the arm has {self.n} joints")
        return arr.reshape(1, self.n)

