"""``ros2 launch ftc_arm_ros ftc_arm.launch.py``: the graph of ``ftc_arm run``, built when launch runs.

The same arguments as ftc_arm.launch.xml (test/test_launch.py compares them). The nodes and their
per-run parameters come from ftc_arm_ros.bringup.graph_nodes at launch time, in an
OpaqueFunction, so this file cannot drift from ``ftc_arm run`` either. launch and launch_ros
come with a ROS install; they are imported only here.
"""

from __future__ import annotations

from typing import Any

import yaml
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction, OpaqueFunction
from launch.conditions import evaluate_condition_expression
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node, PushROSNamespace
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from ftc_arm_ros.bringup import CLOCK_REMAP, graph_nodes
from ftc_arm_ros.core.params import CONTROLLER_NAMES

PACKAGE = "ftc_arm_ros"


def _yaml(value: str) -> Any:
    """A literal as the XML file's <param value=...> reads it: YAML, an empty string kept as is."""
    return yaml.safe_load(value) if value else value


def _nodes(context: LaunchContext) -> list[Any]:
    """The nodes of the run the arguments choose, in the namespace they name."""
    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    # The rules of if="$(var record)" in the XML file (launch.conditions.IfCondition).
    record = evaluate_condition_expression(context, [LaunchConfiguration("record")])
    nodes = []
    for start in graph_nodes(arg("controller"), record, arg("bag"), watcher=False):
        # NodeStart values are YAML literals, as `-p name:=value` takes them. A plain str would
        # reach the node as that string (normalize_parameter_dict yaml.dump()s it), and launch
        # refuses an empty list given directly, so each goes in parsed, as a ParameterValue.
        explicit = {name: ParameterValue(_yaml(value)) for name, value in start.parameters}
        nodes.append(Node(
            package=PACKAGE, executable=start.executable, name=start.executable, output="screen",
            parameters=[arg("params_file"), {"use_sim_time": True}, explicit],
            remappings=[CLOCK_REMAP],
            respawn=LaunchConfiguration("respawn") if start.respawnable else False,
        ))
    return [GroupAction([PushROSNamespace(arg("namespace")), *nodes])]


def generate_launch_description() -> LaunchDescription:
    """The arguments of ftc_arm.launch.xml, then the nodes they choose."""
    return LaunchDescription([
        DeclareLaunchArgument(
            "controller", default_value="ftc", choices=list(CONTROLLER_NAMES),
            description="Control law of ftc_controller (ftc_arm run --controller)"),
        DeclareLaunchArgument(
            "params_file", default_value=[FindPackageShare("ftc_arm_ros"), "/config/paper.yaml"],
            description="Parameter file every node reads first (ftc_arm run --config); launch skips a path "
                        "it cannot find with only a warning, so give an absolute one"),
        DeclareLaunchArgument(
            "record", default_value="true", choices=["true", "false"],
            description="Start bag_recorder writing the bag; the start gates wait for it only when it runs"),
        DeclareLaunchArgument(
            "bag", default_value="bag",
            description="Folder bag_recorder writes (relative to where ros2 launch runs); it must not exist yet"),
        DeclareLaunchArgument(
            "namespace", default_value="",
            description="The arm's namespace, e.g. /arm1 (empty: the root); every topic, service and the "
                        "sim clock move under it (ftc_arm run --namespace)"),
        DeclareLaunchArgument(
            "respawn", default_value="false", choices=["true", "false"],
            description="Restart arm_plant, ftc_controller, fault_injector or trajectory_generator when it exits "
                        "(never the recorder); launch restarts without limit and without a checkpoint, so a "
                        "restarted node starts afresh, unlike ftc_arm run --respawn N"),
        OpaqueFunction(function=_nodes),
    ])
