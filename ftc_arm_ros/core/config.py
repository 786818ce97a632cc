"""Load a ROS 2 parameter file (``ros__parameters`` form) into typed scenario objects.

The same YAML file is handed to the nodes with ``--ros-args --params-file``; this module
is the one place that turns it into Python objects, checking each value against the
schema in :mod:`ftc_arm_ros.core.params`.

The arm. A scenario's arm is arm_plant's ``robot_description`` (a URDF, :mod:`.urdf`), or the
paper's analytic 2-joint arm when that is empty; its joints (n, their names) size every
per-joint value of every section (:attr:`Scenario.joints`). Which URDF each of arm_plant,
ftc_controller and fault_detector has is :func:`arm_sources`' rule.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

from .. import topics
from . import rosyaml
from .arm import ArmModel, ArmParams, CoriolisForm
from .errors import ConfigError, RobotDescriptionError
from .faults import DisturbanceParams, FaultTimeline, timeline_from
from .gains import (
    AdaptationGains,
    CtcGains,
    FtsmcGains,
    MracGains,
    PidGains,
    RlsGains,
)
from .law_config import ControllerConfig as ControllerConfig  # re-exported: where callers have always found it
from .params import (
    ANALYTIC_ARM_KEYS,
    PAPER_JOINTS,
    ROBOT_DESCRIPTION,
    ArmJoints,
    DetectorParams,
    ParamSpec,
    ParamValue,
    joint_count,
    joint_default,
    validate,
)
from .plant import SensorNoiseParams
from .schema import NODE_PARAMS
from .trajectory import SinusoidalTrajectory
from .types import Joints, Pair

if TYPE_CHECKING:  # urdf is imported when a URDF is loaded: the paper's arm needs neither it nor pinocchio
    from .urdf import Robot

WILDCARD = "/**"
ARM_SECTIONS: tuple[str, ...] = ("arm_plant", "ftc_controller", "fault_detector")
"""The sections with an arm of their own (robot_description): the plant's, the controller's model, the detector's."""


@dataclass(frozen=True)
class PlantConfig:
    """What arm_plant simulates."""

    arm: ArmParams
    """The analytic arm (link_masses ...); unused (Table 1's) when :attr:`robot` is set."""
    dt: float
    initial_state: tuple[float, ...]
    """(q_1, ..., q_n, qdot_1, ..., qdot_n) at t = 0."""
    disturbance: DisturbanceParams
    torque_limit: Joints
    sync: str
    real_time_factor: float
    command_timeout: float
    clock_period: float = 0.01
    watchdog_action: str = "hold"
    max_command: float = 1000.0
    lockstep_timeout: float = 1.0
    wait_for_readers: tuple[str, ...] = ()
    wait_for_clock_readers: tuple[str, ...] = ()
    wait_for_fault_injector: int = 0
    sensor_noise: SensorNoiseParams = field(default_factory=SensorNoiseParams)
    robot: Robot | None = None
    """The URDF arm simulated; None: the analytic arm :attr:`arm`."""

    @property
    def clock_every(self) -> int:
        """Steps between /clock messages (at least 1)."""
        return max(1, round(self.clock_period / self.dt))


@dataclass(frozen=True)
class TrajectoryConfig:
    """What trajectory_generator publishes: the sinusoid, a point every ``point_period`` up to ``duration``."""

    source: SinusoidalTrajectory
    duration: float
    point_period: float


@dataclass(frozen=True)
class RecorderConfig:
    """Where and how bag_recorder writes."""

    output: str
    storage: str
    topics: tuple[str, ...]


@dataclass(frozen=True)
class DetectorConfig:
    """What fault_detector runs: its thresholds and the nominal arm it learns from."""

    params: DetectorParams = field(default_factory=DetectorParams)
    arm: ArmParams = field(default_factory=ArmParams)
    robot: Robot | None = None
    """The URDF arm of the detector's nominal model; None: the analytic :attr:`arm`."""


@dataclass(frozen=True)
class Scenario:
    """A whole run: plant, reference, fault schedule, controller and recorder."""

    plant: PlantConfig
    trajectory: SinusoidalTrajectory
    duration: float
    fault: FaultTimeline
    controller: ControllerConfig
    recorder: RecorderConfig
    source: Path | None = None
    detector: DetectorConfig = field(default_factory=DetectorConfig)

    @property
    def steps(self) -> int:
        """Number of integration steps in ``duration``."""
        return round(self.duration / self.plant.dt)

    @property
    def joints(self) -> int:
        """n, the arm's joint count: the plant's URDF's, else the paper arm's 2."""
        return self.plant.robot.n if self.plant.robot is not None else PAPER_JOINTS

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The arm's joints in order: the plant's URDF's, else the paper arm's joint1, joint2."""
        return self.plant.robot.joint_names if self.plant.robot is not None else topics.JOINT_NAMES

    @property
    def warnings(self) -> tuple[str, ...]:
        """What loading its URDFs noted (a mesh not found: dynamics need none), each once."""
        robots = (self.plant.robot, self.controller.robot, self.detector.robot)
        return tuple(dict.fromkeys(w for r in robots if r is not None for w in r.warnings))


def node_values(node: str, raw: dict[str, Any], where: str | None = None,
                ros_typed: bool = False, joints: ArmJoints = PAPER_JOINTS,
                urdf: bool = False) -> dict[str, ParamValue]:
    """Validate one node's ``ros__parameters`` mapping against its schema.

    Unknown keys and missing required keys are errors; optional keys take their default
    (:func:`~ftc_arm_ros.core.params.joint_default` on an arm of ``joints``).
    ``ros_typed``: the values are typed as rcl types a file (:mod:`.rosyaml`), so an integer
    where the schema wants a double is refused, as the node refuses it. ``joints``: the arm's
    n or joint names, the length of every per-joint value. ``urdf``: the section's arm is a
    URDF, so the analytic arm's keys (link_masses, link_lengths, gravity, coriolis) are
    ignored, whatever they hold, and take their defaults.
    """
    specs: tuple[ParamSpec, ...] = NODE_PARAMS[node]
    prefix = f"{where or node}."
    known = {s.name for s in specs} | {"use_sim_time"}
    unknown = sorted(set(raw) - known)
    if unknown:
        hint = " (a law's own parameter is known once the package of that law is installed: ftc_arm laws " \
            "lists them)" if node == "ftc_controller" else ""
        raise ConfigError(
            f"{prefix}{unknown[0]}: unknown parameter; {node} accepts "
            + ", ".join(sorted(known)) + hint
        )
    values: dict[str, ParamValue] = {}
    for spec in specs:
        if urdf and spec.name in ANALYTIC_ARM_KEYS:
            values[spec.name] = spec.default  # the URDF gives the arm
        elif spec.name not in raw:
            if spec.required:
                raise ConfigError(
                    f"{prefix}{spec.name}: missing; expected {spec.allowed(joints)} ({spec.description})"
                )
            values[spec.name] = joint_default(spec, joints, prefix)
        elif raw[spec.name] is None and spec.kind.endswith("_array"):  # rcl reads [] as "no value"; so do the nodes
            values[spec.name] = validate(spec, [], prefix, joints)
        else:
            if ros_typed:
                _refuse_integers(spec, raw[spec.name], prefix)
            values[spec.name] = validate(spec, raw[spec.name], prefix, joints)
    return values


def _refuse_integers(spec: ParamSpec, value: object, prefix: str) -> None:
    """Refuse an integer for a double: rcl reads ``5`` as one, and the node then refuses it."""
    if spec.kind not in ("double", "double_array"):
        return
    items = value if isinstance(value, list) else [value]
    ints = [v for v in items if isinstance(v, int) and not isinstance(v, bool)]
    if ints:
        fixed = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in items]
        shown = fixed if isinstance(value, list) else fixed[0]
        raise ConfigError(f"{prefix}{spec.name}: {value!r} is read as an integer{'s' if len(ints) > 1 else ''}, and "
                          f"the node refuses that for a double parameter; write {shown!r}")


def section_node(key: str) -> str:
    """The node a parameter-file section is for: its key's last token.

    ``arm_plant``, ``/arm_plant``, ``/**/arm_plant`` and ``/arm1/arm_plant`` are all arm_plant's.
    The package's own files use ``/**/node``, which rcl applies in any namespace, so one file
    serves every arm of a multi-arm graph.
    """
    return key.rsplit("/", 1)[-1]


def _sections(document: object, source: str) -> dict[str, dict[str, Any]]:
    if not isinstance(document, dict):
        raise ConfigError(f"{source}: top level must be a mapping of node names, got {type(document).__name__}")
    sections: dict[str, dict[str, Any]] = {}
    for key, body in document.items():
        name = str(key)
        if name == WILDCARD:
            continue
        node = section_node(name)
        if node in sections:
            raise ConfigError(f"{source}: two sections for {node} (one is {name!r}); keep one")
        if node not in NODE_PARAMS:
            raise ConfigError(
                f"{source}: unknown node section {name!r}; expected some of "
                + ", ".join(sorted(NODE_PARAMS))
            )
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict):
            raise ConfigError(f"{source}: {name}.ros__parameters: missing or not a mapping")
        sections[node] = cast(dict[str, Any], body["ros__parameters"])
    return sections


def arm_from(v: Mapping[str, ParamValue]) -> ArmParams:
    """The analytic arm of validated plant, controller or detector values.

    The controller's values hold ``model_mass_scale``: its model's m1, m2 are the link masses
    times those factors (a factor of 1 leaves its mass untouched, bit for bit).
    """
    m1, m2 = cast(Pair, v["link_masses"])
    l1, l2 = cast(Pair, v["link_lengths"])
    if "model_mass_scale" in v:
        k1, k2 = cast(Pair, v["model_mass_scale"])
        m1 = m1 * k1 if k1 != 1.0 else m1
        m2 = m2 * k2 if k2 != 1.0 else m2
    return ArmParams(m1, m2, l1, l2, cast(float, v["gravity"]), cast(CoriolisForm, v["coriolis"]))


def check_arm(v: Mapping[str, ParamValue], node: str) -> None:
    """Masses and lengths must give a finite, positive-definite inertia matrix at every q.

    Each value alone may pass its range (> 0) and still break the model: a mass of 5e-324
    makes M singular, lengths of 1e200 overflow it. det M is smallest at q2 = 0. Read from the
    folded constants at cos q2 = +1 and -1 (q1 = 0): M11 = a + b c2, M12 = d + b/2 c2, M22 = d,
    and G1 = g1 + g2 c2, G2 = g2 c2, which must be finite too (gravity has no upper bound).
    """
    try:
        model = ArmModel(arm_from(v))
        ok = True
        for c2 in (1.0, -1.0):
            m11 = model._a + model._b * c2
            m12 = model._d + 0.5 * model._b * c2
            m22 = model._d
            g2 = model._g2 * c2
            g1 = model._g1 + g2
            ok = ok and (all(math.isfinite(x) for x in (m11, m12, m22, g1, g2)) and m11 > 0
                         and m11 * m22 - m12 * m12 > 1e-12 * m11 * m22)
    except (ValueError, OverflowError, ZeroDivisionError):
        ok = False
    if not ok:
        scale = cast(Joints, v.get("model_mass_scale", (1.0, 1.0)))
        scaled = "" if all(k == 1.0 for k in scale) else f" (times model_mass_scale {list(scale)})"
        raise ConfigError(
            f"{node}.link_masses/link_lengths: {list(cast(Pair, v['link_masses']))} kg{scaled} and "
            f"{list(cast(Pair, v['link_lengths']))} m give a singular or non-finite inertia matrix; "
            "expected physical sizes (e.g. Table 1: [1.0, 0.8] kg, [0.5, 0.4] m)"
        )


MAX_TRAJECTORY_POINTS = 1_000_000
"""The generator publishes the whole trajectory at once; beyond this it is no longer a message."""


def check_trajectory(v: dict[str, ParamValue]) -> None:
    """Whether duration / point_period gives a publishable number of points."""
    duration, period = cast(float, v["duration"]), cast(float, v["point_period"])
    points = duration / period
    if not points <= MAX_TRAJECTORY_POINTS:
        raise ConfigError(
            f"trajectory_generator.duration: {duration:g} s at point_period {period:g} s is {points:.3g} points; "
            f"at most {MAX_TRAJECTORY_POINTS:,} (a shorter duration or a longer point_period)"
        )


def check_controller(v: Mapping[str, ParamValue], analytic: bool = True) -> None:
    """Rules across ftc_controller parameters that single-value checks cannot see.

    ``analytic``: the model is the analytic arm, whose masses and lengths must then make one.
    """
    from .lawplugin import PluginError
    from .registry import get_law

    try:
        get_law(cast(str, v["controller"]))  # installed and not broken, else why not
    except PluginError as exc:
        raise PluginError(f"ftc_controller.{exc}") from None
    if analytic:
        check_arm(v, "ftc_controller")
    lo, hi = cast(Pair, v["alpha_bounds"])
    if lo >= hi:
        raise ConfigError(
            f"ftc_controller.alpha_bounds: min must be below max (got {[lo, hi]}); "
            "expected [min, max] with 0 < min < max <= 1"
        )
    if cast(float, v["alpha_error"]) >= cast(float, v["alpha_warn"]):
        raise ConfigError(
            f"ftc_controller.alpha_error: must be below alpha_warn ({v['alpha_error']} >= {v['alpha_warn']}); "
            "ERROR is the worse state"
        )
    initial = cast(Joints, v["alpha_initial"])
    if not all(lo <= a <= hi for a in initial):
        raise ConfigError(
            f"ftc_controller.alpha_initial: outside alpha_bounds {[lo, hi]} (got {list(initial)})"
        )


def _no_urdf_without_robot(v: Mapping[str, ParamValue], node: str, robot: Robot | None) -> None:
    """A robot_description with no robot loaded from it: a node's parameters (the nodes run the analytic arm)."""
    if robot is None and v.get("robot_description"):
        raise ConfigError(
            f"{node}.robot_description: a URDF ({_shown(cast(str, v['robot_description']))}), but this node "
            "simulates and models the paper's analytic 2-joint arm only; leave it empty here (ftc_arm sim "
            "runs a URDF arm from a config file)")


def _shown(description: str) -> str:
    """A robot_description in a message: a path as given, URDF text by its first characters."""
    text = " ".join(description.split())
    if not text.startswith("<"):
        return repr(text)
    return repr(text if len(text) <= 40 else text[:37] + "...")


def plant_from(v: Mapping[str, ParamValue], robot: Robot | None = None) -> PlantConfig:
    """Typed plant configuration from validated arm_plant values.

    ``robot``: the URDF arm loaded from its robot_description (by :func:`scenario_from_mapping`);
    None: the analytic arm, and robot_description must be empty.
    """
    _no_urdf_without_robot(v, "arm_plant", robot)
    q0 = cast(Joints, v["initial_positions"])
    v0 = cast(Joints, v["initial_velocities"])
    return PlantConfig(
        arm=arm_from(v) if robot is None else ArmParams(),
        robot=robot,
        dt=cast(float, v["dt"]),
        initial_state=(*q0, *v0),
        disturbance=DisturbanceParams(
            amplitude=cast(Joints, v["disturbance_amplitude"]),
            frequency=cast(Joints, v["disturbance_frequency"]),
            phase=cast(Joints, v["disturbance_phase"]),
            noise_std=cast(Joints, v["disturbance_noise_std"]),
            seed=cast(int, v["disturbance_seed"]),
        ),
        torque_limit=cast(Joints, v["torque_limit"]),
        sync=cast(str, v["sync"]),
        real_time_factor=cast(float, v["real_time_factor"]),
        command_timeout=cast(float, v["command_timeout"]),
        clock_period=cast(float, v["clock_period"]),
        watchdog_action=cast(str, v["watchdog_action"]),
        max_command=cast(float, v["max_command"]),
        lockstep_timeout=cast(float, v["lockstep_timeout"]),
        wait_for_readers=cast(tuple[str, ...], v["wait_for_readers"]),
        wait_for_clock_readers=cast(tuple[str, ...], v["wait_for_clock_readers"]),
        wait_for_fault_injector=cast(int, v["wait_for_fault_injector"]),
        sensor_noise=SensorNoiseParams(
            position_std=cast(Joints, v["position_noise_std"]),
            velocity_std=cast(Joints, v["velocity_noise_std"]),
            seed=cast(int, v["noise_seed"]),
        ),
    )


def controller_from(v: Mapping[str, ParamValue], robot: Robot | None = None) -> ControllerConfig:
    """Typed controller configuration from validated ftc_controller values.

    ``robot``: the URDF arm of the model as loaded (by :func:`scenario_from_mapping`), which
    model_mass_scale then scales; None: the analytic arm (its m1, m2 scaled by :func:`arm_from`),
    and robot_description must be empty.
    """
    from .registry import registry

    _no_urdf_without_robot(v, "ftc_controller", robot)
    check_controller(v, analytic=robot is None)
    scale = cast(Joints, v["model_mass_scale"])
    if robot is not None and any(k != 1.0 for k in scale):
        from .urdf import scaled

        robot = scaled(robot, scale)
    return ControllerConfig(
        controller=cast(str, v["controller"]),
        arm=arm_from(v) if robot is None else ArmParams(),
        robot=robot,
        model_mass_scale=scale,
        gains=CtcGains(lam=cast(Joints, v["lambda"]), ks=cast(Joints, v["ks"])),
        adaptation=AdaptationGains(
            gamma=cast(Joints, v["gamma"]), bounds=cast(Pair, v["alpha_bounds"]),
            initial=cast(Joints, v["alpha_initial"]),
        ),
        pid=PidGains(kp=cast(Joints, v["pid_kp"]), ki=cast(Joints, v["pid_ki"]), kd=cast(Joints, v["pid_kd"])),
        mrac=MracGains(lam=cast(Joints, v["lambda"]), gamma=cast(Joints, v["mrac_gamma"]),
                       theta_max=cast(float, v["mrac_theta_max"]),
                       model_frequency=cast(float, v["mrac_model_frequency"])),
        torque_limit=cast(Joints, v["torque_limit"]),
        ftsmc=FtsmcGains(lam=cast(Joints, v["smc_lambda"]), k1=cast(Joints, v["smc_k1"]),
                         k2=cast(Joints, v["smc_k2"]),
                         power=cast(float, v["smc_power"]), boundary=cast(float, v["smc_boundary"])),
        rls=RlsGains(bandwidth=cast(float, v["rls_bandwidth"]), weight=cast(float, v["rls_weight"]),
                     forgetting_time=cast(float, v["rls_forgetting_time"]),
                     bias_variance=cast(float, v["rls_bias_variance"]),
                     reset_ratio=cast(float, v["rls_reset_ratio"]), reset_floor=cast(float, v["rls_reset_floor"]),
                     reset_steps=cast(int, v["rls_reset_steps"]), integral_gain=cast(Joints, v["integral_gain"])),
        alpha_warn=cast(float, v["alpha_warn"]),
        alpha_error=cast(float, v["alpha_error"]),
        state_timeout=cast(float, v["state_timeout"]),
        wait_for_readers=cast(tuple[str, ...], v["wait_for_readers"]),
        wait_for_fault_injector=cast(int, v["wait_for_fault_injector"]),
        law_params=tuple((spec.name, v[spec.name]) for spec in registry().params()),
    )


def trajectory_from(v: Mapping[str, ParamValue]) -> SinusoidalTrajectory:
    """The sinusoidal reference from validated trajectory_generator values."""
    return SinusoidalTrajectory(
        amplitude=cast(Joints, v["amplitude"]),
        frequency=cast(Joints, v["frequency"]),
        phase=cast(Joints, v["phase"]),
        offset=cast(Joints, v["offset"]),
    )


def trajectory_config_from(v: Mapping[str, ParamValue]) -> TrajectoryConfig:
    """Typed trajectory_generator configuration from its validated values."""
    return TrajectoryConfig(source=trajectory_from(v), duration=cast(float, v["duration"]),
                            point_period=cast(float, v["point_period"]))


def detector_from(v: Mapping[str, ParamValue], robot: Robot | None = None) -> DetectorConfig:
    """Typed detector configuration from validated fault_detector values (their combination checked).

    ``robot``: the URDF arm of its nominal model (by :func:`scenario_from_mapping`); None: the
    analytic arm, and robot_description must be empty.
    """
    _no_urdf_without_robot(v, "fault_detector", robot)
    if robot is None:
        check_arm(v, "fault_detector")
    return DetectorConfig(
        params=DetectorParams(
            alpha_threshold=cast(float, v["alpha_threshold"]), residual_floor=cast(float, v["residual_floor"]),
            hold_time=cast(float, v["hold_time"]), learning_time=cast(float, v["learning_time"]),
            filter_bandwidth=cast(float, v["filter_bandwidth"]), prior_weight=cast(float, v["prior_weight"]),
        ),
        arm=arm_from(v) if robot is None else ArmParams(),
        robot=robot,
    )


def fault_from(v: Mapping[str, ParamValue], joints: ArmJoints = PAPER_JOINTS) -> FaultTimeline:
    """The fault timeline of validated fault_injector values on an arm of ``joints``; ConfigError if they do not fit."""
    return timeline_from(v, joints=joint_count(joints))


def arm_sources(sections: Mapping[str, Mapping[str, Any]]) -> dict[str, str]:
    """The robot_description of arm_plant, ftc_controller and fault_detector, as a config file means them.

    The rule (the one place it is written): arm_plant's own value is the plant's arm, '' the
    paper's analytic arm. ftc_controller and fault_detector have their own when they set a
    non-empty one, and arm_plant's otherwise (unset, '' or no section): a URDF set on the plant
    alone is the arm of all three. Values are checked as strings; paths are as written.
    """
    own = {node: cast(str, validate(ROBOT_DESCRIPTION, sections.get(node, {}).get(ROBOT_DESCRIPTION.name, ""),
                                    f"{node}."))
           for node in ARM_SECTIONS}
    plant = own["arm_plant"]
    return {node: own[node] or plant for node in ARM_SECTIONS}


def _robot_source(node: str, description: str, base: Path | None) -> str | Path:
    """URDF text as it is, or the .urdf file a path names (relative to ``base``); ConfigError if there is none."""
    if description.lstrip().startswith("<"):
        return description
    given = Path(description).expanduser()
    path = given if given.is_absolute() or base is None else base / given
    if not path.is_file():
        folder = "the working directory" if base is None else f"the config file folder {base}"
        relative = "" if given.is_absolute() else f" ({description!r}, relative to {folder})"
        raise ConfigError(f"{node}.robot_description: no such file {str(path)!r}{relative}; "
                          "expected a .urdf file or URDF text starting with '<'")
    return path.resolve()


def _load_robot(node: str, source: str | Path) -> Robot:
    """:func:`ftc_arm_ros.core.urdf.load_robot`, its refusal a ConfigError naming ``node``.robot_description."""
    from .urdf import load_robot

    try:
        return load_robot(source)
    except RobotDescriptionError as exc:  # names the file, or "robot_description" for text: the key says that
        detail = exc.reason if isinstance(source, str) else str(exc)
        raise ConfigError(f"{node}.robot_description: {detail}") from exc
    except ImportError as exc:  # no pinocchio, and how to install it
        raise ConfigError(f"{node}.robot_description: {exc}") from exc


def _load_robots(sources: Mapping[str, str], base: Path | None) -> dict[str, Robot | None]:
    """Each arm section's URDF arm (None: the analytic arm), a file or text shared by several loaded once."""
    loaded: dict[str | Path, Robot] = {}
    robots: dict[str, Robot | None] = {}
    for node in ARM_SECTIONS:
        if not sources[node]:
            robots[node] = None
            continue
        source = _robot_source(node, sources[node], base)
        if source not in loaded:
            loaded[source] = _load_robot(node, source)
        robots[node] = loaded[source]
    return robots


def _arm_label(robot: Robot | None) -> str:
    return "the paper's analytic arm" if robot is None else f"{robot.name} from {robot.source}"


def _check_same_joints(robots: Mapping[str, Robot | None]) -> None:
    """The controller's and the detector's arm must have the plant's joints, in its order.

    They are compared with the plant joint by joint (a command per joint, alpha_hat per
    actuator). An analytic arm's joints are joint1, joint2: a URDF model of the analytic plant
    is accepted if it names its joints so (config/robots/paper_2dof.urdf), any other is refused.
    """
    plant = robots["arm_plant"]
    want = plant.joint_names if plant is not None else topics.JOINT_NAMES
    for node in ARM_SECTIONS[1:]:
        robot = robots[node]
        have = robot.joint_names if robot is not None else topics.JOINT_NAMES
        if have != want:
            raise ConfigError(
                f"{node}.robot_description: {_arm_label(robot)} has joints {list(have)}, arm_plant's arm "
                f"({_arm_label(plant)}) has {list(want)}; a model is compared with the plant joint by joint, so it "
                "needs the plant's joints in the plant's order")


def _with_robot(sections: dict[str, dict[str, Any]], robot: str | Path) -> dict[str, dict[str, Any]]:
    """``sections`` with ``robot`` as every arm section's robot_description.

    ``robot``: a .urdf path (relative to the working directory) or URDF text.
    """
    text = isinstance(robot, str) and robot.lstrip().startswith("<")
    description = str(robot) if text else str(Path(robot).expanduser().absolute())
    if not text and not Path(description).is_file():
        raise ConfigError(f"robot {str(robot)!r}: no such file ({description!r}); expected the .urdf file of the arm "
                          "to run (relative to the working directory) or URDF text starting with '<'")
    return {node: {**body, ROBOT_DESCRIPTION.name: description} if node in ARM_SECTIONS else body
            for node, body in sections.items()}  # a fault_detector without a section has arm_plant's


def scenario_from_mapping(document: object, source: str = "<config>", ros_typed: bool = False,
                          robot: str | Path | None = None, base: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from an already parsed parameter document (``ros_typed``: see :func:`node_values`).

    The plant's arm (:func:`arm_sources`) is loaded first: its joints size every per-joint
    value. ``robot``: a URDF (a .urdf path or its text) replacing the robot_description of
    arm_plant, ftc_controller and fault_detector, to run another arm with the document's other
    values. ``base``: the folder a relative robot_description path is relative to (the config
    file's; None: the working directory).
    """
    sections = _sections(document, source)
    for required in ("arm_plant", "ftc_controller", "trajectory_generator", "fault_injector"):
        if required not in sections:
            raise ConfigError(f"{source}: missing node section {required!r}")
    if robot is not None:
        sections = _with_robot(sections, robot)
    robots = _load_robots(arm_sources(sections), base)
    _check_same_joints(robots)
    plant_robot = robots["arm_plant"]
    joints: ArmJoints = PAPER_JOINTS if plant_robot is None else plant_robot.joint_names

    def values(node: str) -> dict[str, ParamValue]:
        return node_values(node, sections.get(node, {}), ros_typed=ros_typed, joints=joints,
                           urdf=robots.get(node) is not None)

    plant_values = values("arm_plant")
    if plant_robot is None:
        check_arm(plant_values, "arm_plant")
    plant = plant_from(plant_values, plant_robot)
    traj_values = values("trajectory_generator")
    check_trajectory(traj_values)
    traj = trajectory_config_from(traj_values)
    rec = values("bag_recorder")
    detector = detector_from(values("fault_detector"), robots["fault_detector"])
    duration = traj.duration
    if duration < plant.dt:
        raise ConfigError(
            f"trajectory_generator.duration: shorter than one step (got {duration}, dt = {plant.dt})"
        )
    return Scenario(
        plant=plant,
        trajectory=traj.source,
        duration=duration,
        fault=fault_from(values("fault_injector"), joints),
        controller=controller_from(values("ftc_controller"), robots["ftc_controller"]),
        recorder=RecorderConfig(
            output=cast(str, rec["output"]),
            storage=cast(str, rec["storage"]),
            topics=cast(tuple[str, ...], rec["topics"]),
        ),
        detector=detector,
    )


def load_scenario(path: str | Path, robot: str | Path | None = None) -> Scenario:
    """Read and check a parameter file; errors name the file, key, value and what is allowed.

    A relative robot_description path is relative to the file's folder. ``robot``: run this URDF
    arm (a .urdf path, relative to the working directory, or URDF text) with the file's other
    values: it replaces the robot_description of every section (``ftc_arm sim --robot``); the
    file's per-joint values must then fit its joints.
    """
    p = Path(path)
    document = rosyaml.load(p, what="config file").document()  # typed as rcl types it for the nodes
    scenario = scenario_from_mapping(document, str(p), ros_typed=True, robot=robot, base=p.parent)
    return replace(scenario, source=p)


def default_config_path(name: str = "paper.yaml") -> Path:
    """``config/<name>`` of a source checkout, else of the installed share directory."""
    here = Path(__file__).resolve().parents[2] / "config" / name
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("ftc_arm_ros")) / "config" / name
    except (ImportError, LookupError, OSError):  # OSError: AMENT_PREFIX_PATH unset (no ROS install)
        return here
