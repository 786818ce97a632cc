"""The gains of the six control laws, as the config loader hands them to :mod:`~ftc_arm_ros.core.laws`.

Frozen records, one per law family, with per-joint tuples (``Joints``) sized by the arm; the
parameter schema (core/params.py) declares their names, bounds and defaults, and
:func:`~ftc_arm_ros.core.config.controller_from` builds them from checked values.
"""

from __future__ import annotations

from dataclasses import dataclass

from .types import Joints


@dataclass(frozen=True)
class CtcGains:
    """Lambda and Ks diagonals of eq. (8) and (11)."""

    lam: Joints
    ks: Joints


@dataclass(frozen=True)
class AdaptationGains:
    """Gamma diagonal, projection interval and start value of alpha_hat (eq. 13-14)."""

    gamma: Joints
    bounds: tuple[float, float] = (0.1, 1.0)
    initial: Joints = (1.0, 1.0)


@dataclass(frozen=True)
class PidGains:
    """Diagonal PID gains: N m/rad, N m/(rad s), N m s/rad."""

    kp: Joints
    ki: Joints
    kd: Joints


@dataclass(frozen=True)
class MracGains:
    """Reference-model bandwidth, adaptation gain and projection limit of MRAC-PID."""

    lam: Joints
    gamma: Joints
    theta_max: float
    model_frequency: float


@dataclass(frozen=True)
class FtsmcGains:
    """Surface slope, reaching gains, terminal power and boundary layer of FTSMC-FC."""

    lam: Joints
    k1: Joints
    k2: Joints
    power: float
    boundary: float


@dataclass(frozen=True)
class RlsGains:
    """The least-squares estimate's settings and the integral gain of ``ftc_rls``."""

    bandwidth: float = 300.0
    """rad/s of the low-pass on both sides of the torque balance."""
    weight: float = 1.0
    """Weight of one second of prediction error against the start covariance, 1/(N m)^2/s."""
    forgetting_time: float = 2.0
    """s: the fit's memory between changes."""
    bias_variance: float = 1.0
    """Start (and reset) variance of b_hat, (N m)^2; 0 fits alpha alone."""
    reset_ratio: float = 0.05
    reset_floor: float = 0.05
    reset_steps: int = 2
    integral_gain: Joints = (10000.0, 1000.0)
    """K_I of d_hat_dot = K_I s per joint, N m s/rad per s."""


DEFAULT_PID = PidGains((400.0, 400.0), (800.0, 800.0), (10.0, 10.0))  # the schema's defaults (within its bounds)
DEFAULT_MRAC = MracGains((5.0, 5.0), (1.0, 1.0), 10.0, 20.0)
DEFAULT_FTSMC = FtsmcGains((5.0, 5.0), (10.0, 10.0), (10.0, 10.0), 0.5, 0.01)
DEFAULT_RLS = RlsGains()
