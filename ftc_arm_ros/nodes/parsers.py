"""Checks of incoming message data: finite pairs, effectiveness values, fault timelines."""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..core.errors import ConfigError
from ..core.faults import FaultTimeline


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


def schedule_timeline(label: str, data: Sequence[float]) -> FaultTimeline | str:
    """The fault timeline a /fault_injector/schedule message carries, or why it cannot be one.

    ``label`` is the message's ``layout.dim[0].label`` (the profile; empty: step).
    """
    try:
        return FaultTimeline.from_message(label, data)
    except (ConfigError, ValueError, TypeError) as exc:
        return str(exc)


def profile_label(layout_dims: Sequence[object]) -> str:
    """The profile a schedule message's layout names (its first dimension's label; '' if none)."""
    return str(getattr(layout_dims[0], "label", "")) if layout_dims else ""
