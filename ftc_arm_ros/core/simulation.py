"""The scenario on the pure core: the reference every ROS run must agree with.

Step k (t_k = k dt, k = 0..N): the controller sees the measured state y_k (the true x_k
plus the sensor noise, if any) and the reference at t_k and returns u_k; the plant applies
tau_k = sat(diag(alpha(t_k)) u_k + b(t_k) + d(t_k)) over [t_k, t_k+1] while RK4 integrates.
Sample N (t = duration) is controlled and recorded but not integrated further, so a trace has
N + 1 rows. Metrics use the true state.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .arm import ArmModel
from .config import ControllerConfig, Scenario
from .faults import Disturbance
from .metrics import report
from .params import DetectorParams
from .plant import Plant
from .trace import SimulationResult as SimulationResult  # re-exported: the single-run API
from .trace import Trace as Trace
from .urdf import lane_arm

if TYPE_CHECKING:  # the detector and the laws load on first use: importing the core needs neither
    from .detector import DetectionMetrics, TorqueRegressor
    from .single import SingleLaw


def make_controller(config: ControllerConfig, name: str | None = None) -> SingleLaw:
    """The control law ``name`` (default: the config's) for one run, as ``ftc_controller`` steps it."""
    from .single import SingleLaw

    return SingleLaw(config, name)


def make_plant(scenario: Scenario) -> Plant:
    """The scenario's arm at its initial state, with its fault timeline and disturbance: one run's plant."""
    c = scenario.plant
    return Plant(lane_arm([c.arm], [c.robot]), c.dt, c.torque_limit, Disturbance(c.disturbance), scenario.fault,
                 c.initial_state, c.max_command)


def simulate(scenario: Scenario, controller: str | None = None) -> SimulationResult:
    """Run the scenario with the named controller (default: the config's), on any arm.

    The run is one lane of the batch engine (:func:`~ftc_arm_ros.core.batch.simulate_one`): the
    same plant, laws and stops as every campaign run, with the whole trace recorded.
    """
    from .batch import simulate_one

    return simulate_one(scenario, controller)


START_STEPS_S = 0.1
"""s: a stop this early is "in the first steps", where a start away from the reference drives the command.

The start error enters the sliding variable s = edot + Lambda e, which the law's damping
removes in about M_ii / Ks_i (0.06 s on joint 1 of the paper arm): after 0.1 s a stop has
other causes. 0.1 s is also ten /clock periods, so the graph's sim time can tell it."""
START_TOLERANCE = 1e-6
"""rad, rad/s: an initial state this close to the reference's is a start at the reference."""


def _pair(values: tuple[float, ...]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def early_stop_hint(scenario: Scenario, controller: str, stopped_at: float) -> str | None:
    """The likely cause of a run the plant stopped in its first steps, or None.

    The one rule ``ftc_arm sim`` and ``ftc_arm run`` add to their stop message: a stop by
    :data:`START_STEPS_S` of a run whose arm starts away from the reference's initial state
    (arm_plant's initial_positions / initial_velocities against q_d(0) / qdot_d(0)). For
    ``ftc`` the adaptation gain is named: eq. (14) drives alpha_hat with s, which a start
    error makes large at once (config/paper.yaml's gamma = 50 needs qdot(0) = qdot_d(0)).
    """
    if not 0.0 <= stopped_at <= START_STEPS_S:
        return None
    ref = scenario.trajectory.sample(0.0)
    x0 = scenario.plant.initial_state
    off, fix = [], []
    for key, symbol, given, wanted in (("initial_positions", "q_d(0)", x0[:2], ref[:2]),
                                       ("initial_velocities", "qdot_d(0)", x0[2:4], ref[2:4])):
        if any(abs(g - w) > START_TOLERANCE for g, w in zip(given, wanted, strict=True)):
            off.append(f"{key} {_pair(given)} vs {symbol} {_pair(wanted)}")
            fix.append(f"{key}: {_pair(wanted)}")
    if not off:
        return None
    start = f"the arm starting away from the reference's state ({'; '.join(off)})"
    if controller == "ftc":
        cause = f"the adaptation gain gamma = {_pair(scenario.controller.adaptation.gamma)} with {start}"
        remedy = f"start at the reference ({', '.join(fix)} on arm_plant) or lower gamma"
    else:
        cause = f"{controller}'s feedback on {start}"
        remedy = f"start at the reference ({', '.join(fix)} on arm_plant)"
    return f"in its first steps: {cause} drives the command past what the plant accepts; {remedy}"


def result_report(result: SimulationResult, fault_time: float) -> dict[str, Any]:
    """The metrics JSON object of a simulation run (keys: docs/analysis.md)."""
    tr = result.trace
    return report(
        result.controller, tr.t, tr.q, tr.q_ref, tr.qdot, tr.qdot_ref, tr.alpha_hat, tr.alpha,
        fault_time, result.exec_time_s,
    )


def trace_stamps_ns(trace: Trace) -> list[int]:
    """A core run's sample times as the graph stamps them: whole ns, round(t * 1e9)."""
    return [round(float(t) * 1e9) for t in trace.t]


def detect_trace(trace: Trace, nominal: ArmModel | TorqueRegressor, params: DetectorParams, dt: float,
                 t_ns: list[int] | None = None) -> tuple[float | None, ...]:
    """The detector (:func:`~ftc_arm_ros.core.detector.detect_series`) over a core run's measured states.

    ``t_ns``: the trace's :func:`trace_stamps_ns`, when the caller has them already.
    """
    from .detector import detect_series

    stamps = trace_stamps_ns(trace) if t_ns is None else t_ns
    return detect_series(stamps, trace.q_measured, trace.qdot_measured, trace.u, nominal, params, dt)


def detect_result(result: SimulationResult,
                  scenario: Scenario) -> tuple[tuple[float | None, ...], DetectionMetrics]:
    """The scenario's detector over the run's trace: each actuator's detection time (s or None).

    Also how they score against the scenario's fault timeline on the run's samples (their
    whole-ns times, computed once for both).
    """
    from .detector import detection_metrics, nominal_models

    t_ns = trace_stamps_ns(result.trace)
    nominal = nominal_models([scenario.detector.arm], [scenario.detector.robot])
    detected = detect_trace(result.trace, nominal[0] if isinstance(nominal, list) else nominal,
                            scenario.detector.params, scenario.plant.dt, t_ns)
    return detected, detection_metrics(detected, scenario.fault, t_ns)


def detection_report(result: SimulationResult, scenario: Scenario) -> dict[str, Any]:
    """The detection keys of the metrics JSON: ``detection_delay_s`` per actuator, ``false_alarm``."""
    return detect_result(result, scenario)[1].report_keys()
