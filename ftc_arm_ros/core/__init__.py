"""Pure numerical core: arm model, faults, controllers, simulation and metrics.

Nothing in this package imports rclpy, so it runs and tests on any Python with numpy.
The names below are its public API; the other modules' names are for the package itself.
"""

from .config import ControllerConfig, PlantConfig, Scenario, TrajectoryConfig, default_config_path, load_scenario
from .errors import CheckpointError, ConfigError, FtcArmError, MetricsError, ParamFileError, SimulationError
from .params import CONTROLLER_NAMES, EXECUTOR_NAMES, NODE_PARAMS, ParamSpec, ParamValue
from .simulation import SimulationResult, result_report, simulate
from .stamps import NS_PER_S, from_stamp, split_ns, stamp_ns, to_ns
from .types import FloatArray, Pair

__all__ = [
    "CONTROLLER_NAMES",
    "EXECUTOR_NAMES",
    "NODE_PARAMS",
    "NS_PER_S",
    "CheckpointError",
    "ConfigError",
    "ControllerConfig",
    "FloatArray",
    "FtcArmError",
    "MetricsError",
    "Pair",
    "ParamFileError",
    "ParamSpec",
    "ParamValue",
    "PlantConfig",
    "Scenario",
    "SimulationError",
    "SimulationResult",
    "TrajectoryConfig",
    "default_config_path",
    "from_stamp",
    "load_scenario",
    "result_report",
    "simulate",
    "split_ns",
    "stamp_ns",
    "to_ns",
]
