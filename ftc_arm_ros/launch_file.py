"""Writes ``launch/ftc_arm.launch.xml`` from :func:`~ftc_arm_ros.bringup.graph_nodes`.

The launch file is generated, not written by hand, so ``ros2 launch ftc_arm_ros
ftc_arm.launch.xml`` starts the nodes ``ftc_arm run`` starts, with the same per-run
parameters; ``test/test_launch.py`` fails when the committed file and :func:`render_launch_xml`
differ. Regenerate with ``python -m ftc_arm_ros.launch_file > launch/ftc_arm.launch.xml``.

No rclpy and no ``launch`` import: this runs where ROS launch is not installed. Every element
and attribute written is one the Jazzy XML frontend parses; where that is subtle the comment at
the place says which source file of ros2/launch or ros2/launch_ros (branch ``jazzy``) shows it.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from .bringup import CLOCK_REMAP, NODE_EXECUTABLES, NodeStart, graph_nodes

PACKAGE = "ftc_arm_ros"
REGENERATE = "python -m ftc_arm_ros.launch_file > launch/ftc_arm.launch.xml"
DEFAULT_PARAMS_FILE = f"$(find-pkg-share {PACKAGE})/config/paper.yaml"
USE_SIM_TIME = ("use_sim_time", "true")
"""What ``graph.ros_args`` gives every node as ``-p use_sim_time:=true`` (the graph package imports rclpy,
so it is restated here; the test compares the launch file with ``ros_args`` itself)."""

BOOL_CHOICES = ("true", "false")


@dataclass(frozen=True)
class LaunchArg:
    """One ``<arg>``: ``ros2 launch ... NAME:=VALUE``. ``default`` is launch substitution text."""

    name: str
    default: str
    description: str
    choices: tuple[str, ...] = ()


# DeclareLaunchArgument appends "Valid choices are: [...]" to the description itself
# (launch/launch/actions/declare_launch_argument.py), so the descriptions do not list them.
ARGUMENTS: tuple[LaunchArg, ...] = (
    LaunchArg("controller", "ftc", "Control law of ftc_controller (ftc_arm run --controller): a law installed "
              "here (ftc_arm laws); the file is written with those installed when it was generated"),
    LaunchArg("params_file", DEFAULT_PARAMS_FILE,
              "Parameter file every node reads first (ftc_arm run --config); launch skips a path "
              "it cannot find with only a warning, so give an absolute one"),
    LaunchArg("record", "true",
              "Start bag_recorder writing the bag; the start gates wait for it only when it runs",
              BOOL_CHOICES),
    LaunchArg("bag", "bag",
              "Folder bag_recorder writes (relative to where ros2 launch runs); it must not exist yet"),
    LaunchArg("namespace", "",
              "The arm's namespace, e.g. /arm1 (empty: the root); every topic, service and the "
              "sim clock move under it (ftc_arm run --namespace)"),
    LaunchArg("respawn", "false",
              "Restart arm_plant, ftc_controller, fault_injector or trajectory_generator when it exits "
              "(never the recorder); launch restarts without limit and without a checkpoint, so a "
              "restarted node starts afresh, unlike ftc_arm run --respawn N",
              BOOL_CHOICES),
)

# Stand-ins passed to graph_nodes, replaced by $(var ...) in the output: graph_nodes decides
# where the controller and the bag folder go, the launch file only names the argument.
_SENTINELS = {"\x00controller\x00": "$(var controller)", "\x00bag\x00": "$(var bag)"}


def _attrs(pairs: list[tuple[str, str]]) -> str:
    # The frontend drops each backslash that escapes a character in substitution text and descriptions
    # (replace_escaped_characters, launch/launch/frontend/parse_substitution.py): none may pass.
    for name, value in pairs:
        if "\\" in value:
            raise ValueError(f"{name}={value!r}: a backslash would not reach launch unchanged")
    return "".join(f" {name}={quoteattr(value)}" for name, value in pairs)


def _literal(value: str) -> str:
    """A parameter value as launch text: a sentinel becomes its ``$(var)``, the rest stays as is.

    The XML frontend reads ``$(`` as the start of a substitution, so a literal holding one
    could not pass through unchanged: refuse it rather than write something else.
    """
    if value in _SENTINELS:
        return _SENTINELS[value]
    if "$(" in value or any(s in value for s in _SENTINELS):
        raise ValueError(f"parameter value {value!r} cannot be written literally in a launch file")
    return value


def _node(start: NodeStart, condition: tuple[str, str] | None) -> Iterator[str]:
    exe = start.executable
    attrs = [("pkg", PACKAGE), ("exec", exe), ("name", exe), ("output", "screen")]
    if start.respawnable:
        # ExecuteProcess.parse reads respawn as a substitution and ExecuteLocal coerces it to
        # bool when the node starts (launch/launch/actions/execute_process.py, execute_local.py):
        # $(var respawn) works, unlike respawn_max_retries, which must be a literal int.
        attrs.append(("respawn", "$(var respawn)"))
    if condition is not None:
        # Action.parse: if/unless on any action, evaluated as true/1/false/0 after strip().lower()
        # (launch/launch/action.py, conditions/evaluate_condition_expression_impl.py).
        attrs.append(condition)
    yield f"    <node{_attrs(attrs)}>"
    # Node.parse_nested_parameters (launch_ros/launch_ros/actions/node.py): `from` alone is a
    # parameter file; `name`+`value` alone is one parameter whose value is read by YAML rules
    # (get_attr(data_type=None), type_utils.coerce_to_type), as rcl reads `-p name:=value`.
    # value="[]" stays an empty list through ParameterValue and evaluate_parameter_dict and is
    # written to the node's parameter file as `[]` (evaluate_parameters.py), which rcl hands the
    # node as "not set": nodes/parameters.py's ros_value reads that as the empty string array
    # (test_launch.py checks this against rcl: test_launch_parameters_override_the_parameter_file_in_rcl).
    yield f"      <param{_attrs([('from', '$(var params_file)')])}/>"
    for name, value in (USE_SIM_TIME, *start.parameters):
        yield f"      <param{_attrs([('name', name), ('value', _literal(value))])}/>"
    yield f"      <remap{_attrs([('from', CLOCK_REMAP[0]), ('to', CLOCK_REMAP[1])])}/>"
    yield "    </node>"


def _arg(arg: LaunchArg) -> Iterator[str]:
    attrs = _attrs([("name", arg.name), ("default", arg.default), ("description", arg.description)])
    if not arg.choices:
        yield f"  <arg{attrs}/>"
        return
    # The XML form of DeclareLaunchArgument's choices is <choice value=.../> children, not an
    # attribute (DeclareLaunchArgument.parse; launch_xml/test/launch_xml/test_arg.py).
    yield f"  <arg{attrs}>"
    for choice in arg.choices:
        yield f"    <choice{_attrs([('value', choice)])}/>"
    yield "  </arg>"


def _graph() -> Iterator[str]:
    """The nodes with a recorder and without it: a node the same in both appears once."""
    controller, bag = _SENTINELS
    with_rec = {n.executable: n for n in graph_nodes(controller, True, bag, watcher=False)}
    without = {n.executable: n for n in graph_nodes(controller, False, bag, watcher=False)}
    used = {v for n in (*with_rec.values(), *without.values()) for _, v in n.parameters}
    missing = [s for s in _SENTINELS if s not in used]
    if missing:
        raise ValueError(f"graph_nodes no longer uses {[_SENTINELS[s] for s in missing]}; update ARGUMENTS")
    order = [*NODE_EXECUTABLES, *(e for e in [*with_rec, *without] if e not in NODE_EXECUTABLES)]
    for exe in dict.fromkeys(order):
        a, b = with_rec.get(exe), without.get(exe)
        if a is not None and a == b:
            yield from _node(a, None)
            continue
        if a is not None:
            yield from _node(a, ("if", "$(var record)"))
        if b is not None:
            yield from _node(b, ("unless", "$(var record)"))


def render_launch_xml() -> str:
    """The launch file's text, the same on every call (the test compares it byte for byte)."""
    comment = (
        "Generated from ftc_arm_ros/bringup.py by ftc_arm_ros/launch_file.py; do not edit.\n"
        f"     Regenerate: {REGENERATE}\n"
        f"     ros2 launch {PACKAGE} ftc_arm.launch.xml [controller:=ctc] [record:=false] [bag:=DIR]\n"
        "       [params_file:=FILE] [namespace:=/arm1] [respawn:=true] starts the graph of ftc_arm run."
    )
    if "--" in comment:  # not allowed inside an XML comment
        raise ValueError("the header comment may not hold '--'")
    lines = ['<?xml version="1.0"?>', f"<!-- {comment} -->", "<launch>"]
    for arg in ARGUMENTS:
        lines += _arg(arg)
    # A scoped group (GroupAction's default, launch/launch/actions/group_action.py) pops the
    # pushed namespace at its end. push-ros-namespace and push_ros_namespace are both exposed in
    # Jazzy (launch_ros/launch_ros/actions/push_ros_namespace.py); an empty namespace pushes "/"
    # (prefix_namespace + make_namespace_absolute, and the case push_ns='' -> '/' of
    # test_launch_ros/test/test_launch_ros/actions/test_push_ros_namespace.py).
    lines.append("  <group>")
    lines.append(f"    <push-ros-namespace{_attrs([('namespace', '$(var namespace)')])}/>")
    lines += _graph()
    lines.append("  </group>")
    lines.append("</launch>")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(render_launch_xml(), end="")
