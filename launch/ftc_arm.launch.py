"""``ros2 launch ftc_arm_ros ftc_arm.launch.py``: the graph of ``ftc_arm run``, built when launch runs.

The arguments are ftc_arm.launch.xml's, from the one list of them (launch_file.ARGUMENTS). The nodes and their
per-run parameters come from ftc_arm_ros.bringup.graph_nodes at launch time, in an
OpaqueFunction, so this file cannot drift from ``ftc_arm run`` either. launch and launch_ros
come with a ROS install; they are imported only here.
"""

from __future__ import annotations

import re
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
from ftc_arm_ros.launch_file import ARGUMENTS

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


def _default(text: str) -> Any:
    """An argument's default, written as launch text for the XML file, as Python launch substitutions.

    ``$(find-pkg-share PKG)`` at the start is the only substitution the defaults use; any other
    is refused here rather than passed on as a literal.
    """
    found = re.fullmatch(r"\$\(find-pkg-share ([\w-]+)\)(.*)", text)
    if found:
        return [FindPackageShare(found[1]), found[2]]
    if "$(" in text:
        raise ValueError(f"launch default {text!r}: only $(find-pkg-share PKG) is translated")
    return text


def generate_launch_description() -> LaunchDescription:
    """The arguments of ftc_arm.launch.xml (one list: launch_file.ARGUMENTS), then the nodes they choose."""
    declared = [DeclareLaunchArgument(arg.name, default_value=_default(arg.default), description=arg.description,
                                      **({"choices": list(arg.choices)} if arg.choices else {}))
                for arg in ARGUMENTS]
    return LaunchDescription([*declared, OpaqueFunction(function=_nodes)])
