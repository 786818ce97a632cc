"""Read a ROS 2 parameter file exactly as rcl does, without rclpy.

``ftc_arm sim`` and the nodes (rcl's ``rcl_yaml_param_parser``) must read one file alike. PyYAML's
YAML 1.1 typing does not (``5.0e1`` is a string to it and 50.0 to rcl, ``~`` None to it and the
string "~" to rcl), so this module replays rcl's event loop on libyaml's events instead. It is a
port of ``rcl_yaml_param_parser/src/parse.c`` (rcl 9.2, Jazzy): ``parse_file_events``,
``parse_key``, ``parse_value``, ``get_value``, ``_validate_name``, with the name checks of rmw's
``validate_node_name.c`` / ``validate_namespace.c`` and rclpy's section matching
(``_populate_node_parameters_from_rcl_params`` in ``rclpy/src/rclpy/node.cpp``):

- A plain (unquoted) scalar is a bool if it is one of ``y Y yes Yes YES true True TRUE on On
  ON`` (true) or ``n N no No NO false False FALSE off Off OFF`` (false); else an integer if C's
  ``strtoll(s, &end, 0)`` consumes all of it without overflow (so ``0x1A`` is 26 and ``017``
  is 15); else a double if ``strtod`` does (``5.0e1``, ``1e3``, ``.5``, ``5.``, ``inf``,
  ``nan``, ``0x1p3``; overflow or underflow, e.g. ``1e400`` or ``5e-324``, is not), or if it
  is one of ``.nan .NaN .NAN [+-].inf [+-].Inf [+-].INF``; else a string (``~``, ``null``,
  ``1_000``, ``2001-12-14`` stay strings). The C functions themselves are called.
- A quoted scalar, or one tagged ``!!str``, is a string. A plain empty value is an error.
- A sequence is an array of the type of its first element; an element of another type is an
  error (``[1, 2.0]`` is refused: write ``[1.0, 2.0]``). An empty sequence gives the
  parameter no value (rclpy's NOT_SET), as does an empty mapping.
- Keys above ``ros__parameters`` join with ``/`` into the node name (checked as rmw checks
  names, ``*`` and ``**`` allowed); keys below it join with ``.`` into the parameter name.
  Aliases are an error; several documents add up; a later value of the same type replaces an
  earlier one (of another type, rclpy takes the first set of bool, int, double, string, arrays).

Deliberately stricter than rcl, where rcl accepts nonsense: the file must be strict UTF-8 (rcl
also reads UTF-16), hold no NUL byte, have a mapping at the top (rcl takes a lone scalar as an
empty file), and hold no sequence or mapping inside a sequence (rcl mangles those silently).
"""

from __future__ import annotations

import ctypes
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from .errors import ParamFileError

ParamType = Literal[
    "bool", "integer", "double", "string", "bool_array", "integer_array", "double_array", "string_array", "not_set"]
ParamValue = bool | int | float | str | list[bool] | list[int] | list[float] | list[str] | None

PARAMS_KEY = "ros__parameters"
_PRIORITY: tuple[ParamType, ...] = (
    "bool", "integer", "double", "string", "bool_array", "integer_array", "double_array", "string_array")
"""The order rclpy reads a parsed value in (``_parameter_from_rcl_variant``): the first one set wins."""
_ARRAY: dict[ParamType, ParamType] = {
    "bool": "bool_array", "integer": "integer_array", "double": "double_array", "string": "string_array"}
_TRUE = frozenset(["Y", "y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON"])
_FALSE = frozenset(["N", "n", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF"])
_SPECIAL_DOUBLES = {
    ".nan": math.nan, ".NaN": math.nan, ".NAN": math.nan,
    **{f"{sign}{inf}": (-math.inf if sign == "-" else math.inf)
       for sign in ("", "+", "-") for inf in (".inf", ".Inf", ".INF")},
}
_STR_TAG = "tag:yaml.org,2002:str"
_NODE_NAME_MAX = 255
_NAMESPACE_MAX = 255 - 8 - 2
"""RMW_NODE_NAME_MAX_NAME_LENGTH and RMW_NAMESPACE_MAX_LENGTH."""

_libc = ctypes.CDLL(None, use_errno=True)
_strtoll = _libc.strtoll
_strtoll.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p), ctypes.c_int]
_strtoll.restype = ctypes.c_longlong
_strtod = _libc.strtod
_strtod.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p)]
_strtod.restype = ctypes.c_double


@dataclass(frozen=True)
class Param:
    """One parameter as rcl parsed it: its ROS type, value (None when not set) and key line."""

    type: ParamType
    value: ParamValue
    line: int


@dataclass(frozen=True)
class ParamFile:
    """A parsed parameter file: per node name (as written, e.g. ``/**/arm_plant``) its parameters."""

    path: str
    sections: dict[str, dict[str, Param]]
    section_lines: dict[str, int]
    """Line of each section's (first) ``ros__parameters`` key."""

    def document(self) -> dict[str, dict[str, dict[str, ParamValue]]]:
        """The file as nested plain data, ``{node: {"ros__parameters": {name: value}}}``."""
        return {node: {PARAMS_KEY: {k: p.value for k, p in params.items()}} for node, params in self.sections.items()}


def _c_number(text: str, double: bool) -> int | float | None:
    """``strtoll(text, &end, 0)`` or ``strtod(text, &end)`` as get_value uses them: all consumed, errno 0."""
    raw = text.encode("utf-8")
    buf = ctypes.create_string_buffer(raw)
    end = ctypes.c_void_p()
    ctypes.set_errno(0)
    value: int | float = _strtod(buf, ctypes.byref(end)) if double else _strtoll(buf, ctypes.byref(end), 0)
    consumed = (end.value or 0) - ctypes.addressof(buf)
    if ctypes.get_errno() != 0 or not raw or consumed != len(raw):
        return None
    return value


def scalar_value(value: str, style: str | None, tag: str | None) -> tuple[ParamType, bool | int | float | str]:
    """The type and value of one scalar, as rcl's ``get_value`` reads it (C strings end at NUL)."""
    value = value.split("\0", 1)[0]
    if tag == _STR_TAG:
        return "string", value
    if style not in ("'", '"'):
        if value in _TRUE:
            return "bool", True
        if value in _FALSE:
            return "bool", False
        as_int = _c_number(value, double=False)
        if as_int is not None:
            return "integer", int(as_int)
        if value in _SPECIAL_DOUBLES:
            return "double", _SPECIAL_DOUBLES[value]
        as_double = _c_number(value, double=True)
        if as_double is not None:
            return "double", float(as_double)
    return "string", value


def _name_error(name: str) -> str | None:
    """Why rcl's ``_validate_name`` refuses a section's node name (rmw's rules); None when valid."""
    if name in ("/**", "/*"):
        return None
    slash = name.rfind("/")
    node = name[slash + 1:]
    if slash >= 0:
        namespace = name[:slash + 1]
        absolute = namespace if namespace.startswith("/") else "/" + namespace
        segments = re.findall(r"/[^/]*", absolute[:-1]) if absolute != "/" else ["/"]
        for seg in segments:
            if seg == "/" and absolute != "/":
                return f"{absolute} contains repeated forward slash"
            if seg in ("/**", "/*"):
                continue
            if seg != "/":
                token = seg[1:]
                if not all(c == "_" or (c.isascii() and c.isalnum()) for c in token):
                    return "namespace must not contain characters other than alphanumerics, '_', or '/'"
                if token[0].isdigit():
                    return "namespace must not have a token that starts with a number"
                if len(seg) > _NAMESPACE_MAX:
                    return f"namespace should not exceed '{_NAMESPACE_MAX}'"
    if node in ("*", "**"):
        return None
    if not node:
        return "node name must not be empty"
    if not all(c == "_" or (c.isascii() and c.isalnum()) for c in node):
        return "node name must not contain characters other than alphanumerics or '_'"
    if node[0].isdigit():
        return "node name must not start with a number"
    if len(node) > _NODE_NAME_MAX:
        return f"node name length should not exceed '{_NODE_NAME_MAX}'"
    return None


def section_matches(section: str, fqn: str) -> bool:
    r"""Whether rcl applies a section to the node ``fqn`` (rclpy's regex: ``/*`` -> ``(/\w+)``)."""
    name = section if section.startswith("/") else "/" + section
    pattern = name.replace("/*", r"(/\w+)")
    return re.fullmatch(pattern, fqn, flags=re.ASCII) is not None


def is_wildcard(section: str) -> bool:
    """A section whose last token is ``*`` or ``**`` (``/**``, ``/*``, ``/arm1/*``): it names no node."""
    return section.rsplit("/", 1)[-1] in ("*", "**")


class _Parser:
    """``parse_file_events`` and its helpers; one instance per file."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.is_key = True
        self.is_seq = False
        self.seq_type: ParamType | None = None
        self.map_level = 1  # MAP_NODE_NAME_LVL; 2 is MAP_PARAMS_LVL
        self.map_depth = 0
        self.is_new_map = False
        self.node_ns: str | None = None
        self.num_node_ns = 0
        self.param_ns: str | None = None
        self.num_param_ns = 0
        self.names: dict[str, list[str]] = {}
        self.variants: dict[str, list[dict[ParamType, Any]]] = {}
        self.lines: dict[str, list[int]] = {}
        self.section_lines: dict[str, int] = {}
        self.node: str | None = None
        self.param_idx = 0
        self.closed_early: str | None = None
        """Where an empty mapping ended ros__parameters early (rcl's quirk), for the error that follows."""

    def fail(self, event: yaml.Event, reason: str) -> ParamFileError:
        """The error at ``event``'s place (rcl's lines count from 1, as here)."""
        mark = event.start_mark
        return ParamFileError(self.path, reason, *((mark.line + 1, mark.column + 1) if mark else (None, None)))

    @staticmethod
    def line(event: yaml.Event) -> int:
        """1-based line of ``event``."""
        return event.start_mark.line + 1 if event.start_mark else 0

    @staticmethod
    def _add(ns: str | None, count: int, name: str, sep: str) -> tuple[str, int]:
        if count == 0 or ns is None:
            return name, 1
        return (ns if ns.endswith(sep) else ns + sep) + name, count + 1

    @staticmethod
    def _remove(ns: str | None, count: int, sep: str) -> tuple[str | None, int]:
        if count == 0:
            return ns, 0
        if count == 1 or ns is None:
            return None, 0
        cut = ns.rfind(sep)
        return (ns[:cut] if cut >= 0 else ns), count - 1

    def _find_parameter(self, name: str) -> int:
        assert self.node is not None
        names = self.names[self.node]
        if name in names:
            return names.index(name)
        names.append(name)
        self.variants[self.node].append({})
        self.lines[self.node].append(0)
        return len(names) - 1

    def key(self, event: yaml.ScalarEvent) -> None:
        """``parse_key``."""
        value = event.value.split("\0", 1)[0]
        if not event.value:
            raise self.fail(event, "an empty key; give a node or parameter name")
        if self.map_level == 1:
            if not value.startswith(PARAMS_KEY):
                self.node_ns, self.num_node_ns = self._add(self.node_ns, self.num_node_ns, value, "/")
                return
            if self.num_node_ns == 0 or self.node_ns is None:
                raise self.fail(event, f"{PARAMS_KEY} with no node name above it; expected e.g. "
                                       f"'/**/arm_plant:' and under it '{PARAMS_KEY}:'")
            name = self.node_ns
            problem = _name_error(name)
            if problem is not None:
                raise self.fail(event, f"section {name!r}: {problem}")
            if name not in self.names:
                self.names[name], self.variants[name], self.lines[name] = [], [], []
                self.section_lines[name] = self.line(event)
            self.node = name
            self.node_ns, self.num_node_ns = self._remove(self.node_ns, self.num_node_ns, "/")
            self.map_level = 2
            return
        assert self.node is not None
        if self.is_new_map:
            self.param_ns, self.num_param_ns = self.names[self.node][self.param_idx], self.num_param_ns + 1
            self.is_new_map = False
        if self.param_ns is None:
            self.param_idx = self._find_parameter(value)
        else:
            self.param_idx = self._find_parameter(self.param_ns)
            self.names[self.node][self.param_idx] = f"{self.param_ns}.{value}"
        self.lines[self.node][self.param_idx] = self.line(event)

    def value(self, event: yaml.ScalarEvent) -> None:
        """``parse_value``."""
        if self.map_level < 2 or self.node is None or not self.names[self.node]:
            what = f"a value ({event.value!r})" if event.value else "an empty entry"
            if self.closed_early:
                raise self.fail(event, f"{what} outside any node's {PARAMS_KEY}: rcl ends {PARAMS_KEY} at the "
                                       f"empty mapping {self.closed_early}; remove it or move it last")
            raise self.fail(event, f"{what} outside any node's {PARAMS_KEY}; expected '<node>:', "
                                   f"under it '{PARAMS_KEY}:', under that '<name>: <value>' lines")
        name = self.names[self.node][self.param_idx]
        if event.style not in ("'", '"') and not event.value:
            raise self.fail(event, f"{name}: no value; give one (an empty string is '')")
        kind, value = scalar_value(event.value, event.style, event.tag)
        variant = self.variants[self.node][self.param_idx]
        if not self.is_seq:
            variant[kind] = value
            return
        if self.seq_type is None:
            self.seq_type = kind
            variant[_ARRAY[kind]] = []
        elif kind != self.seq_type:
            raise self.fail(event, f"{name}: mixed array, {kind} {value!r} among {self.seq_type}s; every element "
                                   "of a ROS array has one type (e.g. [1.0, 2.0], not [1, 2.0])")
        variant[_ARRAY[kind]].append(value)

    def feed(self, event: yaml.Event) -> None:
        """One event of ``parse_file_events``."""
        if isinstance(event, yaml.ScalarEvent):
            if self.map_depth == 0 and event.value:  # stricter than rcl: it takes this as an empty file
                raise self.fail(event, f"top level must be a mapping of node names, got the scalar {event.value!r}")
            if self.is_key:
                self.key(event)
                self.is_key = False
            else:
                self.value(event)
                if not self.is_seq:
                    self.is_key = True
        elif isinstance(event, yaml.SequenceStartEvent):
            if self.is_key:
                raise self.fail(event, "a sequence where a node or parameter name belongs")
            if self.map_level < 2:
                raise self.fail(event, f"a sequence outside any node's {PARAMS_KEY}")
            if self.is_seq:  # stricter than rcl, which restarts the array with the inner elements
                raise self.fail(event, "a sequence inside a sequence; ROS parameters are flat arrays")
            self.is_seq = True
            self.seq_type = None
        elif isinstance(event, yaml.SequenceEndEvent):
            self.is_seq = False
            self.is_key = True
        elif isinstance(event, yaml.MappingStartEvent):
            if self.is_seq:  # stricter than rcl, which turns the keys into parameter names
                raise self.fail(event, "a mapping inside a sequence; ROS arrays hold plain values")
            self.map_depth += 1
            self.is_new_map = True
            self.is_key = True
            if self.map_level == 2 and self.map_depth - (self.num_node_ns + 1) == 2:
                self.is_new_map = False
        elif isinstance(event, yaml.MappingEndEvent):
            if self.map_level == 2:
                if self.num_param_ns > 0:
                    self.param_ns, self.num_param_ns = self._remove(self.param_ns, self.num_param_ns, ".")
                else:
                    if self.map_depth - (self.num_node_ns + 1) != 2 and self.node is not None:
                        names = self.names[self.node]
                        name = names[self.param_idx] if self.param_idx < len(names) else "a parameter"
                        self.closed_early = f"of {name} (line {self.line(event)})"
                    self.map_level -= 1
            elif self.map_level == 1 and self.map_depth == self.num_node_ns + 1:
                self.node_ns, self.num_node_ns = self._remove(self.node_ns, self.num_node_ns, "/")
            self.map_depth -= 1
        elif isinstance(event, yaml.AliasEvent):
            raise self.fail(event, f"an alias (*{event.anchor}); rcl refuses YAML aliases, write the value out")

    def result(self) -> ParamFile:
        sections: dict[str, dict[str, Param]] = {}
        for node, names in self.names.items():
            params: dict[str, Param] = {}
            for name, variant, line in zip(names, self.variants[node], self.lines[node], strict=True):
                kind: ParamType = next((k for k in _PRIORITY if k in variant), "not_set")
                params[name] = Param(kind, variant.get(kind), line)
            sections[node] = params
        return ParamFile(self.path, sections, dict(self.section_lines))


_Loader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""libyaml's parser, the one rcl uses, when PyYAML was built with it."""


def loads(text: str, path: str = "<string>") -> ParamFile:
    """Parse parameter-file text; ``path`` names it in errors."""
    nul = text.find("\0")
    if nul >= 0:
        raise ParamFileError(path, f"not a text file (a NUL byte at offset {nul}); expected a YAML parameter file",
                             text.count("\n", 0, nul) + 1)
    try:  # all of the YAML first: a syntax error is named as one even after a break of rcl's rules
        events = list(yaml.parse(text, Loader=_Loader))
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = "; ".join(str(p) for p in (exc.context, exc.problem) if p)
        line, column = (mark.line + 1, mark.column + 1) if mark is not None else (None, None)
        raise ParamFileError(path, f"not valid YAML ({what})", line, column) from None
    except yaml.YAMLError as exc:  # a ReaderError (a character YAML forbids) has a position, not a mark
        position = getattr(exc, "position", None)
        line = text.count("\n", 0, position) + 1 if isinstance(position, int) else None
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ParamFileError(path, f"not valid YAML ({first})", line) from None
    parser = _Parser(path)
    for event in events:
        parser.feed(event)
    return parser.result()


def load(path: str | Path, what: str = "parameter file") -> ParamFile:
    """Read and parse a parameter file strictly as UTF-8; ``what`` names the file's role in errors."""
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise ParamFileError(name, f"cannot read {what} ({exc.strerror or exc})") from None
    nul = data.find(b"\0")
    if nul >= 0:
        raise ParamFileError(name, f"not a text file (a NUL byte at offset {nul}); expected a YAML {what}",
                             data.count(b"\n", 0, nul) + 1)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParamFileError(
            name, f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); save the {what} as UTF-8",
            data.count(b"\n", 0, exc.start) + 1) from None
    return loads(text, name)
