"""Type aliases the whole package shares: per-joint numbers, a pair and a float array."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Joints = tuple[float, ...]
"""One number per joint of the arm (torques, gains, effectiveness values): n of them for an n-joint arm."""
Pair = tuple[float, float]
"""Two numbers: one per joint of the paper's 2-joint arm (the scalar core), or an interval [min, max]."""
FloatArray = NDArray[np.float64]
"""A numpy array of float64 (time series, matrices)."""
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
"""Whole nanoseconds, indices."""


def as_pair(values: Joints) -> Pair:
    """A per-joint tuple of the paper's 2-joint arm as the scalar core's Pair (the same two floats).

    ValueError for any other number of joints: the scalar core drives the paper's arm only.
    """
    first, second = values
    return first, second
