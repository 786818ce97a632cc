"""The scenario on the pure core: the reference every ROS run must agree with.

Step k (t_k = k dt, k = 0..N): the controller sees the measured state y_k (the true x_k
plus the sensor noise, if any) and the reference at t_k and returns u_k; the plant
(:class:`ftc_arm_ros.core.plant.Plant`) applies tau_k = sat(diag(alpha(t_k)) u_k + b(t_k) +
d(t_k)) over [t_k, t_k+1] while RK4 integrates. Sample N (t = duration) is controlled and
recorded but not integrated further, so a trace has N + 1 rows. Metrics use the true state.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .arm import ArmModel
from .comparison import FtsmcFcController, MracPidController, PidFcController
from .config import ControllerConfig, Scenario
from .controllers import ControlLaw, CtcController, FtcController
from .errors import ConfigError, SimulationError
from .faults import Disturbance
from .metrics import report
from .params import CONTROLLER_NAMES
from .plant import Plant, SensorNoise, saturate
from .rls_ftc import RlsFtcController
from .types import FloatArray

if TYPE_CHECKING:  # the detector loads on first use: a plain simulate() does not need it
    from .detector import DetectionMetrics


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
    q_measured: FloatArray
    """What the controller saw (equal to ``q`` without sensor noise)."""
    qdot_measured: FloatArray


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
    if chosen == "ftc_rls":
        return RlsFtcController(model, config.gains, config.adaptation, config.rls, config.torque_limit)
    raise ConfigError(f"controller: unknown name {chosen!r}; expected one of {', '.join(CONTROLLER_NAMES)}")


def applied_torque(
    alpha: tuple[float, float], u: tuple[float, float], d: tuple[float, float], limit: tuple[float, float]
) -> tuple[float, float]:
    """Tau = sat(diag(alpha) u + d) (eq. 5) of a healthy or effectiveness-faulted actuator, for checks."""
    return saturate(alpha[0] * u[0] + d[0], limit[0]), saturate(alpha[1] * u[1] + d[1], limit[1])


def make_plant(scenario: Scenario) -> Plant:
    """The scenario's arm at its initial state, with its fault timeline and disturbance."""
    c = scenario.plant
    return Plant(ArmModel(c.arm), c.dt, c.torque_limit, Disturbance(c.disturbance), scenario.fault,
                 c.initial_state, c.max_command)


def simulate(scenario: Scenario, controller: str | None = None) -> SimulationResult:
    """Run the scenario with the named controller (default: the config's)."""
    dt = scenario.plant.dt
    ctrl = make_controller(scenario.controller, controller)
    ctrl.know_fault(scenario.fault)  # the FC laws assume the scheduled fault known (Table 3)
    plant = make_plant(scenario)
    sensor = SensorNoise(scenario.plant.sensor_noise)
    reference = scenario.trajectory.sample
    n = scenario.steps
    rows: list[tuple[float, ...]] = []
    append = rows.append
    start = time.perf_counter()
    k = 0
    problem = ""
    unsafe: str | None = None
    limit = plant.max_command
    measure, command, step = sensor.measure, ctrl.command, plant.step
    try:
        for k in range(n + 1):
            t = k * dt
            x = plant.x
            y = measure(k, x)
            ref = reference(t)
            u = command(t, y, ref)
            if not (abs(u[0]) <= limit and abs(u[1]) <= limit):  # one test per step; NaN fails it too
                if not (math.isfinite(u[0]) and math.isfinite(u[1])):  # the law ran away with the state
                    problem = f" (command {list(u)})"
                else:  # arm_plant drops it, and sim time stops there
                    unsafe = plant.unsafe(u)
                break
            a = step(u) if k < n else plant.actuation(u)
            if a is None:
                break
            append((t, *x, *ref[:4], *u, *a.tau, *a.alpha, *ctrl.alpha_hat, *y))
    except (ValueError, OverflowError, ZeroDivisionError) as exc:
        problem = f" ({exc})"
    if len(rows) < n + 1:
        if unsafe is not None:
            raise SimulationError(f"{ctrl.name}: the run stopped at t = {k * dt:g} s: the plant refuses its "
                                  f"{unsafe}; last state {plant.x}", at=k * dt, unsafe=True)
        raise SimulationError(f"{ctrl.name}: the state diverged at t = {k * dt:g} s{problem}; last state {plant.x}",
                              at=k * dt)
    elapsed = time.perf_counter() - start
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
        q_measured=data[:, 17:19],
        qdot_measured=data[:, 19:21],
    )
    return SimulationResult(ctrl.name, trace, elapsed)


def result_report(result: SimulationResult, fault_time: float) -> dict[str, Any]:
    """The metrics JSON object of a simulation run (keys: docs/analysis.md)."""
    tr = result.trace
    return report(
        result.controller, tr.t, tr.q, tr.q_ref, tr.qdot, tr.qdot_ref, tr.alpha_hat, tr.alpha,
        fault_time, result.exec_time_s,
    )


def detect_result(result: SimulationResult,
                  scenario: Scenario) -> tuple[tuple[float | None, float | None], DetectionMetrics]:
    """The scenario's detector over the run's trace: each actuator's detection time (s or None).

    Also how they score against the scenario's fault timeline on the run's samples (their
    whole-ns times, computed once for both).
    """
    from .detector import detect_series, detection_metrics

    tr = result.trace
    t_ns = [round(float(t) * 1e9) for t in tr.t]
    detected = detect_series(t_ns, tr.q_measured, tr.qdot_measured, tr.u, ArmModel(scenario.detector.arm),
                             scenario.detector.params, scenario.plant.dt)
    return detected, detection_metrics(detected, scenario.fault, t_ns)


def detection_report(result: SimulationResult, scenario: Scenario) -> dict[str, Any]:
    """The detection keys of the metrics JSON: ``detection_delay_s`` per actuator, ``false_alarm``."""
    return detect_result(result, scenario)[1].report_keys()
