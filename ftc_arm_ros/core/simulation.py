"""The scenario on the pure core: the reference every ROS run must agree with.

Step k (t_k = k dt, k = 0..N): the controller sees the state x_k and the reference at t_k
and returns u_k; the plant applies tau_k = sat(diag(alpha(t_k)) u_k + d(t_k)) and holds
it over [t_k, t_k+1] while RK4 integrates. Sample N (t = duration) is controlled and
recorded but not integrated further, so a trace has N + 1 rows.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .arm import ArmModel, State
from .comparison import FtsmcFcController, MracPidController, PidFcController
from .config import ControllerConfig, Scenario
from .controllers import ControlLaw, CtcController, FtcController
from .errors import ConfigError, SimulationError
from .faults import Disturbance
from .metrics import report
from .params import CONTROLLER_NAMES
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


@dataclass(frozen=True)
class SimulationResult:
    """A trace with the controller name and the wall time the loop took."""

    controller: str
    trace: Trace
    exec_time_s: float


def make_controller(config: ControllerConfig, name: str | None = None) -> ControlLaw:
    """Build the control law ``name`` (default: the config's) from its configuration."""
    chosen = config.controller if name is None else name
    model = ArmModel(config.arm)
    if chosen == "ctc":
        return CtcController(model, config.gains)
    if chosen == "ftc":
        return FtcController(model, config.gains, config.adaptation, config.torque_limit)
    if chosen == "pid_fc":
        return PidFcController(config.pid)
    if chosen == "mrac_pid":
        return MracPidController(config.pid, config.mrac, config.torque_limit)
    if chosen == "ftsmc_fc":
        return FtsmcFcController(model, config.ftsmc)
    raise ConfigError(f"controller: unknown name {chosen!r}; expected one of {', '.join(CONTROLLER_NAMES)}")


def saturate(x: float, limit: float) -> float:
    """Clip x to [-limit, limit]; a limit of 0 means no limit."""
    if limit <= 0.0:
        return x
    return -limit if x < -limit else limit if x > limit else x


def applied_torque(
    alpha: tuple[float, float], u: tuple[float, float], d: tuple[float, float], limit: tuple[float, float]
) -> tuple[float, float]:
    """Tau = sat(diag(alpha) u + d) (eq. 5): the one formula the core and arm_plant share."""
    return saturate(alpha[0] * u[0] + d[0], limit[0]), saturate(alpha[1] * u[1] + d[1], limit[1])


def simulate(scenario: Scenario, controller: str | None = None) -> SimulationResult:
    """Run the scenario with the named controller (default: the config's)."""
    plant = scenario.plant
    dt = plant.dt
    ctrl = make_controller(scenario.controller, controller)
    ctrl.know_fault(scenario.fault)  # the FC laws assume the scheduled fault known (Table 3)
    model = ArmModel(plant.arm)
    reference = scenario.trajectory.sample
    alpha_of = scenario.fault.alpha
    disturbance = Disturbance(plant.disturbance)
    limit = plant.torque_limit
    n = scenario.steps
    rows: list[tuple[float, ...]] = []
    append = rows.append
    x: State = plant.initial_state
    start = time.perf_counter()
    k = 0
    try:
        for k in range(n + 1):
            t = k * dt
            ref = reference(t)
            u = ctrl.command(t, x, ref)
            alpha = alpha_of(t)
            tau1, tau2 = applied_torque(alpha, u, disturbance.at(t), limit)
            append((t, *x, *ref[:4], *u, tau1, tau2, *alpha, *ctrl.alpha_hat))
            if k < n:
                x = model.rk4_step(x, tau1, tau2, dt)
    except (ValueError, OverflowError, ZeroDivisionError) as exc:
        raise SimulationError(f"{ctrl.name}: the state diverged at t = {k * dt:g} s ({exc}); last state {x}") from exc
    elapsed = time.perf_counter() - start
    if not all(math.isfinite(v) for v in x):
        raise SimulationError(f"{ctrl.name}: the state diverged by t = {n * dt:g} s; last state {x}")
    data = np.array(rows)
    trace = Trace(
        t=data[:, 0],
        q=data[:, 1:3],
        qdot=data[:, 3:5],
        q_ref=data[:, 5:7],
        qdot_ref=data[:, 7:9],
        u=data[:, 9:11],
        tau=data[:, 11:13],
        alpha=data[:, 13:15],
        alpha_hat=data[:, 15:17],
    )
    return SimulationResult(ctrl.name, trace, elapsed)


def result_report(result: SimulationResult, fault_time: float) -> dict[str, Any]:
    """The metrics JSON object of a simulation run (keys: docs/analysis.md)."""
    tr = result.trace
    return report(
        result.controller, tr.t, tr.q, tr.q_ref, tr.qdot, tr.qdot_ref, tr.alpha_hat, tr.alpha,
        fault_time, result.exec_time_s,
    )
