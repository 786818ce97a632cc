"""Load a ROS 2 parameter file (``ros__parameters`` form) into typed scenario objects.

The same YAML file is handed to the nodes with ``--ros-args --params-file``; this module
is the one place that turns it into Python objects, checking each value against the
schema in :mod:`ftc_arm_ros.core.params`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, cast

from . import rosyaml
from .arm import ArmParams, CoriolisForm
from .comparison import DEFAULT_FTSMC, DEFAULT_MRAC, DEFAULT_PID, FtsmcGains, MracGains, PidGains
from .controllers import AdaptationGains, CtcGains
from .errors import ConfigError
from .faults import DisturbanceParams, FaultTimeline, timeline_from
from .params import NODE_PARAMS, DetectorParams, ParamSpec, ParamValue, validate
from .plant import SensorNoiseParams
from .rls_ftc import DEFAULT_RLS, RlsGains
from .trajectory import SinusoidalTrajectory
from .types import Pair

WILDCARD = "/**"


@dataclass(frozen=True)
class PlantConfig:
    """What arm_plant simulates."""

    arm: ArmParams
    dt: float
    initial_state: tuple[float, float, float, float]
    disturbance: DisturbanceParams
    torque_limit: Pair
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

    @property
    def clock_every(self) -> int:
        """Steps between /clock messages (at least 1)."""
        return max(1, round(self.clock_period / self.dt))


@dataclass(frozen=True)
class ControllerConfig:
    """What ftc_controller runs; its model may differ from the plant's."""

    controller: str
    arm: ArmParams
    gains: CtcGains
    adaptation: AdaptationGains
    pid: PidGains = DEFAULT_PID
    mrac: MracGains = DEFAULT_MRAC
    ftsmc: FtsmcGains = DEFAULT_FTSMC
    rls: RlsGains = DEFAULT_RLS
    torque_limit: Pair = (0.0, 0.0)
    alpha_warn: float = 0.9
    alpha_error: float = 0.6
    state_timeout: float = 1.0
    wait_for_readers: tuple[str, ...] = ()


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


def node_values(node: str, raw: dict[str, Any], where: str | None = None,
                ros_typed: bool = False) -> dict[str, ParamValue]:
    """Validate one node's ``ros__parameters`` mapping against its schema.

    Unknown keys and missing required keys are errors; optional keys take their default.
    ``ros_typed``: the values are typed as rcl types a file (:mod:`.rosyaml`), so an integer
    where the schema wants a double is refused, as the node refuses it.
    """
    specs: tuple[ParamSpec, ...] = NODE_PARAMS[node]
    prefix = f"{where or node}."
    known = {s.name for s in specs} | {"use_sim_time"}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise ConfigError(
            f"{prefix}{unknown[0]}: unknown parameter; {node} accepts "
            + ", ".join(sorted(known))
        )
    values: dict[str, ParamValue] = {}
    for spec in specs:
        if spec.name not in raw:
            if spec.required:
                raise ConfigError(
                    f"{prefix}{spec.name}: missing; expected {spec.allowed()} ({spec.description})"
                )
            values[spec.name] = spec.default
        elif raw[spec.name] is None and spec.kind.endswith("_array"):  # rcl reads [] as "no value"; so do the nodes
            values[spec.name] = ()
        else:
            if ros_typed:
                _refuse_integers(spec, raw[spec.name], prefix)
            values[spec.name] = validate(spec, raw[spec.name], prefix)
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


def arm_from(v: dict[str, ParamValue]) -> ArmParams:
    """Arm parameters from validated plant or controller values."""
    m1, m2 = cast(Pair, v["link_masses"])
    l1, l2 = cast(Pair, v["link_lengths"])
    return ArmParams(m1, m2, l1, l2, cast(float, v["gravity"]), cast(CoriolisForm, v["coriolis"]))


def check_arm(v: dict[str, ParamValue], node: str) -> None:
    """Masses and lengths must give a finite, positive-definite inertia matrix at every q.

    Each value alone may pass its range (> 0) and still break the model: a mass of 5e-324
    makes M singular, lengths of 1e200 overflow it. det M is smallest at q2 = 0.
    """
    try:
        from .arm import ArmModel

        model = ArmModel(arm_from(v))
        worst = [model.terms(0.0, q2, 0.0, 0.0) for q2 in (0.0, 3.141592653589793)]
        ok = all(
            all(math.isfinite(x) for x in t) and t[0] > 0 and t[0] * t[2] - t[1] * t[1] > 1e-12 * t[0] * t[2]
            for t in worst
        )
    except (ValueError, OverflowError, ZeroDivisionError):
        ok = False
    if not ok:
        raise ConfigError(
            f"{node}.link_masses/link_lengths: {list(cast(Pair, v['link_masses']))} kg and "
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


def check_controller(v: dict[str, ParamValue]) -> None:
    """Rules across ftc_controller parameters that single-value checks cannot see."""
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
    initial = cast(Pair, v["alpha_initial"])
    if not all(lo <= a <= hi for a in initial):
        raise ConfigError(
            f"ftc_controller.alpha_initial: outside alpha_bounds {[lo, hi]} (got {list(initial)})"
        )


def plant_from(v: dict[str, ParamValue]) -> PlantConfig:
    """Typed plant configuration from validated arm_plant values."""
    q0 = cast(Pair, v["initial_positions"])
    v0 = cast(Pair, v["initial_velocities"])
    return PlantConfig(
        arm=arm_from(v),
        dt=cast(float, v["dt"]),
        initial_state=(q0[0], q0[1], v0[0], v0[1]),
        disturbance=DisturbanceParams(
            amplitude=cast(Pair, v["disturbance_amplitude"]),
            frequency=cast(Pair, v["disturbance_frequency"]),
            phase=cast(Pair, v["disturbance_phase"]),
            noise_std=cast(Pair, v["disturbance_noise_std"]),
            seed=cast(int, v["disturbance_seed"]),
        ),
        torque_limit=cast(Pair, v["torque_limit"]),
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
            position_std=cast(Pair, v["position_noise_std"]),
            velocity_std=cast(Pair, v["velocity_noise_std"]),
            seed=cast(int, v["noise_seed"]),
        ),
    )


def controller_from(v: dict[str, ParamValue]) -> ControllerConfig:
    """Typed controller configuration from validated ftc_controller values."""
    check_controller(v)
    return ControllerConfig(
        controller=cast(str, v["controller"]),
        arm=arm_from(v),
        gains=CtcGains(lam=cast(Pair, v["lambda"]), ks=cast(Pair, v["ks"])),
        adaptation=AdaptationGains(
            gamma=cast(Pair, v["gamma"]), bounds=cast(Pair, v["alpha_bounds"]),
            initial=cast(Pair, v["alpha_initial"]),
        ),
        pid=PidGains(kp=cast(Pair, v["pid_kp"]), ki=cast(Pair, v["pid_ki"]), kd=cast(Pair, v["pid_kd"])),
        mrac=MracGains(lam=cast(Pair, v["lambda"]), gamma=cast(Pair, v["mrac_gamma"]),
                       theta_max=cast(float, v["mrac_theta_max"]),
                       model_frequency=cast(float, v["mrac_model_frequency"])),
        torque_limit=cast(Pair, v["torque_limit"]),
        ftsmc=FtsmcGains(lam=cast(Pair, v["smc_lambda"]), k1=cast(Pair, v["smc_k1"]), k2=cast(Pair, v["smc_k2"]),
                         power=cast(float, v["smc_power"]), boundary=cast(float, v["smc_boundary"])),
        rls=RlsGains(bandwidth=cast(float, v["rls_bandwidth"]), weight=cast(float, v["rls_weight"]),
                     forgetting_time=cast(float, v["rls_forgetting_time"]),
                     bias_variance=cast(float, v["rls_bias_variance"]),
                     reset_ratio=cast(float, v["rls_reset_ratio"]), reset_floor=cast(float, v["rls_reset_floor"]),
                     reset_steps=cast(int, v["rls_reset_steps"]), integral_gain=cast(Pair, v["integral_gain"])),
        alpha_warn=cast(float, v["alpha_warn"]),
        alpha_error=cast(float, v["alpha_error"]),
        state_timeout=cast(float, v["state_timeout"]),
        wait_for_readers=cast(tuple[str, ...], v["wait_for_readers"]),
    )


def trajectory_from(v: dict[str, ParamValue]) -> SinusoidalTrajectory:
    """The sinusoidal reference from validated trajectory_generator values."""
    return SinusoidalTrajectory(
        amplitude=cast(Pair, v["amplitude"]),
        frequency=cast(Pair, v["frequency"]),
        phase=cast(Pair, v["phase"]),
        offset=cast(Pair, v["offset"]),
    )


def trajectory_config_from(v: dict[str, ParamValue]) -> TrajectoryConfig:
    """Typed trajectory_generator configuration from its validated values."""
    return TrajectoryConfig(source=trajectory_from(v), duration=cast(float, v["duration"]),
                            point_period=cast(float, v["point_period"]))


def detector_from(v: dict[str, ParamValue]) -> DetectorConfig:
    """Typed detector configuration from validated fault_detector values (their combination checked)."""
    check_arm(v, "fault_detector")
    return DetectorConfig(
        params=DetectorParams(
            alpha_threshold=cast(float, v["alpha_threshold"]), residual_floor=cast(float, v["residual_floor"]),
            hold_time=cast(float, v["hold_time"]), learning_time=cast(float, v["learning_time"]),
            filter_bandwidth=cast(float, v["filter_bandwidth"]), prior_weight=cast(float, v["prior_weight"]),
        ),
        arm=arm_from(v),
    )


def fault_from(v: dict[str, ParamValue]) -> FaultTimeline:
    """The fault timeline of validated fault_injector values; :class:`ConfigError` if they do not combine."""
    return timeline_from(v)


def scenario_from_mapping(document: object, source: str = "<config>", ros_typed: bool = False) -> Scenario:
    """Build a :class:`Scenario` from an already parsed parameter document (``ros_typed``: see :func:`node_values`)."""
    sections = _sections(document, source)
    for required in ("arm_plant", "ftc_controller", "trajectory_generator", "fault_injector"):
        if required not in sections:
            raise ConfigError(f"{source}: missing node section {required!r}")
    plant_values = node_values("arm_plant", sections["arm_plant"], ros_typed=ros_typed)
    check_arm(plant_values, "arm_plant")
    plant = plant_from(plant_values)
    traj_values = node_values("trajectory_generator", sections["trajectory_generator"], ros_typed=ros_typed)
    check_trajectory(traj_values)
    traj = trajectory_config_from(traj_values)
    rec = node_values("bag_recorder", sections.get("bag_recorder", {}), ros_typed=ros_typed)
    detector = detector_from(node_values("fault_detector", sections.get("fault_detector", {}), ros_typed=ros_typed))
    duration = traj.duration
    if duration < plant.dt:
        raise ConfigError(
            f"trajectory_generator.duration: shorter than one step (got {duration}, dt = {plant.dt})"
        )
    return Scenario(
        plant=plant,
        trajectory=traj.source,
        duration=duration,
        fault=fault_from(node_values("fault_injector", sections["fault_injector"], ros_typed=ros_typed)),
        controller=controller_from(node_values("ftc_controller", sections["ftc_controller"], ros_typed=ros_typed)),
        recorder=RecorderConfig(
            output=cast(str, rec["output"]),
            storage=cast(str, rec["storage"]),
            topics=cast(tuple[str, ...], rec["topics"]),
        ),
        detector=detector,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a parameter file; errors name the file, key, value and what is allowed."""
    p = Path(path)
    document = rosyaml.load(p, what="config file").document()  # typed as rcl types it for the nodes
    scenario = scenario_from_mapping(document, str(p), ros_typed=True)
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
