"""The parameter files a node is started with (``--params-file``), checked against what it declares.

rclpy starts a node on its defaults when a file misspells a key (``link_masess``) or gives it
nothing, and answers an unreadable file with a traceback. Policy (docs/ros_integration.md,
"Parameter files"): a file that cannot be read is one error line; a key in a section that names
the node (``/**/arm_plant:``, ``/arm1/arm_plant:``, ``arm_plant:``) which the node does not
declare is an error; such a key in a wildcard-only section (``/**:``, ``/*:``) is ignored, as
ROS does, since one shared file serves many nodes; a file that gives the node nothing is a
warning. Sections apply by rcl's rules (:func:`~ftc_arm_ros.core.rosyaml.section_matches`).
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from ..core import rosyaml
from ..core.errors import ParamFileError

RCLError: type[Exception] = _rclpy.RCLError
"""What rclpy raises when rcl refuses (its arguments at init, among others)."""

ROS_ARGS = "--ros-args"
"""rcl's flags (rcl/arguments.h): ROS arguments run from ``--ros-args`` to ``--``."""
ROS_ARGS_END = "--"
PARAMS_FILE = "--params-file"
_WITH_VALUE = frozenset(["-p", "--param", "-r", "--remap", "-e", "--enclave", "--log-level",
                         "--log-file-name", "--log-config-file", PARAMS_FILE])
"""ROS flags that take the next argument as their value (so it is no flag itself)."""
STANDARD = frozenset(["use_sim_time", "start_type_description_service"])
"""Parameters rclpy gives every node; ``qos_overrides.*`` are also its own."""
STANDARD_PREFIX = "qos_overrides."


def params_file_paths(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` paths among the ROS arguments of ``argv``, as rcl walks them.

    A trailing ``--params-file`` with no path is left to rcl, which refuses it.
    """
    paths: list[str] = []
    in_ros = False
    i = 0
    while i < len(argv):
        arg = argv[i]
        if not in_ros:
            in_ros = arg == ROS_ARGS  # inside, a repeated --ros-args is skipped like any flag
        elif arg == ROS_ARGS_END:
            in_ros = False
        elif arg in _WITH_VALUE and i + 1 < len(argv):
            if arg == PARAMS_FILE:
                paths.append(argv[i + 1])
            i += 1
        i += 1
    return paths


def program(argv: Sequence[str]) -> str:
    """The executable's name for messages (``arm_plant``), from ``argv[0]``."""
    first = argv[0] if argv and not argv[0].startswith("-") else ""
    return os.path.basename(first) or "node"


def rcl_reason(exc: BaseException) -> str:
    """The first line of an rcl error, without the ``at /project/src/...`` trace lines."""
    lines = re.sub(r",?\s*at /\S+:\d+", "", str(exc)).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


def read_files(argv: Sequence[str]) -> list[rosyaml.ParamFile]:
    """Every ``--params-file`` of ``argv``, parsed; a file rcl could not use raises :class:`ParamFileError`."""
    return [rosyaml.load(path) for path in params_file_paths(argv)]


def _known(node: Node, name: str) -> bool:
    return node.has_parameter(name) or name in STANDARD or name.startswith(STANDARD_PREFIX)


def check_node(node: Node, files: Sequence[rosyaml.ParamFile | str | Path]) -> None:
    """Hold ``node``'s parameter files to the policy above, once the node has declared its parameters.

    Raises :class:`ParamFileError` (naming the file, the section, the unknown keys and the node's
    own, sorted) for an undeclared key in a section that names the node; logs a warning for a
    file that gives the node nothing it uses.
    """
    fqn = node.get_fully_qualified_name()
    for item in files:
        pf = item if isinstance(item, rosyaml.ParamFile) else rosyaml.load(item)
        matching = [s for s in pf.sections if rosyaml.section_matches(s, fqn)]
        used = False
        for section in matching:
            keys = pf.sections[section]
            unknown = sorted(k for k in keys if not _known(node, k))
            if unknown and not rosyaml.is_wildcard(section):
                own = sorted({*node.list_parameters([], 0).names, *STANDARD})
                raise ParamFileError(
                    pf.path,
                    f"section {section!r}: {', '.join(unknown)}: not a parameter of {fqn} (a typo?); "
                    f"it has: {', '.join(own)}",
                    min(keys[k].line for k in unknown))
            used = used or len(unknown) < len(keys)
        if not used:
            if not pf.sections:
                why = "the file is empty"
            elif not matching:
                why = f"no section applies to it (sections: {', '.join(pf.sections)})"
            elif not any(pf.sections[s] for s in matching):
                why = f"{', '.join(matching)} hold no parameters"
            else:
                why = f"it declares none of the keys of {', '.join(matching)}"
            node.get_logger().warning(f"parameter file {pf.path} gives {fqn} nothing ({why}); it runs on its defaults")
