"""Parameter files: rosyaml reads them as real rcl does, and a node given a bad one says so in one line.

The truth for every reading is rcl itself: each file is handed to ``rclpy.init(args=['--ros-args',
'--params-file', f])`` and the overrides rcl parsed are read back from a node in that context.
"""

from __future__ import annotations

import copy
import math
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from ftc_arm_ros.core import rosyaml
from ftc_arm_ros.core.config import load_scenario
from ftc_arm_ros.core.errors import ConfigError, ParamFileError
from ftc_arm_ros.core.params import PLANT_PARAMS

from .conftest import PAPER_YAML, paper_document, params, stop_processes

pytestmark = pytest.mark.graph

Reading = dict[str, tuple[str, Any]]

GOOD: dict[str, str] = {
    "scalars": """\
/**:
  ros__parameters:
    exp_double: 5.0e1
    exp_no_dot: 1e3
    leading_dot: .5
    trailing_dot: 5.
    signed_exp: 1.5e+3
    quoted_fifty: "50"
    single_quoted: '7'
    fifty: 50
    negative_zero: -0
    plus: +5
    hex: 0x1A
    octal: 017
    not_octal: 08
    int64_max: 9223372036854775807
    int64_over: 9223372036854775808
    int64_min: -9223372036854775808
    tilde: ~
    null_word: null
    inf_word: inf
    nan_word: nan
    yaml_inf: .inf
    yaml_minus_inf: -.INF
    yaml_nan: .NaN
    quoted_inf: '+.inf'
    hex_float: 0x1p3
    overflow: 1e400
    underflow: 1e-400
    subnormal: 5e-324
    underscores: 1_000
    binary: 0b101
    octal_o: 0o17
    sexagesimal: 12:30
    date: 2001-12-14
    bad_exp: 1e
    str_tag: !!str 5
    float_tag: !!float 5
    literal: |
      5
    folded: >-
      6
    empty_quoted: ''
    utf8: café
""",
    "bools": "/**:\n  ros__parameters:\n" + "".join(
        f"    b{i}: {word}\n" for i, word in enumerate([
            "y", "Y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON",
            "n", "N", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF",
            "yEs", "tRUE", "'true'", '"no"'])),
    "arrays": """\
/**:
  ros__parameters:
    ints: [1, 2, 3]
    doubles: [1.0, 2.5, 5.0e1]
    doubles_exp: [.5, 1e3]
    strings: [a, "1", '2.0']
    bools: [true, no, Y]
    empty: []
    block:
      - 1.5
      - 2.5
    replaced: [1, 2]
    replaced: [3]
""",
    "nested": """\
/**:
  ros__parameters:
    a:
      b:
        c: 1
      d: 2.0
    e: x
    x:
      a.b:
        c: 1
      d: 2
    empty_map: {}
""",
    "sections": """\
/**:
  ros__parameters:
    shared: 1
    overridden: 1
/*:
  ros__parameters:
    root_only: true
/**/probe:
  ros__parameters:
    overridden: 2
probe:
  ros__parameters:
    relative: r
/other:
  ros__parameters:
    not_mine: 1
/arm1/probe:
  ros__parameters:
    other_namespace: 1
/arm1:
  probe:
    ros__parameters:
      nested_namespace: 1
""",
    "flow_and_documents": "/**: {ros__parameters: {a: 1, b: [p, q]}}\n---\n/**:\n  ros__parameters:\n    c: 3\n",
    "duplicates": "/**:\n  ros__parameters:\n    same_type: 1\n    same_type: 2\n"
                  "    other_type: x\n    other_type: 2.5\n",
    "empty": "",
    "comments_only": "# nothing here\n",
    "bom_crlf": "\ufeff/**:\r\n  ros__parameters:\r\n    a: 1\r\n",
    "no_parameters": "/**:\n  ros__parameters: {}\n",
}
"""Files rcl accepts: each must read the same through rosyaml, for ``/probe``."""

BAD: dict[str, bytes] = {
    "mixed_int_double": b"/**:\n  ros__parameters:\n    gamma: [1, 2.0]\n",
    "mixed_double_int": b"/**:\n  ros__parameters:\n    gamma: [1.0, 2]\n",
    "mixed_string_int": b"/**:\n  ros__parameters:\n    names: [a, 1]\n",
    "mixed_bool_string": b"/**:\n  ros__parameters:\n    flags: [true, x]\n",
    "empty_map_then_more": b"/**:\n  ros__parameters:\n    a: {}\n    b: 1\n",
    "y_is_a_bool": b"/**:\n  ros__parameters:\n    axes: [x, y]\n",
    "unclosed_list": b"/**:\n  ros__parameters:\n    a: [1, 2\n",
    "bad_indent": b"/**:\n  ros__parameters:\n    a: 1\n   b: 2\n",
    "tab_indent": b"/**:\n\tros__parameters:\n    a: 1\n",
    "alias": b"/**:\n  ros__parameters:\n    a: &x 5\n    b: *x\n",
    "empty_value": b"/**:\n  ros__parameters:\n    a:\n",
    "empty_key": b"/**:\n  ros__parameters:\n    '': 1\n",
    "value_above_parameters": b"/**:\n  a: 1\n  ros__parameters:\n    b: 1\n",
    "no_node_name": b"ros__parameters:\n  a: 1\n",
    "bad_node_name": b"/**/arm-plant:\n  ros__parameters:\n    a: 1\n",
    "repeated_slash": b"/arm1//arm_plant:\n  ros__parameters:\n    a: 1\n",
    "list_at_top": b"- a\n- b\n",
    "binary": b"\x00\x01\x02\x03\xff\xfe\x89PNG",
    "non_utf8": "/**:\n  ros__parameters:\n    a: café\n".encode("latin-1"),
    "control_character": b"/**:\n  ros__parameters:\n    a: \x01\n",
    "document_marker_only": b"---\n",
}
"""Files rcl refuses: rosyaml must refuse each too, with a one-line ParamFileError naming it."""


def _plain(value: Any) -> Any:
    """A value comparable across both readers: lists as tuples, NaN as a marker, type kept."""
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        return tuple(_plain(v) for v in value)
    if isinstance(value, float) and math.isnan(value):
        return ("float", "nan")
    return (type(value).__name__, value)


def rcl_reading(path: Path, name: str = "probe", namespace: str | None = None) -> Reading | None:
    """What real rcl parsed from ``path`` for node ``name``: {parameter: (type, value)}; None if it refused."""
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.node import Node

    ctx = rclpy.Context()
    try:
        try:
            rclpy.init(args=["--ros-args", "--params-file", str(path)], context=ctx)
        except rclpy_implementation.RCLError:
            return None
        node = Node(name, namespace=namespace, context=ctx, start_parameter_services=False, enable_rosout=False)
        try:
            return {k: (p.type_.name.lower(), _plain(p.value)) for k, p in node._parameter_overrides.items()}
        finally:
            node.destroy_node()  # type: ignore[no-untyped-call]
    finally:
        rclpy.try_shutdown(context=ctx)


def rosyaml_reading(path: Path, fqn: str = "/probe") -> Reading | None:
    """What rosyaml reads from ``path`` for the node ``fqn``, sections merged in file order; None if refused."""
    try:
        pf = rosyaml.load(path)
    except ParamFileError:
        return None
    out: Reading = {}
    for section, values in pf.sections.items():
        if rosyaml.section_matches(section, fqn):
            out.update({k: (p.type, _plain(p.value)) for k, p in values.items()})
    return out


@pytest.mark.parametrize("name", sorted(GOOD))
def test_rosyaml_reads_each_file_as_rcl_does(name: str, tmp_path: Path, context: Any) -> None:
    path = tmp_path / f"{name}.yaml"
    path.write_bytes(GOOD[name].encode("utf-8"))
    truth = rcl_reading(path)
    assert truth is not None, f"rcl refused {name}"
    assert rosyaml_reading(path) == truth


def test_the_typing_the_issue_names(tmp_path: Path, context: Any) -> None:
    """The cases of issue 12, spelled out (rcl agrees, by the test above): no YAML 1.1 typing."""
    path = tmp_path / "scalars.yaml"
    path.write_text(GOOD["scalars"], encoding="utf-8")
    got = rosyaml_reading(path)
    assert got is not None
    assert got["exp_double"] == ("double", ("float", 50.0))
    assert got["exp_no_dot"] == ("double", ("float", 1000.0))
    assert got["leading_dot"] == ("double", ("float", 0.5))
    assert got["quoted_fifty"] == ("string", ("str", "50"))
    assert got["fifty"] == ("integer", ("int", 50))
    assert got["tilde"] == ("string", ("str", "~"))
    assert got["underscores"] == ("string", ("str", "1_000"))
    assert got["date"] == ("string", ("str", "2001-12-14"))
    assert got["octal"] == ("integer", ("int", 15))
    assert got["int64_over"] == ("double", ("float", 9223372036854775808.0))


@pytest.mark.parametrize("name", sorted(BAD))
def test_rosyaml_refuses_what_rcl_refuses_in_one_line(name: str, tmp_path: Path, context: Any) -> None:
    path = tmp_path / f"{name}.yaml"
    path.write_bytes(BAD[name])
    assert rcl_reading(path) is None, f"rcl accepted {name}"
    with pytest.raises(ParamFileError) as caught:
        rosyaml.load(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: ") and "\n" not in message, message


def test_missing_files_and_directories_are_refused_by_both(tmp_path: Path, context: Any) -> None:
    for path, reason in ((tmp_path / "absent.yaml", "No such file"), (tmp_path, "Is a directory")):
        assert rcl_reading(path) is None
        with pytest.raises(ParamFileError, match=f"^{path}: cannot read parameter file .*{reason}"):
            rosyaml.load(path)


@pytest.mark.parametrize(
    ("text", "line"),
    [("/**:\n  ros__parameters:\n    gamma: [1, 2.0]\n", r"line 3, column 16: gamma: mixed array"),
     ("/**:\n  ros__parameters:\n    a: [1, 2\n", r"line 4, column 1: not valid YAML"),
     ("/**:\n  ros__parameters:\n    a: caf\xe9\n", r"line 3: not UTF-8 text \(byte 0xe9"),
     ("/**:\n  ros__parameters:\n    a: {}\n    b: 1\n",
      r"line 4, column 8: a value \('1'\) outside any node's ros__parameters: rcl ends ros__parameters at the "
      r"empty mapping of a \(line 3\); remove it or move it last")],
)
def test_errors_name_the_line(text: str, line: str, tmp_path: Path) -> None:
    path = tmp_path / "f.yaml"
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(ParamFileError, match=f"^{path}: {line}"):
        rosyaml.load(path)


def test_rosyaml_is_stricter_than_rcl_only_where_rcl_mangles(tmp_path: Path, context: Any) -> None:
    """rcl accepts these and reads them into something the file does not say; rosyaml refuses."""
    cases: dict[str, tuple[str, Reading]] = {
        "list in a list": ("/**:\n  ros__parameters:\n    a: [p, [q, r]]\n",
                           {"a": ("string_array", (("str", "q"), ("str", "r")))}),
        "map in a list": ("/**:\n  ros__parameters:\n    a: [{x: 1}]\n", {"a.x": ("integer_array", (("int", 1),))}),
        "scalar at the top": ("hello\n", {}),
    }
    for what, (text, rcl_says) in cases.items():
        path = tmp_path / "f.yaml"
        path.write_text(text, encoding="utf-8")
        assert rcl_reading(path) == rcl_says, what
        with pytest.raises(ParamFileError):
            rosyaml.load(path)


def test_sections_apply_as_rcl_applies_them(tmp_path: Path, context: Any) -> None:
    sections = ["/**", "/*", "probe", "/probe", "/**/probe", "/*/probe", "/arm1/probe", "arm1/probe", "/arm1/*",
                "/arm1/**", "/**/arm1/probe", "/*/*", "**", "*", "/a/b/probe", "/**/b/*", "other"]
    path = tmp_path / "sections.yaml"
    path.write_text("".join(f"'{s}':\n  ros__parameters:\n    s{i}: {i}\n" for i, s in enumerate(sections)))
    for namespace in ("/", "/arm1", "/a/b", "/x/arm1", "/arm1/sub"):
        for name in ("probe", "other"):
            fqn = (namespace.rstrip("/") + "/" + name)
            truth = rcl_reading(path, name, namespace)
            assert truth is not None
            assert rosyaml_reading(path, fqn) == truth, fqn


# --- the config loader (ftc_arm sim / run) ----------------------------------------------------


def _paper_with(tmp_path: Path, old: str, new: str) -> Path:
    text = PAPER_YAML.read_text()
    assert old in text
    path = tmp_path / "paper.yaml"
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


def test_the_config_loader_reads_numbers_as_the_nodes_do(tmp_path: Path) -> None:
    """``5.0e1`` and ``1e-3`` are numbers to rcl; PyYAML made them strings and ``ftc_arm sim`` refused them."""
    path = _paper_with(tmp_path, "gamma: [50.0, 50.0]", "gamma: [5.0e1, 5.0e1]")
    path.write_text(path.read_text().replace("dt: 0.001", "dt: 1e-3"), encoding="utf-8")
    sc = load_scenario(path)
    assert sc.controller.adaptation.gamma == (50.0, 50.0)
    assert sc.plant.dt == 0.001


def test_the_config_loader_refuses_what_the_nodes_refuse(tmp_path: Path) -> None:
    path = _paper_with(tmp_path, "gamma: [50.0, 50.0]", "gamma: [50, 50.0]")
    with pytest.raises(ConfigError, match=r"line \d+, column \d+: gamma: mixed array, double 50.0 among integers"):
        load_scenario(path)
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(PAPER_YAML.read_bytes().replace(b"# The paper", b"# The p\xe4per"))
    with pytest.raises(ConfigError, match=f"^{latin}: line 1: not UTF-8 text"):
        load_scenario(latin)


def test_an_integer_for_a_double_is_refused_by_the_loader_and_by_the_node(tmp_path: Path, context: Any,
                                                                          capsys: pytest.CaptureFixture[str]) -> None:
    from ftc_arm_ros.nodes import arm_plant

    path = _paper_with(tmp_path, "dt: 0.001", "dt: 1")
    with pytest.raises(ConfigError, match=r"arm_plant\.dt: 1 is read as an integer.*write 1\.0"):
        load_scenario(path)
    assert arm_plant.main(["arm_plant", "--ros-args", "--params-file", str(path)]) == 2  # the node: the same
    assert "expecting type 'DOUBLE'" in capsys.readouterr().err


def test_the_config_loader_keeps_empty_lists_and_strings(tmp_path: Path) -> None:
    doc = copy.deepcopy(paper_document())
    params(doc, "bag_recorder")["topics"] = []
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    assert load_scenario(path).recorder.topics == ()


# --- what a node does with its files ------------------------------------------------------------


TYPO = "/**/arm_plant:\n  ros__parameters:\n    link_masess: [1.0, 0.8]\n    dt: 0.001\n"
KNOWN = sorted({s.name for s in PLANT_PARAMS} | {"use_sim_time", "start_type_description_service"})


def test_a_typo_in_the_nodes_section_stops_it_with_one_line(tmp_path: Path, context: Any,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    import threading

    import rclpy

    from ftc_arm_ros.nodes import arm_plant

    path = tmp_path / "typo.yaml"
    path.write_text(TYPO, encoding="utf-8")
    stop = threading.Timer(30.0, rclpy.try_shutdown)  # a node that starts anyway ends with 0, not a hang
    stop.start()
    try:
        code = arm_plant.main(["arm_plant", "--ros-args", "--params-file", str(path)])
    finally:
        stop.cancel()
    assert code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1, err
    head = f"error: arm_plant: --params-file {path}: line 3: section '/**/arm_plant': link_masess: "
    assert err[0].startswith(head), err[0]
    assert err[0].endswith(f"it has: {', '.join(KNOWN)}"), err[0]


def _plant(context: Any, namespace: str | None = None) -> Any:
    from ftc_arm_ros.nodes.arm_plant import ArmPlant

    return ArmPlant(context=context, namespace=namespace)


class _Log:
    def __init__(self) -> None:
        self.warnings: list[str] = []

    def warning(self, text: str) -> None:
        self.warnings.append(text)


def _check(node: Any, text: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> list[str]:
    from ftc_arm_ros.nodes.param_files import check_node

    path = tmp_path / "p.yaml"
    path.write_text(text, encoding="utf-8")
    log = _Log()
    monkeypatch.setattr(node, "get_logger", lambda: log)
    check_node(node, [path])
    return log.warnings


def test_unknown_keys_in_a_wildcard_section_are_ignored_as_ros_does(
        tmp_path: Path, context: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    node = _plant(context)
    shared = ("/**:\n  ros__parameters:\n    use_sim_time: true\n    gamma: [1.0, 1.0]\n"
              "    qos_overrides./clock.subscription.depth: 5\n")
    assert _check(node, shared, tmp_path, monkeypatch) == []
    with pytest.raises(ParamFileError, match="section '/arm_plant': gamma: not a parameter of /arm_plant"):
        _check(node, shared.replace("/**:", "/arm_plant:"), tmp_path, monkeypatch)


def test_a_file_that_gives_the_node_nothing_is_a_warning(
        tmp_path: Path, context: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    node = _plant(context, "/arm1")
    only_wild = "/**:\n  ros__parameters:\n    gamma: [1.0, 1.0]\n"
    root_only = "arm_plant:\n  ros__parameters:\n    link_masess: [1.0, 0.8]\n"  # rcl: /arm_plant only
    for text, why in (("", "the file is empty"),
                      (root_only, "no section applies to it (sections: arm_plant)"),
                      (only_wild, "it declares none of the keys of /**"),
                      ("/**/arm_plant:\n  ros__parameters: {}\n", "/**/arm_plant hold no parameters")):
        warnings = _check(node, text, tmp_path, monkeypatch)
        assert warnings == [f"parameter file {tmp_path / 'p.yaml'} gives /arm1/arm_plant nothing ({why}); "
                            "it runs on its defaults"]
    assert _check(node, PAPER_YAML.read_text(), tmp_path, monkeypatch) == []


def _start(tmp_path: Path, name: str, content: bytes | None) -> tuple[subprocess.Popen[bytes], Path]:
    import os

    from ftc_arm_ros.graph import executable, isolated_env

    path = tmp_path / f"{name}.yaml"
    if content is not None:
        path.write_bytes(content)
    err = tmp_path / f"{name}.err"
    with err.open("wb") as sink:
        proc = subprocess.Popen(
            [executable("arm_plant"), "--ros-args", "--params-file", str(path)],
            env=isolated_env(int(os.environ["ROS_DOMAIN_ID"])), stdout=subprocess.DEVNULL, stderr=sink,
            start_new_session=True)
    return proc, err


@pytest.mark.parametrize(("name", "content", "reason"), [
    ("missing", None, "cannot read parameter file (No such file or directory)"),
    ("binary", b"\x00\x01\x02\xff\xfe\x89PNG", "line 1: not a text file (a NUL byte at offset 0)"),
])
def test_an_unreadable_file_is_one_line_and_exit_2(name: str, content: bytes | None, reason: str,
                                                  tmp_path: Path) -> None:
    proc, err = _start(tmp_path, name, content)
    try:
        code = proc.wait(timeout=60)
    finally:
        stop_processes({name: proc})
    lines = err.read_text().splitlines()
    assert code == 2, lines
    assert len(lines) == 1 and "Traceback" not in err.read_text(), lines
    assert lines[0].startswith(f"error: arm_plant: --params-file {tmp_path / name}.yaml: {reason}"), lines


def test_an_empty_file_starts_the_node_with_a_warning(tmp_path: Path, context: Any) -> None:
    from rclpy.node import Node

    proc, err = _start(tmp_path, "empty", b"")
    probe = Node("param_files_probe", context=context)
    try:
        deadline = time.monotonic() + 60
        while "arm_plant" not in probe.get_node_names() or "nothing" not in err.read_text():
            assert proc.poll() is None, err.read_text()
            assert time.monotonic() < deadline, err.read_text()
            time.sleep(0.1)
    finally:
        codes = stop_processes({"arm_plant": proc})
    text = err.read_text()
    assert codes["arm_plant"] == 0 and "Traceback" not in text, text
    assert f"parameter file {tmp_path / 'empty.yaml'} gives /arm_plant nothing (the file is empty)" in text
