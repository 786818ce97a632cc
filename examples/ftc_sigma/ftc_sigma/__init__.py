"""ftc_sigma: the paper's adaptive FTC with sigma-modification, a law plugin of ftc_arm_ros (docs/your_law.md).

alpha_hat_dot = Gamma (u o s) - sigma Gamma (alpha_hat - 1): eq. (14) with a leakage toward the
healthy alpha_0 = 1 (Ioannou and Sun, Robust Adaptive Control, 1996, ch. 8: leakage). The leakage
bounds alpha_hat's drift where u o s carries disturbance rather than the fault; the price is a
steady bias toward 1, where u o s = sigma (alpha_hat - 1) on average.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from ftc_arm_ros.plugin import ControllerConfig, EffectiveGains, Joints, LawPlugin, computed_torque_gains, joints_param

if TYPE_CHECKING:
    from ftc_arm_ros.plugin import Arm, BatchLaw

SIGMA = joints_param(
    "sigma", (0.01, 0.01), "ftc_sigma: leakage of alpha_hat toward 1, in the units of u s (N m rad/s); sigma gamma "
    "is its rate, 1/s (0: ftc). 0.01: a 2 s time constant at gamma 50, and on the paper run a steady bias "
    "(0.0003, 0.0085) below ftc's own alpha_hat error (0.0021, 0.0107)", low=0.0, required=False)


def _build(configs: Sequence[ControllerConfig], model: Arm) -> BatchLaw:
    from .batch import BatchFtcSigma  # here, not above: listing the laws loads no numba

    return BatchFtcSigma(configs, model)


def _gains(c: ControllerConfig, inertia: Joints) -> EffectiveGains:
    """ftc's: the computed-torque part's stiffness Ks Lambda and damping Ks + Lambda M_ii."""
    return computed_torque_gains(c, inertia, "plus the adaptation of alpha_hat, which rescales the whole command, "
                                 "leaking toward 1")


LAW = LawPlugin("ftc_sigma", "ftc with sigma-modification: eq. 14's alpha_hat leaks toward 1 at the rate sigma gamma",
                (SIGMA,), _build, _gains, estimates=True)
