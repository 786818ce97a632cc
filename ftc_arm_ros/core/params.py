"""The parameter schema of every node: one table that config loading and nodes share.

Each :class:`ParamSpec` says a parameter's type, length, range, default and meaning.
The YAML loader (:mod:`ftc_arm_ros.core.config`) checks files against it and the nodes
declare their ROS parameters from it, so a value refused in one place is refused in the
other with the same words.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from ..topics import NamespaceError, normalize_namespace
from .errors import ConfigError
from .faults import PROFILES

ParamKind = Literal["double", "double_array", "string", "string_array", "integer", "integer_array"]
ParamValue = float | int | str | tuple[float, ...] | tuple[str, ...] | tuple[int, ...]
ArmJoints = int | tuple[str, ...]
"""The arm a per-joint value is for: its joint count n, or its joint names (n of them, named in messages)."""
PAPER_JOINTS = 2
"""The joint count of the paper's arm, which every default is written for."""


def joint_count(joints: ArmJoints) -> int:
    """The joint count of an :data:`ArmJoints`."""
    return joints if isinstance(joints, int) else len(joints)


def _arm_phrase(joints: ArmJoints) -> str:
    """``n = 7`` or ``n = 3: base_yaw, shoulder_pitch, elbow_pitch``: the arm in a message."""
    n = joint_count(joints)
    return f"n = {n}" if isinstance(joints, int) else f"n = {n}: {', '.join(joints)}"


@dataclass(frozen=True)
class ParamSpec:
    """Type, range and meaning of one parameter."""

    name: str
    kind: ParamKind
    default: ParamValue
    description: str
    length: int | None = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    read_only: bool = False
    required: bool = True
    node_names: bool = False
    """string_array only: each element must be a valid ROS node name (relative or absolute)."""
    per_joint: bool = False
    """An array with one value per joint of the arm: n values for an n-joint arm (``length`` is then
    the paper arm's 2, what the default and the nodes have)."""

    def expected_length(self, joints: ArmJoints = PAPER_JOINTS) -> int | None:
        """How many elements an array must have on an arm of ``joints`` (None: any number)."""
        return joint_count(joints) if self.per_joint else self.length

    def allowed(self, joints: ArmJoints = PAPER_JOINTS) -> str:
        """Human-readable description of the accepted values (on an arm of ``joints``)."""
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        length = self.expected_length(joints)
        what = {
            "double": "a number",
            "double_array": f"a list of {length} numbers" if length else "a list of numbers",
            "string": "a string",
            "string_array": "a list of node names" if self.node_names else "a list of strings",
            "integer": "an integer",
            "integer_array": f"a list of {length} integers" if length else "a list of integers",
        }[self.kind]
        bounds = []
        if self.low is not None:
            bounds.append(("> " if self.low_open else ">= ") + f"{self.low:g}")
        if self.high is not None:
            bounds.append(("< " if self.high_open else "<= ") + f"{self.high:g}")
        if bounds:
            what += (" each " if self.kind.endswith("_array") else " ") + " and ".join(bounds)
        if self.per_joint:
            what += ", one per joint of the arm"
            if not isinstance(joints, int):
                what += f" ({len(joints)} joints: {', '.join(joints)})"
        return what


def joint_default(spec: ParamSpec, joints: ArmJoints = PAPER_JOINTS, where: str = "") -> ParamValue:
    """The value of a parameter left unset, on an arm of ``joints``.

    Every default is written for the paper's 2-joint arm. On another arm a per-joint default
    whose elements are all equal stands for any n (``[5, 5]`` is ``[5] * n``); one whose
    elements differ (``integral_gain`` [10000, 1000]) cannot be guessed and is refused:
    :class:`ConfigError` naming ``where`` + the key, the default and n.
    """
    n = joint_count(joints)
    default = spec.default
    if not spec.per_joint or n == PAPER_JOINTS:
        return default
    assert isinstance(default, tuple)
    if len(set(default)) == 1:
        return (default[0],) * n  # type: ignore[return-value]
    raise ConfigError(f"{where}{spec.name}: the default {list(default)} is for the paper's 2-joint arm; "
                      f"set one value per joint ({_arm_phrase(joints)})")


def _in_range(spec: ParamSpec, x: float) -> bool:
    if not math.isfinite(x):
        return False
    if spec.low is not None and (x <= spec.low if spec.low_open else x < spec.low):
        return False
    return not (spec.high is not None and (x >= spec.high if spec.high_open else x > spec.high))


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def validate(spec: ParamSpec, value: object, where: str = "", joints: ArmJoints = PAPER_JOINTS) -> ParamValue:
    """Return ``value`` normalised to the spec's type, or raise :class:`ConfigError`.

    ``where`` prefixes the parameter name in messages (e.g. ``"ftc_controller."``). ``joints``:
    the arm a per-joint array is for (its n, or its joint names, which the message then lists);
    the paper's 2-joint arm unless given.
    """
    key = f"{where}{spec.name}"

    def refuse(reason: str) -> ConfigError:
        return ConfigError(f"{key}: {reason} (got {value!r}); expected {spec.allowed(joints)}")

    if spec.kind == "double":
        if not _is_number(value):
            raise refuse("not a number")
        x = float(value)  # type: ignore[arg-type]
        if not math.isfinite(x):
            raise refuse("not finite")
        if not _in_range(spec, x):
            raise refuse("out of range")
        return x
    if spec.kind == "integer":
        if not isinstance(value, int) or isinstance(value, bool):
            raise refuse("not an integer")
        if not _in_range(spec, float(value)):
            raise refuse("out of range")
        return value
    if spec.kind == "string":
        if not isinstance(value, str):
            raise refuse("not a string")
        if spec.choices is not None and value not in spec.choices:
            raise refuse("unknown value")
        return value
    if not isinstance(value, (list, tuple)):
        raise refuse("not a list")
    if spec.kind == "string_array":
        if not all(isinstance(v, str) for v in value):
            raise refuse("list holds a non-string")
        if spec.node_names:
            for v in value:
                try:
                    normalize_namespace(v)
                except NamespaceError as exc:
                    raise refuse(f"{v!r} is not a node name ({str(exc).split(': ', 1)[-1]})") from None
                if not v.strip("/"):
                    raise refuse("an empty node name")
        return tuple(str(v) for v in value)
    length = spec.expected_length(joints)
    if length is not None and len(value) != length:
        raise refuse(f"wrong length {len(value)}")
    if spec.kind == "integer_array":
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            raise refuse("list holds a non-integer")
        if not all(_in_range(spec, float(v)) for v in value):
            raise refuse("an element is out of range")
        return tuple(int(v) for v in value)
    if not all(_is_number(v) for v in value):
        raise refuse("list holds a non-number")
    values = tuple(float(v) for v in value)
    if not all(math.isfinite(v) for v in values):
        raise refuse("an element is not finite")
    if not all(_in_range(spec, v) for v in values):
        raise refuse("an element is out of range")
    return values


def pair_param(
    name: str,
    default: tuple[float, float],
    description: str,
    **limits: float | bool,
) -> ParamSpec:
    """Two numbers that are not one per joint (an interval [min, max])."""
    return ParamSpec(name, "double_array", default, description, length=2, **limits)  # type: ignore[arg-type]


def joints_param(
    name: str,
    default: tuple[float, float],
    description: str,
    **limits: float | bool,
) -> ParamSpec:
    """One number per joint of the arm; ``default`` is the paper arm's (see :func:`joint_default`)."""
    return ParamSpec(name, "double_array", default, description, length=PAPER_JOINTS, per_joint=True,
                     **limits)  # type: ignore[arg-type]


_URDF_GIVES = "; unused for a URDF arm (robot_description), whose URDF gives it"

ANALYTIC_ARM_PARAMS: tuple[ParamSpec, ...] = (
    joints_param("link_masses", (1.0, 0.8), "Link masses m1, m2 in kg (Table 1)" + _URDF_GIVES, low=0.0, low_open=True),
    joints_param("link_lengths", (0.5, 0.4), "Link lengths l1, l2 in m (Table 1)" + _URDF_GIVES, low=0.0,
                 low_open=True),
    ParamSpec(
        "gravity", "double", 9.81, "Gravitational acceleration in m/s^2 (acts along -y of the arm plane)" + _URDF_GIVES,
        low=0.0, read_only=True,
    ),
    ParamSpec(
        "coriolis", "string", "consistent",
        "Coriolis matrix: 'consistent' (Christoffel form of M, energy-conserving) or 'paper' "
        "(eq. 3 as printed, twice the consistent h)" + _URDF_GIVES,
        choices=("consistent", "paper"), read_only=True, required=False,
    ),
)
"""The paper's analytic 2-joint arm (Table 1): what an empty robot_description stands for."""
ANALYTIC_ARM_KEYS: frozenset[str] = frozenset(s.name for s in ANALYTIC_ARM_PARAMS)
"""Keys a URDF arm ignores: its URDF gives its masses, lengths and gravity."""

ROBOT_DESCRIPTION = ParamSpec(
    "robot_description", "string", "",
    "The arm as URDF: its XML text; in a config file also a path to a .urdf file, relative to the file's "
    "folder (a value not starting with '<' is a path). Empty: the paper's analytic 2-joint arm of "
    "link_masses, link_lengths, gravity and coriolis. In a config file an ftc_controller or fault_detector "
    "that leaves it empty has arm_plant's (ftc_arm_ros.core.config.arm_sources); the ROS nodes run the "
    "analytic arm only and refuse a URDF",
    read_only=True, required=False,
)

ARM_MODEL_PARAMS: tuple[ParamSpec, ...] = (*ANALYTIC_ARM_PARAMS, ROBOT_DESCRIPTION)

def _checkpoint_params(what: str) -> tuple[ParamSpec, ...]:
    """``checkpoint`` and ``resume``: how a node killed mid-run carries on when restarted."""
    return (
        ParamSpec("checkpoint", "string", "",
                  f"File the node rewrites with {what} whenever it changes, so that a restart on the "
                  "same file resumes a crashed run ('' = none; ftc_arm run sets one per node)",
                  read_only=True, required=False),
        ParamSpec("resume", "integer", 1,
                  "1 = resume from an open checkpoint (one a crashed process left); 0 = start afresh "
                  "and overwrite it. A clean shutdown closes the checkpoint: the next start is fresh",
                  low=0.0, high=1.0, read_only=True, required=False),
    )


STEP_S = 0.001
"""arm_plant's shipped dt, s: every shipped scenario, the gain bounds and the detector's tuning are at 1 kHz."""
MAX_COMMAND = 1000.0
"""arm_plant's shipped max_command, N m: the plant drops any larger command, so no actuator is asked for more."""
RUN_S = 10.0
"""trajectory_generator's shipped duration, s: the paper's run, the one every tuning is made on."""

PLANT_PARAMS: tuple[ParamSpec, ...] = (
    *ARM_MODEL_PARAMS,
    ParamSpec("dt", "double", STEP_S, "Integration step in s (RK4, torque held over the step)",
              low=0.0, high=0.1, low_open=True, read_only=True),
    joints_param("initial_positions", (0.0, 0.0), "Initial joint angles q(0) in rad"),
    joints_param("initial_velocities", (0.0, 0.0), "Initial joint velocities qdot(0) in rad/s"),
    ParamSpec("sync", "string", "lockstep",
              "'lockstep': step only when the command for the current step arrived; "
              "'realtime': step on a wall-clock timer holding the latest command",
              choices=("lockstep", "realtime"), read_only=True, required=False),
    ParamSpec("real_time_factor", "double", 0.0,
              "Sim seconds per wall second in realtime sync; 0 in lockstep = as fast as possible",
              low=0.0, required=False),
    joints_param("torque_limit", (0.0, 0.0), "Applied-torque saturation per joint in N m; 0 = no limit",
          low=0.0, required=False),
    joints_param("disturbance_amplitude", (0.0, 0.0), "Amplitude of the sinusoidal disturbance d_i in N m",
          low=0.0),
    joints_param("disturbance_frequency", (0.0, 0.0), "Angular frequency of d_i in rad/s", low=0.0),
    joints_param("disturbance_phase", (0.0, 0.0), "Phase of d_i in rad"),
    joints_param("disturbance_noise_std", (0.0, 0.0),
          "Standard deviation of seeded Gaussian noise added to d_i per step, N m", low=0.0,
          required=False),
    ParamSpec("disturbance_seed", "integer", 0, "Seed of the disturbance noise", low=0.0,
              read_only=True, required=False),
    ParamSpec("clock_period", "double", 0.01,
              "Sim seconds between /clock messages (rounded to whole steps); 0 = every step. "
              "Nodes only need sim time for logs, timers and fault scheduling; step data carry "
              "their own stamps",
              low=0.0, high=1.0, required=False),
    ParamSpec("wait_for_readers", "string_array", (),
              "Nodes (by name, relative to the plant's namespace) that must read joint_states before "
              "the first step, e.g. [ftc_controller, bag_recorder] so the bag holds step 0; "
              "empty = any one reader. The plant logs what it still waits for",
              required=False, node_names=True),
    ParamSpec("wait_for_clock_readers", "string_array", (),
              "Nodes that must read the sim clock before the first step (ftc_arm run names its "
              "progress watcher, so the real-time factor is measured from the start)",
              required=False, node_names=True),
    ParamSpec("wait_for_fault_injector", "integer", 0,
              "1 = take the first step only after the fault schedule has arrived "
              "(ftc_arm run sets it, so a scheduled fault cannot be missed at start-up)",
              low=0.0, high=1.0, required=False),
    ParamSpec("max_command", "double", MAX_COMMAND,
              "Commands with any |u_i| above this (N m) are refused as unsafe, dropped and counted",
              low=0.0, low_open=True, required=False),
    ParamSpec("watchdog_action", "string", "hold",
              "Realtime sync: what the plant applies once no valid command arrived for command_timeout: "
              "'hold' the last command, 'zero' torque, or 'gravity' compensation G(q) only",
              choices=("hold", "zero", "gravity"), required=False),
    ParamSpec("command_timeout", "double", 0.05,
              "Wall seconds without a valid command before the realtime watchdog acts",
              low=0.0, low_open=True, required=False),
    ParamSpec("lockstep_timeout", "double", 1.0,
              "Lockstep: wall seconds waiting for the command before the controller is reported "
              "silent (a log line and /diagnostics WARN; sim time keeps waiting)",
              low=0.0, low_open=True, required=False),
    joints_param("position_noise_std", (0.0, 0.0),
          "Standard deviation of the seeded Gaussian noise on the measured joint positions in "
          "joint_states, rad (ground_truth carries the true state)", low=0.0, required=False),
    joints_param("velocity_noise_std", (0.0, 0.0),
          "Standard deviation of the seeded Gaussian noise on the measured joint velocities in "
          "joint_states, rad/s", low=0.0, required=False),
    ParamSpec("noise_seed", "integer", 0, "Seed of the sensor noise (the same seed gives the same noise "
              "in ftc_arm sim and in the graph)", low=0.0, read_only=True, required=False),
    *_checkpoint_params("the step, the arm state, the faults in force and both noise streams"),
)

CONTROLLER_NAMES: tuple[str, ...] = ("ftc", "ctc", "pid_fc", "mrac_pid", "ftsmc_fc", "ftc_rls", "ctc_i", "ftc_i")
"""The package's own laws, in the order every listing gives them: registered through the entry-point
group ``ftc_arm_ros.laws`` as any other package's law is (:mod:`~ftc_arm_ros.core.registry`); the
laws installed are :func:`~ftc_arm_ros.core.registry.law_names`."""

EXECUTOR_NAMES: tuple[str, ...] = ("events", "single")
"""rclpy executors the nodes can run on (environment FTC_ARM_EXECUTOR; docs/benchmarks.md, "Node graph")."""

GAIN_BOUNDS = "docs/gain_bounds.md"
"""Where each gain's upper bound is argued and measured (paper arm, dt = 1 ms, margin about 2)."""

CONTROLLER_COMMON_PARAMS: tuple[ParamSpec, ...] = (
    joints_param("torque_limit", (0.0, 0.0),
          "Command limit per joint in N m (0 = none): ftc, ftc_rls, mrac_pid, ctc_i and ftc_i clip their "
          "command to it and freeze their adaptation and integrals while they do (anti-windup)",
          low=0.0, required=False),
    joints_param("model_mass_scale", (1.0, 1.0),
            "The controller's model error: its model's link masses and inertias are the arm's (link_masses, or "
            "robot_description's URDF) times these, one factor per joint's link (1 = the true arm)",
            low=0.0, low_open=True, required=False),
    ParamSpec("alpha_warn", "double", 0.9,
              "/diagnostics: an actuator whose alpha_hat is below this is WARN (degraded)",
              low=0.0, high=1.0, required=False),
    ParamSpec("alpha_error", "double", 0.6,
              "/diagnostics: an actuator whose alpha_hat is below this is ERROR (failing); < alpha_warn",
              low=0.0, high=1.0, required=False),
    ParamSpec("wait_for_readers", "string_array", (),
              "Nodes (by name, relative to the controller's namespace) that must read alpha_hat, the "
              "reference and the command before the first state is answered, e.g. [bag_recorder] "
              "so the bag has the answer to step 0",
              required=False, node_names=True),
    ParamSpec("wait_for_fault_injector", "integer", 0,
              "1 = answer the first state only once the fault schedule has arrived (ftc_arm run sets "
              "it, so a fault-compensated law knows a fault from the run's start however late "
              "discovery delivers the schedule)",
              low=0.0, high=1.0, required=False),
    ParamSpec("state_timeout", "double", 1.0,
              "Wall seconds without a joint state, mid-run, before the plant is reported silent "
              "(/diagnostics ERROR and a log line)",
              low=0.0, low_open=True, required=False),
    *_checkpoint_params("the law's internal state (alpha_hat, integrals) and its last answer"),
    *ARM_MODEL_PARAMS,
)
"""ftc_controller's parameters that are not a law's own: the node's schema is ``controller``, then every
installed law's parameters, then these (:func:`controller_params`)."""

TRAJECTORY_PARAMS: tuple[ParamSpec, ...] = (
    joints_param("amplitude", (0.0, 0.0), "Amplitude A_i of q_d,i = offset_i + A_i sin(w_i t + phase_i), rad"),
    joints_param("frequency", (1.0, 1.0), "Angular frequency w_i in rad/s", low=0.0),
    joints_param("phase", (0.0, 0.0), "Phase in rad"),
    joints_param("offset", (0.0, 0.0), "Offset in rad"),
    ParamSpec("duration", "double", RUN_S, "Length of the scenario in s", low=0.0, low_open=True),
    ParamSpec("point_period", "double", 0.01,
              "Spacing in s of the JointTrajectory points (quintic interpolation between them)",
              low=0.0, high=1.0, low_open=True, required=False),
)

FAULT_PARAMS: tuple[ParamSpec, ...] = (
    joints_param("alpha_fault", (0.5, 0.7), "Effectiveness alpha_i after the fault (eq. 6)",
          low=0.0, high=1.0, low_open=True),
    ParamSpec("fault_time", "double", 4.0, "Sim time t_f of the scheduled fault in s; < 0 = none",
              low=-1e9, high=1e9, low_open=True, high_open=True),
    ParamSpec("profile", "string", "step",
              "Fault profile from fault_time on: 'step' (eq. 6: alpha_fault), 'ramp' (linear to alpha_fault "
              "over ramp_duration), 'intermittent' (alpha_fault for duty * period, healthy for the rest, "
              "repeating), 'sequence' (piecewise constant: events), 'bias' (a torque bias added, with "
              "alpha_fault), 'stuck' (the stuck_joints keep the torque they had)",
              choices=PROFILES, required=False),
    ParamSpec("ramp_duration", "double", 1.0, "ramp: seconds from alpha = 1 at fault_time to alpha_fault",
              low=0.0, low_open=True, required=False),
    ParamSpec("period", "double", 1.0, "intermittent: length of one faulted + healthy cycle in s",
              low=0.0, low_open=True, required=False),
    ParamSpec("duty", "double", 0.5, "intermittent: faulted fraction of each period",
              low=0.0, high=1.0, low_open=True, high_open=True, required=False),
    ParamSpec("events", "double_array", (),
              "sequence: [t, alpha1, alpha2, t, alpha1, alpha2, ...] with t increasing from fault_time "
              "and each alpha in (0, 1]; each event's alpha holds from its t (n alphas per event on an "
              "n-joint arm)", required=False),
    joints_param("bias", (0.0, 0.0), "bias: torque added to each actuator from fault_time, N m", required=False),
    ParamSpec("stuck_joints", "integer_array", (0, 0),
              "stuck: one flag per joint, 1 = that actuator keeps delivering the torque it had at fault_time",
              length=PAPER_JOINTS, per_joint=True, low=0.0, high=1.0, required=False),
    *_checkpoint_params("the active fault, the schedule and the run-time values of alpha_fault and fault_time"),
)

RECORDER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("output", "string", "bag", "rosbag2 directory to create", required=False),
    ParamSpec("storage", "string", "mcap", "Storage plugin", choices=("mcap", "sqlite3"),
              required=False),
    ParamSpec("topics", "string_array", (), "Topics to record; empty = the package's topics",
              required=False),
    ParamSpec("wait_for_fault_injector", "integer", 0,
              "1 = read joint_states and the clock only once the fault schedule is recorded (ftc_arm "
              "run sets it: the plant's start gate, which waits for the recorder on both, then holds "
              "until the bag has the schedule, so the bag's fault truth is right from step 0)",
              low=0.0, high=1.0, required=False),
)

SETTLE_TIME_CONSTANTS = 5.0
"""Filter time constants learning must last at least: the start-up transient is then below 1 %."""


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"fault_detector.{name}: {value!r}; expected a number")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"fault_detector.{name}: {v}; expected a finite number")
    return v


@dataclass(frozen=True)
class DetectorParams:
    """The detector's tuning; every default is set for the paper scenario at dt = 1 ms.

    Tuned on 100 fault-free runs with sensor noise and the plant's masses and lengths +-20 % off
    the nominal model, and 60 faulted ones (none raised a false alarm, every fault was found
    within 0.1 s; the worst healthy residual held over hold_time was 0.65 of its threshold).

    - ``alpha_threshold`` 0.85: the paper's faults are 0.5 and 0.7; a learnt healthy arm stays
      within a few per cent of 1 (up to about 10 % where the command is small), so 0.85 sits
      between the two with room on both sides.
    - ``residual_floor`` 0.05 N m: the size of the paper's unmodelled disturbance (0.05, 0.03 N m)
      and of the filtered noise torque, so a command near a zero crossing is not judged.
    - ``hold_time`` 0.03 s: 1.5 filter time constants (30 samples at 1 kHz). A fault on one
      actuator jerks the whole arm for a few ms, and the other joint's residual can cross its
      threshold that briefly; 30 ms lets that pass and keeps the delay far below 0.3 s.
    - ``learning_time`` 2.0 s: the paper's trajectory (1 rad/s) covers only a sixth of its
      period in 1 s; 2 s take both joints up to their peak and back, which halves the typical
      healthy residual against 1 s (3 s gain little more). The fault must come later.
    - ``filter_bandwidth`` 50 rad/s: 50 times the trajectory's frequency, so the filtered balance
      follows the arm, while the velocity noise differentiated into acc (sqrt(2) 2e-3 / 1e-3 =
      2.8 rad/s^2 per sample) is cut to about 0.1 rad/s^2 (a few hundredths of a N m).
    - ``prior_weight`` 1e-3: the ridge is 1e-3 of the mean eigenvalue of the normal equations,
      negligible along any well-excited direction, dominant along unexcited ones (joint 2's zero
      columns). In the tuning runs 1e-2 (pulling harder toward a nominal model that may be 20 %
      off) and 1e-4 (letting noise steer the nearly collinear directions) both left larger
      typical healthy residuals.
    """

    alpha_threshold: float = 0.85
    residual_floor: float = 0.05
    hold_time: float = 0.03
    learning_time: float = 2.0
    filter_bandwidth: float = 50.0
    prior_weight: float = 1e-3

    def __post_init__(self) -> None:
        a = _number("alpha_threshold", self.alpha_threshold)
        if not 0.0 < a < 1.0:
            raise ConfigError(f"fault_detector.alpha_threshold: {a:g}; expected a value in (0, 1) "
                              "(the effectiveness below which an actuator is faulted)")
        for name, unit in (("residual_floor", "N m"), ("hold_time", "s"), ("learning_time", "s")):
            v = _number(name, getattr(self, name))
            if v < 0.0:
                raise ConfigError(f"fault_detector.{name}: {v:g} {unit}; expected a value >= 0")
        for name, unit in (("filter_bandwidth", "rad/s"), ("prior_weight", "")):
            v = _number(name, getattr(self, name))
            if not v > 0.0:
                raise ConfigError(f"fault_detector.{name}: {v:g}{' ' + unit if unit else ''}; expected a value > 0")
        settle = SETTLE_TIME_CONSTANTS / self.filter_bandwidth
        if 0.0 < self.learning_time < settle:
            raise ConfigError(
                f"fault_detector.learning_time: {self.learning_time:g} s is shorter than "
                f"{SETTLE_TIME_CONSTANTS:g} / filter_bandwidth = {settle:g} s, so the filter has not "
                f"settled when the model is fitted; use learning_time >= {settle:g} s, a filter_bandwidth "
                f">= {SETTLE_TIME_CONSTANTS / self.learning_time:g} rad/s, or learning_time 0 (no learning)")


_DETECTOR = DetectorParams()

DETECTOR_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("alpha_threshold", "double", _DETECTOR.alpha_threshold,
              "An actuator that delivers less than this fraction of its command (or more than 2 minus it), "
              "by the learnt healthy model, fails the test",
              low=0.0, high=1.0, low_open=True, high_open=True, required=False),
    ParamSpec("residual_floor", "double", _DETECTOR.residual_floor,
              "Torque residual in N m that never fails the test (disturbance, noise, a command near zero); "
              f"below {MAX_COMMAND:g}, arm_plant's max_command: a lost actuator's residual is at most its "
              "command, so a floor that high could never be passed and detection would be off (docs/detection.md)",
              low=0.0, high=MAX_COMMAND, high_open=True, required=False),
    ParamSpec("hold_time", "double", _DETECTOR.hold_time,
              "Seconds the test must fail without a break before a fault is declared (WARN until then); "
              f"from {STEP_S:g}, one sample at the shipped dt (the hold counts whole samples: a shorter one is "
              f"still one), to {RUN_S:g}, the paper's run (a longer hold could never complete; docs/detection.md)",
              low=STEP_S, high=RUN_S, required=False),
    ParamSpec("learning_time", "double", _DETECTOR.learning_time,
              "Seconds from the first state over which the healthy arm is fitted (0 = trust the nominal "
              "model); no fault is declared before it ends", low=0.0, high=1e3, read_only=True, required=False),
    ParamSpec("filter_bandwidth", "double", _DETECTOR.filter_bandwidth,
              "Bandwidth of the low-pass on both sides of the torque balance, rad/s", low=0.0, low_open=True,
              high=1e4, read_only=True, required=False),
    ParamSpec("prior_weight", "double", _DETECTOR.prior_weight,
              "Ridge weight pulling the fitted arm toward the nominal one, relative to the data",
              low=0.0, low_open=True, read_only=True, required=False),
    *(dataclasses.replace(s, read_only=True, required=False) for s in ARM_MODEL_PARAMS),
)

def controller_spec(names: Sequence[str]) -> ParamSpec:
    """ftc_controller's ``controller``: one of the laws installed (``names``); its check is the registry's."""
    return ParamSpec("controller", "string", "ftc",
                     "Control law, by its registered name (ftc_arm laws lists those installed): 'ftc' (eq. 13-14, "
                     "adaptive effectiveness), 'ctc' (eq. 17, no FTC), the comparison methods 'pid_fc', "
                     "'mrac_pid', 'ftsmc_fc' (docs/comparison_methods.md), 'ftc_rls' (least-squares effectiveness "
                     "estimate, docs/estimator.md), the equal-integral baselines 'ctc_i' and 'ftc_i' "
                     "(docs/comparison.md), or a law another package installs (docs/your_law.md). Installed here: "
                     + ", ".join(names))


