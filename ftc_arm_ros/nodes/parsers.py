"""Checks of incoming message data: finite pairs, effectiveness values, fault schedule events."""

from __future__ import annotations

import math
from collections.abc import Sequence


def finite_pair(data: Sequence[float]) -> tuple[float, float] | str:
    """Two finite numbers, or the reason they are not."""
    if len(data) != 2:
        return f"expected 2 values, got {len(data)}"
    a, b = float(data[0]), float(data[1])
    if not (math.isfinite(a) and math.isfinite(b)):
        return f"non-finite value in {[a, b]}"
    return a, b


def effectiveness_pair(data: Sequence[float]) -> tuple[float, float] | str:
    """Two actuator effectiveness values, each in (0, 1], or the reason they are not."""
    a = finite_pair(data)
    if isinstance(a, str):
        return a
    if not all(0.0 < v <= 1.0 for v in a):
        return f"alpha {list(a)} outside (0, 1]"
    return a


def schedule_event(data: Sequence[float]) -> tuple[float, tuple[float, float]] | str:
    """A /fault_injector/schedule event ``[t_f, alpha1, alpha2]`` (t_f < 0: none), or why not."""
    if len(data) != 3:
        return f"expected [t, alpha1, alpha2], got {len(data)} values"
    t_f = float(data[0])
    if not math.isfinite(t_f):
        return f"non-finite event time in {list(data)}"
    alpha = effectiveness_pair(data[1:])
    return alpha if isinstance(alpha, str) else (t_f, alpha)
