"""Pure numerical core: arm model, faults, controllers, simulation and metrics.

Nothing in this package imports rclpy, so it runs and tests on any Python with numpy.
The names below are its public API; the other modules' names are for the package itself.
"""

from .config import ControllerConfig, PlantConfig, Scenario, TrajectoryConfig, default_config_path, load_scenario
from .errors import CheckpointError, ConfigError, FtcArmError, MetricsError, ParamFileError, SimulationError
from .faults import NO_FAULT, PROFILES, FaultState, FaultTimeline, describe, step_fault, timeline_from
from .lawplugin import EffectiveGains, LawError, LawPlugin, PluginError
from .params import CONTROLLER_NAMES, EXECUTOR_NAMES, ParamSpec, ParamValue
from .plant import Actuation, Plant, SensorNoise, SensorNoiseParams
from .registry import get_law, law_names
from .schema import NODE_PARAMS
from .simulation import SimulationResult, detection_report, early_stop_hint, result_report, simulate
from .stamps import NS_PER_S, from_stamp, split_ns, stamp_ns, to_ns
from .types import FloatArray, Pair

__all__ = [
    "CONTROLLER_NAMES",
    "EXECUTOR_NAMES",
    "NODE_PARAMS",
    "NO_FAULT",
    "NS_PER_S",
    "PROFILES",
    "Actuation",
    "CheckpointError",
    "ConfigError",
    "ControllerConfig",
    "EffectiveGains",
    "FaultState",
    "FaultTimeline",
    "FloatArray",
    "FtcArmError",
    "LawError",
    "LawPlugin",
    "MetricsError",
    "Pair",
    "ParamFileError",
    "ParamSpec",
    "ParamValue",
    "Plant",
    "PlantConfig",
    "PluginError",
    "Scenario",
    "SensorNoise",
    "SensorNoiseParams",
    "SimulationError",
    "SimulationResult",
    "TrajectoryConfig",
    "default_config_path",
    "describe",
    "detection_report",
    "early_stop_hint",
    "from_stamp",
    "get_law",
    "law_names",
    "load_scenario",
    "result_report",
    "simulate",
    "split_ns",
    "stamp_ns",
    "step_fault",
    "timeline_from",
    "to_ns",
]
