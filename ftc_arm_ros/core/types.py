"""Type aliases the whole package shares: a pair of per-joint numbers and a float array."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Pair = tuple[float, float]
"""One number per joint (torques, gains, effectiveness values)."""
FloatArray = NDArray[np.float64]
"""A numpy array of float64 (time series, matrices)."""
