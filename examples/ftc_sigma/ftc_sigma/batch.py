"""ftc_sigma's batched law, imported only when the law is built (it loads numba, as BatchFtc does)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from ftc_arm_ros.plugin import Arm, BatchFtc, ControllerConfig, FloatArray, Sample, rows


class BatchFtcSigma(BatchFtc):
    """ftc's sampled eq. (14) (sqrt update, projection, anti-windup: its own kernel) after a leakage step.

    The leakage alpha_hat_dot = -sigma Gamma (alpha_hat - 1) is integrated exactly over the step,
    alpha_hat <- alpha_hat - (1 - exp(-sigma Gamma dt)) (alpha_hat - 1), never past 1 (nor past the
    projection's upper bound, unless alpha_hat already was): stable for any sigma >= 0, and with
    sigma = 0 it subtracts a zero, so the law is ftc to the bit.
    """

    name = "ftc_sigma"

    def __init__(self, configs: Sequence[ControllerConfig], model: Arm) -> None:
        super().__init__(configs, model)
        self.rate = rows([cast("tuple[float, ...]", c.param("sigma")) for c in configs]) * self.gamma  # 1/s

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        """Leak alpha_hat toward 1 over the time since the last sample, then ftc's command (eq. 13-14)."""
        a = self._alpha  # the estimate, updated in place (it is STATE)
        k = -np.expm1(-ref.dt * self.rate)
        np.minimum(a - k * (a - 1.0), np.maximum(a, self.hi), out=a)
        return super().command(q, v, ref)
