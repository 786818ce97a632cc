"""rclpy nodes, one per file, each a thin translation between messages and the core.

The names below are its public API (the six nodes, the QoS every reader must match, the
plant's status and the parent-death variable of ``ftc_arm run``). They load on first use, so
that one of them (say the QoS profiles, for ``ftc_arm fault``) does not import every node.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import exports

if TYPE_CHECKING:
    from .arm_plant import ArmPlant
    from .bag_recorder import BagRecorder
    from .fault_detector import FaultDetectorNode
    from .fault_injector import FaultInjector
    from .ftc_controller import FtcControllerNode
    from .lifecycle import PARENT_PID_ENV, run_node
    from .plant_status import PlantStatus
    from .qos import CLOCK_QOS, LATCHED_QOS, STATUS_QOS, STEP_QOS
    from .trajectory_generator import TrajectoryGenerator

_HOME = {
    "ArmPlant": "arm_plant", "BagRecorder": "bag_recorder", "FaultInjector": "fault_injector",
    "FaultDetectorNode": "fault_detector",
    "FtcControllerNode": "ftc_controller", "TrajectoryGenerator": "trajectory_generator",
    "PARENT_PID_ENV": "lifecycle", "run_node": "lifecycle",
    "PlantStatus": "plant_status",
    "CLOCK_QOS": "qos", "LATCHED_QOS": "qos", "STATUS_QOS": "qos", "STEP_QOS": "qos", "STEP_READER_QOS": "qos",
}
"""The module each public name lives in."""

__all__ = [
    "CLOCK_QOS",
    "LATCHED_QOS",
    "PARENT_PID_ENV",
    "STATUS_QOS",
    "STEP_QOS",
    "STEP_READER_QOS",
    "ArmPlant",
    "BagRecorder",
    "FaultDetectorNode",
    "FaultInjector",
    "FtcControllerNode",
    "PlantStatus",
    "TrajectoryGenerator",
    "run_node",
]

__getattr__ = exports(__name__, _HOME)
