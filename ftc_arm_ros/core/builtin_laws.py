"""The package's own eight laws as plugins: their parameters, their builders and their declared gains.

They are registered through the entry-point group ``ftc_arm_ros.laws`` in setup.py, as another
package's law is (:mod:`~ftc_arm_ros.core.registry`); nothing else in the package names them.
Their implementations (:mod:`~ftc_arm_ros.core.laws`, numba kernels) are imported only when a
law is built, so listing the laws or declaring a node's parameters compiles nothing.

Parameters shared by several laws (``lambda``, ``ks``, the PID gains) are one spec each, listed
by every law that reads it; the registry declares a shared spec once.

Effective gains (docs/comparison.md): the linear feedback per joint about the healthy arm at
rest, with M_ii = the model's inertia at q(0). Computed torque M (qddot_d - Lambda edot) - Ks s
has stiffness Ks Lambda and damping Ks + Lambda M_ii; an integral d_hat = K_I int s dt adds
K_I to the stiffness (int edot = e) and K_I Lambda of integral action.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from .lawplugin import BuildLaw, EffectiveGains, LawPlugin
from .params import GAIN_BOUNDS, ParamSpec, joints_param, pair_param
from .types import Joints

if TYPE_CHECKING:
    from .arms import Arm
    from .law_config import ControllerConfig
    from .laws import BatchLaw

LAMBDA = joints_param("lambda", (1.0, 1.0), "Diagonal of Lambda in s = edot + Lambda e (eq. 8), 1/s; at most 400: "
      f"the sampled ftc loop diverges from 827 at dt = 1 ms ({GAIN_BOUNDS})",
      low=0.0, low_open=True, high=400.0)

KS = joints_param("ks", (1.0, 1.0), "Diagonal of Ks, the robust gain of eq. (11), N m s/rad; at most 10: "
      f"dt ks (M^-1)_22 < 2 - dt lambda puts the sampled limit at 23 ({GAIN_BOUNDS})",
      low=0.0, low_open=True, high=10.0)

GAMMA = joints_param("gamma", (1.0, 1.0), "Diagonal of Gamma, the adaptation gain of eq. (14); at most 100: the "
      f"sampled adaptation diverges from 276 on the paper scenario at dt = 1 ms ({GAIN_BOUNDS})",
      low=0.0, low_open=True, high=100.0)

ALPHA_BOUNDS = pair_param("alpha_bounds", (0.1, 1.0), "Projection interval [min, max] of alpha_hat",
      low=0.0, high=1.0, low_open=True)

ALPHA_INITIAL = joints_param("alpha_initial", (1.0, 1.0), "alpha_hat at start", low=0.0, high=1.0, low_open=True,
      required=False)

PID_KP = joints_param("pid_kp", (400.0, 400.0), "PID+FC and MRAC-PID: proportional gain, N m/rad; at most 8000: "
      f"kp < 2 kd / dt is the sampled limit, 16400 for joint 2 ({GAIN_BOUNDS})",
      low=0.0, high=8000.0, required=False)

PID_KI = joints_param("pid_ki", (800.0, 800.0), "PID+FC and MRAC-PID: integral gain, N m/(rad s); at most 15000: "
      f"joint 2 diverges from 38500 (joint 1's own limit is kp kd / M_11, {GAIN_BOUNDS})",
      low=0.0, high=15000.0, required=False)

PID_KD = joints_param("pid_kd", (10.0, 10.0), "PID+FC and MRAC-PID: derivative gain, N m s/rad; at most 11: "
      f"dt kd (M^-1)_22 < 2 puts the sampled limit at 23 ({GAIN_BOUNDS})",
      low=0.0, high=11.0, required=False)

MRAC_GAMMA = joints_param("mrac_gamma", (1.0, 1.0), "MRAC-PID: adaptation gain of theta; at most 300, the shipped "
      f"value: MRAC-PID diverges from 386 ({GAIN_BOUNDS})",
      low=0.0, high=300.0, required=False)

MRAC_THETA_MAX = ParamSpec("mrac_theta_max", "double", 10.0,
          "MRAC-PID: upper projection bound of theta (1/theta is the implied effectiveness)",
          low=1.0, required=False)

MRAC_MODEL_FREQUENCY = ParamSpec("mrac_model_frequency", "double", 20.0,
          "MRAC-PID: natural frequency of the critically damped reference model, rad/s; at most "
          f"350: its semi-implicit Euler step is stable for w dt < 0.83 ({GAIN_BOUNDS})",
          low=0.0, low_open=True, high=350.0, required=False)

SMC_LAMBDA = joints_param("smc_lambda", (5.0, 5.0),
                          "FTSMC-FC: slope of the sliding surface sigma = edot + Lambda e, 1/s; "
      f"at most 500: (smc_lambda + smc_k1) dt < 2 is the sampled limit ({GAIN_BOUNDS})",
      low=0.0, low_open=True, high=500.0, required=False)

SMC_K1 = joints_param("smc_k1", (10.0, 10.0), "FTSMC-FC: linear reaching gain, 1/s; at most 500: "
      f"(smc_lambda + smc_k1) dt < 2 is the sampled limit ({GAIN_BOUNDS})",
      low=0.0, high=500.0, required=False)

SMC_K2 = joints_param("smc_k2", (10.0, 10.0), "FTSMC-FC: terminal (power) reaching gain; at most 500: its chattering "
      f"passes arm_plant's max_command of 1000 N m from 1231 ({GAIN_BOUNDS})",
      low=0.0, high=500.0, required=False)

SMC_POWER = ParamSpec("smc_power", "double", 0.5, "FTSMC-FC: terminal power rho of |sigma|^rho",
          low=0.0, high=1.0, low_open=True, high_open=True, required=False)

SMC_BOUNDARY = ParamSpec("smc_boundary", "double", 0.01, "FTSMC-FC: boundary layer phi of sat(sigma / phi), rad/s",
          low=0.0, low_open=True, required=False)

RLS_BANDWIDTH = ParamSpec("rls_bandwidth", "double", 300.0,
          "ftc_rls: bandwidth of the low-pass on both sides of the torque balance, rad/s",
          low=0.0, low_open=True, high=1.0e4, required=False)

RLS_WEIGHT = ParamSpec("rls_weight", "double", 1.0,
          "ftc_rls: weight of one second of prediction error in the fit against its start covariance "
          "diag(gamma, rls_bias_variance), 1/((N m)^2 s); at most 50: from about 95 the fit of [alpha, b] "
          "is ill-conditioned and a healthy alpha_hat_1 drifts below alpha_warn, from about 1e24 the "
          "covariance update loses its precision and the run stops in its first steps (docs/estimator.md)",
          low=1e-6, high=50.0, required=False)

RLS_FORGETTING_TIME = ParamSpec("rls_forgetting_time", "double", 2.0,
          "ftc_rls: memory of the fit between changes (exponential forgetting), s",
          low=0.01, required=False)

RLS_BIAS_VARIANCE = ParamSpec("rls_bias_variance", "double", 1.0,
          "ftc_rls: start and reset variance of the fitted additive torque b, (N m)^2 (0 = fit alpha alone); "
          "the start variance of alpha_hat is gamma",
          low=0.0, required=False)

RLS_RESET_RATIO = ParamSpec("rls_reset_ratio", "double", 0.05,
          "ftc_rls: the fit's covariance is reset when its prediction error exceeds this fraction of "
          "the command (plus rls_reset_floor)",
          low=0.0, high=1.0, low_open=True, high_open=True, required=False)

RLS_RESET_FLOOR = ParamSpec("rls_reset_floor", "double", 0.05,
          "ftc_rls: prediction error in N m that never resets the fit (disturbance, noise)",
          low=0.0, required=False)

RLS_RESET_STEPS = ParamSpec("rls_reset_steps", "integer", 2,
          "ftc_rls: consecutive samples beyond the reset threshold before a reset",
          low=1.0, high=1000.0, required=False)

INTEGRAL_GAIN = joints_param("integral_gain", (10000.0, 1000.0),
      "ftc_rls, ctc_i, ftc_i: K_I of the disturbance estimate d_hat_dot = K_I s per joint, N m/rad; at most 10000: "
      f"joint 2's sampled integral loop diverges from about 25000 on the paper scenario at dt = 1 ms "
      f"({GAIN_BOUNDS})",
      low=0.0, high=10000.0, required=False)


def _zero(n: int) -> Joints:
    return (0.0,) * n


def computed_torque_gains(c: ControllerConfig, inertia: Joints, note: str = "") -> EffectiveGains:
    """Eq. (10-11)'s computed torque with ``c``'s Lambda and Ks: stiffness Ks Lambda, damping Ks + Lambda M_ii.

    No integral. Every law built on it declares these (ctc, ftc; a plugin such as examples/ftc_sigma,
    through :mod:`ftc_arm_ros.plugin`), plus what it adds.
    """
    lam, ks = c.gains.lam, c.gains.ks
    return EffectiveGains(tuple(k * g for k, g in zip(ks, lam, strict=True)),
                          tuple(k + g * m for k, g, m in zip(ks, lam, inertia, strict=True)), _zero(len(inertia)),
                          note)


def _ftc_declared(c: ControllerConfig, inertia: Joints) -> EffectiveGains:
    return computed_torque_gains(c, inertia, "plus the adaptation of alpha_hat, which rescales the whole command")


def _integral_declared(c: ControllerConfig, inertia: Joints, note: str) -> EffectiveGains:
    ctc = computed_torque_gains(c, inertia)
    ki, lam = c.rls.integral_gain, c.gains.lam
    return EffectiveGains(tuple(k + i for k, i in zip(ctc.stiffness, ki, strict=True)), ctc.damping,
                          tuple(i * g for i, g in zip(ki, lam, strict=True)), note)


def _pid_declared(c: ControllerConfig, inertia: Joints) -> EffectiveGains:
    return EffectiveGains(c.pid.kp, c.pid.kd, c.pid.ki, "divided by the known alpha from the fault on")


def _mrac_declared(c: ControllerConfig, inertia: Joints) -> EffectiveGains:
    return EffectiveGains(c.pid.kp, c.pid.kd, c.pid.ki,
                          f"at theta = 1; the adaptive gain theta scales all three by up to {c.mrac.theta_max:g}")


def _ftsmc_declared(c: ControllerConfig, inertia: Joints) -> EffectiveGains:
    f = c.ftsmc
    return EffectiveGains(tuple(m * k * g for m, k, g in zip(inertia, f.k1, f.lam, strict=True)),
                          tuple(m * (g + k) for m, k, g in zip(inertia, f.k1, f.lam, strict=True)),
                          _zero(len(inertia)),
                          "linear part only: the terminal term K2 |sigma|^rho is steeper inside its boundary layer")


def _build(name: str) -> BuildLaw:
    """The builder of the package's law ``name``, importing the implementations on first use."""

    def build(configs: Sequence[ControllerConfig], model: Arm) -> BatchLaw:
        from .laws import LAWS

        return LAWS[name](configs, model)

    return build


CTC_PARAMS = (LAMBDA, KS)
FTC_PARAMS = (LAMBDA, KS, GAMMA, ALPHA_BOUNDS, ALPHA_INITIAL)
PID_PARAMS = (PID_KP, PID_KI, PID_KD)
RLS_PARAMS = (RLS_BANDWIDTH, RLS_WEIGHT, RLS_FORGETTING_TIME, RLS_BIAS_VARIANCE, RLS_RESET_RATIO, RLS_RESET_FLOOR,
              RLS_RESET_STEPS, INTEGRAL_GAIN)

FTC = LawPlugin("ftc", "the paper's adaptive FTC (eq. 7-14): computed torque over alpha_hat, adapted by eq. 14",
                FTC_PARAMS, _build("ftc"), _ftc_declared, estimates=True)
CTC = LawPlugin("ctc", "computed-torque control with a robust term (eq. 7-12, 17), no FTC: the paper's baseline",
                CTC_PARAMS, _build("ctc"), computed_torque_gains)
PID_FC = LawPlugin("pid_fc", "PID+FC: decentralised PID divided by the known post-fault alpha",
                   PID_PARAMS, _build("pid_fc"), _pid_declared)
MRAC_PID = LawPlugin("mrac_pid", "MRAC-PID: the PID with an adaptive gain that follows a reference model",
                     (LAMBDA, *PID_PARAMS, MRAC_GAMMA, MRAC_THETA_MAX, MRAC_MODEL_FREQUENCY), _build("mrac_pid"),
                     _mrac_declared)
FTSMC_FC = LawPlugin("ftsmc_fc", "FTSMC-FC: fast terminal sliding mode with the known fault compensated",
                     (SMC_LAMBDA, SMC_K1, SMC_K2, SMC_POWER, SMC_BOUNDARY), _build("ftsmc_fc"), _ftsmc_declared)
FTC_RLS = LawPlugin("ftc_rls", "FTC with a least-squares alpha_hat (covariance resetting) and an integral "
                    "disturbance estimate", (*FTC_PARAMS, *RLS_PARAMS), _build("ftc_rls"),
                    lambda c, m: _integral_declared(c, m, "plus the least-squares fit of alpha_hat"), estimates=True)
CTC_I = LawPlugin("ctc_i", "ctc plus ftc_rls's integral disturbance estimate (integral_gain): the baseline that "
                  "shows the integral's share of ftc_rls's gain", (*CTC_PARAMS, INTEGRAL_GAIN), _build("ctc_i"),
                  lambda c, m: _integral_declared(c, m, ""))
FTC_I = LawPlugin("ftc_i", "ftc plus ftc_rls's integral disturbance estimate (integral_gain): ftc_rls with "
                  "eq. 14's alpha_hat in place of the least-squares fit", (*FTC_PARAMS, INTEGRAL_GAIN),
                  _build("ftc_i"), lambda c, m: _integral_declared(c, m, "plus the adaptation of alpha_hat"),
                  estimates=True)

BUILTINS: tuple[LawPlugin, ...] = (FTC, CTC, PID_FC, MRAC_PID, FTSMC_FC, FTC_RLS, CTC_I, FTC_I)
"""In :data:`~ftc_arm_ros.core.params.CONTROLLER_NAMES` order (setup.py registers each by that name)."""
