"""``ros2 launch ftc_arm_ros ftc_arm.launch.xml`` starts the graph ``ftc_arm run`` starts.

ROS launch cannot be installed here, so a small evaluator below reads exactly the XML subset the
file uses, with the semantics of the Jazzy parser (ros2/launch, ros2/launch_ros, branch jazzy;
each rule names its source), and fails on anything else rather than skip it. What it starts is
compared with what ``graph.ros_args`` gives each node process of ``ftc_arm run``: two independent
paths to the same graph, not the launch file against itself.
"""

from __future__ import annotations

import array
import ast
import re
import runpy
import sys
import types
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import yaml

from ftc_arm_ros.bringup import NODE_EXECUTABLES, RESPAWNABLE, graph_nodes
from ftc_arm_ros.core.config import default_config_path, load_scenario
from ftc_arm_ros.core.params import CONTROLLER_NAMES
from ftc_arm_ros.launch_file import REGENERATE, render_launch_xml

pytestmark = pytest.mark.graph

REPO = Path(__file__).resolve().parents[1]
LAUNCH_XML = REPO / "launch" / "ftc_arm.launch.xml"
LAUNCH_PY = REPO / "launch" / "ftc_arm.launch.py"
SETUP_PY = REPO / "setup.py"
PACKAGE = "ftc_arm_ros"
# A source checkout stands in for the installed share directory, as default_config_path() does
# (test_colcon.py checks that the install holds every path the launch file names).
SHARES = {PACKAGE: REPO}
OTHER_CONFIG = REPO / "config" / ".." / "config" / "paper.yaml"


def test_committed_launch_file_is_generated_from_bringup() -> None:
    assert LAUNCH_XML.read_text() == render_launch_xml(), (
        f"{LAUNCH_XML.relative_to(REPO)} is stale or edited by hand; regenerate it: {REGENERATE}")


# --- the evaluator -----------------------------------------------------------------------------


class LaunchFileError(AssertionError):
    """The launch file uses something the evaluator does not know: teach it, never skip it."""


class ArgumentRefusedError(ValueError):
    """ros2 launch would refuse these arguments too (a value outside the choices, a bad namespace)."""


class UndeclaredArgumentError(AssertionError):
    """The test names an argument the file does not declare (ros2 launch would just ignore it)."""


@dataclass(frozen=True)
class Started:
    """One node process as ROS sees it: what runs, its name, namespace, parameters, remappings."""

    executable: str
    name: str
    namespace: str
    params_files: tuple[str, ...]
    params: dict[str, Any]
    remaps: tuple[tuple[str, str], ...]
    respawn: bool


_SUBSTITUTION = re.compile(r"\$\(([^()$]*)\)")
_TRUE, _FALSE = ("true", "1"), ("false", "0")


def _attributes(el: ET.Element, required: set[str], optional: frozenset[str] = frozenset()) -> dict[str, str]:
    """The element's attributes, failing on a missing or an unknown one (launch_xml's Entity
    fails on unknown ones too: assert_entity_completely_parsed, launch_xml/launch_xml/entity.py)."""
    keys = set(el.attrib)
    if not required <= keys or not keys <= required | optional:
        raise LaunchFileError(f"<{el.tag}> has attributes {sorted(keys)}; the evaluator knows "
                              f"{sorted(required)} + optional {sorted(optional)}")
    if (el.text or "").strip() or any((c.tail or "").strip() for c in el):
        raise LaunchFileError(f"<{el.tag}> holds text")
    return dict(el.attrib)


def _leaf(el: ET.Element, required: set[str]) -> dict[str, str]:
    if len(el):
        raise LaunchFileError(f"<{el.tag}> may not have children here")
    return _attributes(el, required)


def _push(base: str | None, pushed: str) -> str:
    """PushROSNamespace.execute: prefix_namespace, make_namespace_absolute, validate_namespace
    (launch_ros/launch_ros/actions/push_ros_namespace.py, utilities/namespace_utils.py)."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    combined = pushed if not base or pushed.startswith("/") else ("" if base == "/" else base) + "/" + pushed
    if combined != "/":
        combined = combined.rstrip("/")
    ns = combined if combined.startswith("/") else "/" + combined
    try:
        validate_namespace(ns)
    except InvalidNamespaceException as exc:
        raise ArgumentRefusedError(str(exc)) from None
    return ns


def _check_value_type(value: Any, text: str) -> Any:
    """is_instance_of_valid_type (launch/launch/utilities/type_utils.py): a scalar or a uniform list."""
    scalars = (bool, int, float, str)
    if isinstance(value, list):
        if value and not all(type(v) is type(value[0]) and isinstance(v, scalars) for v in value):
            raise LaunchFileError(f"parameter value {text!r} is not a uniform list")
        return value
    if not isinstance(value, scalars):
        raise LaunchFileError(f"parameter value {text!r} reads as {type(value).__name__}, which launch refuses")
    return value


class XmlLaunch:
    """Evaluates ftc_arm.launch.xml for a set of ``name:=value`` arguments, as ros2 launch would."""

    def __init__(self, path: Path, shares: Mapping[str, Path]) -> None:
        self.root = ET.parse(path).getroot()
        self.shares = shares

    def run(self, given: Mapping[str, str]) -> list[Started]:
        """The nodes started, in launch order."""
        root = self.root
        if root.tag != "launch":
            raise LaunchFileError(f"root element <{root.tag}>, not <launch>")
        _attributes(root, set())
        configs: dict[str, str] = {}
        declared: list[str] = []
        started: list[Started] = []
        for el in root:
            if el.tag == "arg":
                declared.append(self._arg(el, given, configs))
            elif el.tag == "group":
                started += self._group(el, configs, None)
            else:
                raise LaunchFileError(f"<{el.tag}> under <launch>")
        unknown = set(given) - set(declared)
        if unknown:
            raise UndeclaredArgumentError(f"no such argument(s) {sorted(unknown)}; declared: {declared}")
        return started

    def _subst(self, text: str, configs: Mapping[str, str]) -> tuple[str, bool]:
        """The text with $(var X) and $(find-pkg-share P) performed; True if it held any."""
        if "\\" in text:
            raise LaunchFileError(f"{text!r}: escapes are not evaluated here")
        out: list[str] = []
        pos = 0
        literals: list[str] = []
        for m in _SUBSTITUTION.finditer(text):
            literals.append(text[pos:m.start()])
            out.append(literals[-1])
            kind, *args = m.group(1).split(" ")
            if kind == "var" and len(args) == 1:
                if args[0] not in configs:
                    raise LaunchFileError(f"$(var {args[0]}) before any <arg name={args[0]!r}>")
                out.append(configs[args[0]])
            elif kind == "find-pkg-share" and len(args) == 1 and args[0] in self.shares:
                out.append(str(self.shares[args[0]]))
            else:
                raise LaunchFileError(f"substitution $({m.group(1)}) is not evaluated here")
            pos = m.end()
        literals.append(text[pos:])
        out.append(literals[-1])
        if any("$(" in s for s in literals):
            raise LaunchFileError(f"{text!r}: a '$(' that is not a known substitution")
        return "".join(out), pos > 0

    def _arg(self, el: ET.Element, given: Mapping[str, str], configs: dict[str, str]) -> str:
        """DeclareLaunchArgument.parse/execute (launch/launch/actions/declare_launch_argument.py)."""
        a = _attributes(el, {"name", "default", "description"})
        choices = []
        for child in el:
            if child.tag != "choice":
                raise LaunchFileError(f"<{child.tag}> in <arg>")
            choices.append(_leaf(child, {"value"})["value"])
        name = a["name"]
        value = given[name] if name in given else self._subst(a["default"], configs)[0]
        if choices and value not in choices:
            raise ArgumentRefusedError(f"{name}:={value} is not one of {choices}")
        configs[name] = value
        return name

    def _group(self, el: ET.Element, outer: Mapping[str, str], ns: str | None) -> list[Started]:
        """A scoped GroupAction: what it pushes ends with it (launch/launch/actions/group_action.py)."""
        _attributes(el, set())
        configs = dict(outer)
        started: list[Started] = []
        for child in el:
            if child.tag in ("push-ros-namespace", "push_ros_namespace"):
                ns = _push(ns, self._subst(_leaf(child, {"namespace"})["namespace"], configs)[0])
            elif child.tag == "node":
                node = self._node(child, configs, ns)
                if node is not None:
                    started.append(node)
            elif child.tag == "group":
                started += self._group(child, configs, ns)
            else:
                raise LaunchFileError(f"<{child.tag}> in <group>")
        return started

    def _condition(self, a: Mapping[str, str], configs: Mapping[str, str]) -> bool:
        """Action.parse and evaluate_condition_expression (launch/launch/action.py, conditions/)."""
        if "if" in a and "unless" in a:
            raise LaunchFileError("if and unless on one element")
        for key, want in (("if", True), ("unless", False)):
            if key in a:
                text = self._subst(a[key], configs)[0].strip().lower()
                if text not in _TRUE + _FALSE:
                    raise ArgumentRefusedError(f"{key}={a[key]!r} is {text!r}, not true/false/1/0")
                return (text in _TRUE) == want
        return True

    def _value(self, text: str, configs: Mapping[str, str]) -> Any:
        """A <param value>: YAML after substitution, an empty string kept (Node.parse_nested_parameters,
        ParameterValue, type_utils.coerce_to_type/perform_typed_substitution)."""
        performed, had = self._subst(text, configs)
        if not performed:
            return performed
        try:
            value = yaml.safe_load(performed)
        except yaml.YAMLError:
            if had:
                raise ArgumentRefusedError(f"{text!r} -> {performed!r} is not YAML") from None
            return performed  # get_attr(can_be_str=True) keeps the text
        return _check_value_type(value, performed)

    def _node(self, el: ET.Element, configs: Mapping[str, str], ns: str | None) -> Started | None:
        """A launch_ros Node (launch_ros/launch_ros/actions/node.py; respawn: execute_process.py)."""
        # Everything is read and performed even when the condition skips the node, so a part the
        # evaluator does not know fails in every argument set, not only in those that start it.
        a = _attributes(el, {"pkg", "exec", "name", "output"}, frozenset({"respawn", "if", "unless"}))
        wanted = self._condition(a, configs)
        if self._subst(a["pkg"], configs)[0] != PACKAGE:
            raise LaunchFileError(f"pkg={a['pkg']!r}: only {PACKAGE}'s executables are known here")
        respawn = False
        if "respawn" in a:
            text = self._subst(a["respawn"], configs)[0]
            # coerce_to_type(value, bool): '1'/'0' first, then YAML, which must give a bool
            loaded = yaml.safe_load({"1": "true", "0": "false"}.get(text, text))
            if not isinstance(loaded, bool):
                raise ArgumentRefusedError(f"respawn={text!r} is not a bool")
            respawn = loaded
        files: list[str] = []
        params: dict[str, Any] = {}
        remaps: list[tuple[str, str]] = []
        for child in el:
            if child.tag == "param" and "from" in child.attrib:
                path = self._subst(_leaf(child, {"from"})["from"], configs)[0]
                # Node._perform_substitutions skips a path that is not a file, with only a warning
                if Path(path).is_file():
                    files.append(path)
            elif child.tag == "param":
                p = _leaf(child, {"name", "value"})
                params[self._subst(p["name"], configs)[0]] = self._value(p["value"], configs)
            elif child.tag == "remap":
                r = _leaf(child, {"from", "to"})
                remaps.append((self._subst(r["from"], configs)[0], self._subst(r["to"], configs)[0]))
            else:
                raise LaunchFileError(f"<{child.tag}> in <node>")
        self._subst(a["output"], configs)
        if not wanted:
            return None
        return Started(
            executable=self._subst(a["exec"], configs)[0], name=self._subst(a["name"], configs)[0],
            namespace=ns if ns is not None else "/", params_files=tuple(files), params=params,
            remaps=tuple(remaps), respawn=respawn)


# --- what ftc_arm run starts -------------------------------------------------------------------


@dataclass(frozen=True)
class RunChoice:
    """The same choice as ``ftc_arm run`` options: --config, --controller, --namespace, --respawn."""

    controller: str = "ftc"
    config: Path = field(default_factory=default_config_path)
    record: bool = True
    bag: str = "bag"
    namespace: str = "/"
    respawn: bool = False


def _from_ros_args(executable: str, argv: list[str], respawn: bool) -> Started:
    """A node process's ``--ros-args`` read back as rcl reads them (``-p`` values are YAML)."""
    assert argv[0] == "--ros-args" and len(argv) % 2 == 1, argv
    files: list[str] = []
    params: dict[str, Any] = {}
    remaps: list[tuple[str, str]] = []
    ns = "/"
    targets: list[str] = []
    for flag, value in zip(argv[1::2], argv[2::2], strict=True):
        if flag == "--params-file":
            files.append(value)
        elif flag == "-p":
            key, sep, literal = value.partition(":=")
            node, colon, name = key.rpartition(":")
            assert sep, value
            if colon:
                targets.append(node)
            params[name] = yaml.safe_load(literal)
        elif flag == "-r":
            src, sep, dst = value.partition(":=")
            assert sep, value
            if src == "__ns":
                ns = dst
            else:
                remaps.append((src, dst))
        else:
            raise AssertionError(f"unexpected ROS argument {flag} {value}")
    # A `-p node:name:=value` counts only for the node it names: its name, /**/name or its full name.
    mine = {executable, f"/**/{executable}", f"{ns.rstrip('/')}/{executable}"}
    assert set(targets) <= mine, f"{executable} is given parameters of {set(targets) - mine}"
    return Started(executable, executable, ns, tuple(files), params, tuple(remaps), respawn)


def run_graph(choice: RunChoice) -> list[Started]:
    """What ``ftc_arm run`` gives each node process for this choice (graph.ros_args), minus its watcher."""
    from ftc_arm_ros.graph import ros_args

    return [_from_ros_args(start.executable, ros_args(choice.config, start.ros_overrides(), choice.namespace),
                           respawn=choice.respawn and start.executable in RESPAWNABLE)
            for start in graph_nodes(choice.controller, choice.record, choice.bag, watcher=False)]


def launch_graph(given: Mapping[str, str]) -> list[Started]:
    started = XmlLaunch(LAUNCH_XML, SHARES).run(given)
    names = [s.executable for s in started]
    assert len(names) == len(set(names)), f"a node starts twice: {names}"
    return started


def by_exe(nodes: list[Started]) -> dict[str, Started]:
    return {n.executable: n for n in nodes}


CASES: list[tuple[dict[str, str], RunChoice]] = [
    ({}, RunChoice()),
    ({"controller": "ctc", "record": "false", "namespace": "/arm1", "respawn": "true"},
     RunChoice(controller="ctc", record=False, namespace="/arm1", respawn=True)),
    # Another spelling of an existing file: launch passes a params_file it cannot find over.
    ({"controller": "pid_fc", "params_file": str(OTHER_CONFIG), "bag": "/data/run7/bag", "namespace": "arm2/"},
     RunChoice(controller="pid_fc", config=OTHER_CONFIG, bag="/data/run7/bag", namespace="arm2/")),
    ({"controller": "mrac_pid", "record": "false", "namespace": "fleet/arm3"},
     RunChoice(controller="mrac_pid", record=False, namespace="fleet/arm3")),
    ({"controller": "ftsmc_fc", "record": "true", "namespace": "/", "respawn": "false", "bag": "b2"},
     RunChoice(controller="ftsmc_fc", bag="b2")),
    ({"controller": "ftc_rls", "namespace": "/arm4"}, RunChoice(controller="ftc_rls", namespace="/arm4")),
    ({"controller": "ctc_i"}, RunChoice(controller="ctc_i")),
    ({"controller": "ftc_i", "record": "false"}, RunChoice(controller="ftc_i", record=False)),
]


@pytest.mark.parametrize(("given", "choice"), CASES,
                         ids=[" ".join(f"{k}:={v}" for k, v in g.items()) or "defaults" for g, _ in CASES])
def test_launch_file_starts_what_ftc_arm_run_starts(given: dict[str, str], choice: RunChoice) -> None:
    launched, run = by_exe(launch_graph(given)), by_exe(run_graph(choice))
    assert list(launched) == list(run), "different nodes (or order)"
    for exe, node in launched.items():
        assert node == run[exe], f"{exe} differs:\n launch {node}\n run    {run[exe]}"


def test_every_node_of_a_run_is_launched_and_all_controllers_are_covered() -> None:
    assert set(by_exe(launch_graph({}))) == set(NODE_EXECUTABLES)
    assert set(by_exe(launch_graph({"record": "false"}))) == set(NODE_EXECUTABLES) - {"bag_recorder"}
    assert {c.controller for _, c in CASES} == set(CONTROLLER_NAMES)


@pytest.mark.parametrize("given", [
    {"record": "yes"}, {"respawn": "maybe"}, {"namespace": "/arm 1"}, {"namespace": "/9arm"},
])  # not controller:=pid: any law name passes launch (one installed later too); ftc_controller refuses it
def test_arguments_ros2_launch_refuses_are_refused(given: dict[str, str]) -> None:
    with pytest.raises(ArgumentRefusedError):
        launch_graph(given)


def test_an_undeclared_argument_fails_the_evaluator() -> None:
    with pytest.raises(UndeclaredArgumentError):
        launch_graph({"colour": "red"})


@pytest.mark.parametrize(("old", "new"), [
    ("<group>", '<group>\n    <let name="x" value="1"/>'),
    ('exec="arm_plant" name="arm_plant"', 'exec="arm_plant" name="arm_plant" namespace="ns"'),
    ('value="mcap"', 'value="$(env STORAGE)"'),
    ('<param name="storage" value="mcap"/>', '<param name="storage" value="mcap" type="str"/>'),
    ('<remap from="/clock" to="clock"/>\n    </node>\n  </group>', '<remap from="/clock" to="clock"/>\n'
     '      <env name="A" value="1"/>\n    </node>\n  </group>'),
    ('<arg name="bag"', '<arg name="bag" scope="x"'),
    ('$(var respawn)', '$(var respawns)'),
])
def test_evaluator_fails_on_what_it_does_not_know(tmp_path: Path, old: str, new: str) -> None:
    text = LAUNCH_XML.read_text()
    assert old in text
    path = tmp_path / "changed.launch.xml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(LaunchFileError):
        XmlLaunch(path, SHARES).run({})


def _setup_console_scripts() -> list[str]:
    """The console scripts setup.py declares, from running its own code (setup() itself stubbed)."""
    seen: dict[str, Any] = {}
    stand_in = types.ModuleType("setuptools")
    stand_in.setup = lambda **kw: seen.update(kw)  # type: ignore[attr-defined]
    stand_in.find_packages = lambda **kw: []  # type: ignore[attr-defined]
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(sys.modules, "setuptools", stand_in)
        runpy.run_path(str(SETUP_PY), run_name="__main__")
    scripts: list[str] = seen["entry_points"]["console_scripts"]
    return scripts


def test_setup_py_takes_the_node_scripts_from_the_one_node_list() -> None:
    from ftc_arm_ros import nodes
    from ftc_arm_ros.bringup import NODE_CLASSES, console_script

    assert _setup_console_scripts() == ["ftc_arm = ftc_arm_ros.cli:main", *map(console_script, NODE_CLASSES)]
    for exe, cls in NODE_CLASSES.items():  # each class is the node of that name, in that module
        assert getattr(nodes, cls).__module__ == f"ftc_arm_ros.nodes.{exe}"


def test_every_exec_is_a_console_script_and_names_are_the_executables() -> None:
    scripts = {line.split("=")[0].strip() for line in _setup_console_scripts()}
    nodes = list(ET.parse(LAUNCH_XML).getroot().iter("node"))
    assert nodes
    for node in nodes:
        assert node.get("pkg") == PACKAGE
        assert node.get("exec") in scripts, f"{node.get('exec')} is not a console script of setup.py"
        assert node.get("name") == node.get("exec")


# --- the launch file's parameters as rcl hands them to a node -----------------------------------


def _launch_ros_argv(node: Started, tmp: Path) -> list[str]:
    """The command line launch_ros's Node builds (launch_ros/launch_ros/actions/node.py): name and
    namespace remaps, the parameter files, then one file per <param name value> written as
    _create_params_file_from_dict does (keyed by the full node name), then the remappings."""
    fqn = f"{node.namespace.rstrip('/')}/{node.name}"
    argv = [node.executable, "--ros-args", "-r", f"__node:={node.name}", "-r", f"__ns:={node.namespace}"]
    for f in node.params_files:
        argv += ["--params-file", f]
    for i, (name, value) in enumerate(node.params.items()):
        path = tmp / f"launch_params_{node.name}_{i}"
        path.write_text(yaml.dump({fqn: {"ros__parameters": {name: value}}}, default_flow_style=False))
        argv += ["--params-file", str(path)]
    for src, dst in node.remaps:
        argv += ["-r", f"{src}:={dst}"]
    return argv


def _seen_by_node(node: Started, argv: list[str]) -> tuple[str, dict[str, Any]]:
    """The node's full name and what declaring each explicit parameter gives it."""
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    kinds = {bool: Parameter.Type.BOOL, int: Parameter.Type.INTEGER, str: Parameter.Type.STRING,
             list: Parameter.Type.STRING_ARRAY}
    context = rclpy.Context()
    rclpy.init(args=argv, context=context)
    try:
        ros_node = Node(node.name, context=context)
        try:
            seen: dict[str, Any] = {}
            for name, value in node.params.items():
                if ros_node.has_parameter(name):  # use_sim_time: every node declares it
                    got = ros_node.get_parameter(name).value
                else:
                    got = ros_node.declare_parameter(name, kinds[type(value)]).value
                if isinstance(got, (array.array, tuple)):
                    got = list(got)
                # An empty YAML list reaches the node as "not set": the nodes read that as the
                # empty string array (nodes/parameters.py, ros_value).
                seen[name] = [] if got is None and isinstance(value, list) else got
            return ros_node.get_fully_qualified_name(), seen
        finally:
            ros_node.destroy_node()  # type: ignore[no-untyped-call]  # rclpy leaves it unannotated
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("given", [{}, {"record": "false"}, {"record": "false", "namespace": "/arm1"}])
def test_launch_parameters_override_the_parameter_file_in_rcl(tmp_path: Path, given: dict[str, str]) -> None:
    """The per-run values win over config/paper.yaml's, the empty lists included."""
    for node in launch_graph(given):
        full_name, seen = _seen_by_node(node, _launch_ros_argv(node, tmp_path))
        assert full_name == f"{node.namespace.rstrip('/')}/{node.name}"
        assert seen == node.params, node.executable


def _overrides_in_rcl(name: str, argv: list[str]) -> tuple[str, dict[str, tuple[Any, Any]]]:
    """The node's full name and every parameter override rcl resolves for it, as (type, value)."""
    import rclpy
    from rclpy.node import Node

    context = rclpy.Context()
    rclpy.init(args=argv, context=context)
    try:
        ros_node = Node(name, context=context)
        try:
            found = {key: (p.type_, list(p.value) if isinstance(p.value, (array.array, list, tuple)) else p.value)
                     for key, p in ros_node._parameter_overrides.items()}
            return ros_node.get_fully_qualified_name(), found
        finally:
            ros_node.destroy_node()  # type: ignore[no-untyped-call]  # rclpy leaves it unannotated
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize(("given", "choice"), CASES,
                         ids=[" ".join(f"{k}:={v}" for k, v in g.items()) or "defaults" for g, _ in CASES])
def test_rcl_gives_each_node_the_same_parameters_both_ways(tmp_path: Path, given: dict[str, str],
                                                           choice: RunChoice) -> None:
    """The parameter files of launch and the ``-p`` of ftc_arm run resolve to the same overrides,
    the parameter file's values and the empty lists included, root namespace or not."""
    from ftc_arm_ros.graph import ros_args

    launched = by_exe(launch_graph(given))
    for start in graph_nodes(choice.controller, choice.record, choice.bag, watcher=False):
        exe = start.executable
        via_launch = _overrides_in_rcl(exe, _launch_ros_argv(launched[exe], tmp_path))
        via_run = _overrides_in_rcl(exe, [exe, *ros_args(choice.config, start.ros_overrides(), choice.namespace)])
        assert via_launch == via_run, exe


# --- ftc_arm.launch.py -------------------------------------------------------------------------


Declared = tuple[str, str, str, tuple[str, ...]]


def _xml_arguments() -> list[Declared]:
    return [(a.attrib["name"], a.attrib["default"], a.attrib["description"],
             tuple(c.attrib["value"] for c in a.iter("choice")))
            for a in ET.parse(LAUNCH_XML).getroot().iter("arg")]


def _launch_py_default() -> Any:
    """launch.py's ``_default``, run here with a stand-in FindPackageShare (launch is not installed)."""
    tree = ast.parse(LAUNCH_PY.read_text(), filename=str(LAUNCH_PY))
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "_default")
    scope: dict[str, Any] = {"re": re, "Any": Any, "FindPackageShare": lambda pkg: f"$(find-pkg-share {pkg})"}
    exec(compile(ast.Module([fn], []), str(LAUNCH_PY), "exec"), scope)  # the repository's own file
    return scope["_default"]


def test_launch_py_declares_the_xml_arguments_and_builds_nodes_from_graph_nodes() -> None:
    from ftc_arm_ros.launch_file import ARGUMENTS

    tree = ast.parse(LAUNCH_PY.read_text(), filename=str(LAUNCH_PY))
    assert [(a.name, a.default, a.description, a.choices) for a in ARGUMENTS] == _xml_arguments()
    # no choices: a law installed after the file was written must be accepted (the node checks the name)
    assert [a[3] for a in _xml_arguments() if a[0] == "controller"] == [()]
    imported = {(n.module, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    assert {("ftc_arm_ros.bringup", "graph_nodes"), ("ftc_arm_ros.launch_file", "ARGUMENTS")} <= imported
    declares = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") ==
                "DeclareLaunchArgument"]
    assert len(declares) == 1, "launch.py declares its arguments from ARGUMENTS, in one call"
    default = _launch_py_default()  # each default reaches Python launch as the XML file gives it
    for arg in ARGUMENTS:
        value = default(arg.default)
        assert (value if isinstance(value, str) else "".join(value)) == arg.default
    with pytest.raises(ValueError, match="only"):
        default("$(env HOME)")
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
    graph_calls = [c for c in calls if c.func.id == "graph_nodes"]  # type: ignore[attr-defined]
    assert graph_calls and all(any(k.arg == "watcher" and ast.literal_eval(k.value) is False for k in c.keywords)
                               for c in graph_calls), "launch.py must build the nodes with graph_nodes(watcher=False)"
    assert any(c.func.id == "OpaqueFunction" for c in calls)  # type: ignore[attr-defined]
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions


def test_run_choice_defaults_are_ftc_arm_run_defaults() -> None:
    """The expectation's defaults are ftc_arm run's own: --controller, --config, --namespace, --respawn."""
    from ftc_arm_ros.cli import build_parser

    args = build_parser().parse_args(["run", "--out", "unused"])
    choice = RunChoice()
    config = args.config or default_config_path()
    controller = args.controller or load_scenario(config).controller.controller  # run's default: the file's
    assert (controller, config, args.namespace, bool(args.respawn)) == (
        choice.controller, choice.config, choice.namespace, choice.respawn)
    assert choice.config == REPO / "config" / "paper.yaml"
