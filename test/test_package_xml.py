"""package.xml declares every module the package imports, so ``rosdep install`` sets up a machine that runs it.

The imports are read with ``ast`` from the sources (inside functions too), mapped through
ROSDEP_KEYS, and compared with the <exec_depend>/<test_depend> entries both ways: a new import
without its key fails here, and so does a key nothing imports any more.
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
PACKAGE_XML = REPO / "package.xml"
SETUP_PY = REPO / "setup.py"
RUNTIME_DIRS = ("ftc_arm_ros", "launch")
TEST_DIRS = ("test", "tools")
OWN_MODULES = frozenset({"ftc_arm_ros", "test"} | {p.stem for p in (REPO / "tools").glob("*.py")})
"""This package's modules; the tools import each other as scripts (their folder on sys.path)."""

# Top-level module -> its rosdep key. ROS packages keep their name; Python libraries use the keys
# of rosdistro's rosdep/python.yaml (``python3-<name>-pip`` for PyPI-only ones).
ROSDEP_KEYS: dict[str, str] = {
    "ament_index_python": "ament_index_python",
    "launch": "launch",
    "launch_ros": "launch_ros",
    "launch_xml": "launch_xml",
    "ros2launch": "ros2launch",
    "builtin_interfaces": "builtin_interfaces",
    "dask": "python3-dask-pip",  # not in rosdistro yet; see the comment in package.xml
    "diagnostic_msgs": "diagnostic_msgs",
    "matplotlib": "python3-matplotlib",
    "mcap": "python3-mcap-pip",  # not in rosdistro yet; see the comment in package.xml
    "mcap_ros2": "mcap-ros2-support",  # rosdistro's own name for PyPI mcap-ros2-support
    "numba": "python3-numba",
    "numpy": "python3-numpy",
    "pinocchio": "pinocchio",  # a ROS package (ros-jazzy-pinocchio); PyPI name pin
    "pytest": "python3-pytest",
    "rcl_interfaces": "rcl_interfaces",
    "rclpy": "rclpy",
    "rosbags": "python3-rosbags-pip",
    "rosgraph_msgs": "rosgraph_msgs",
    "sensor_msgs": "sensor_msgs",
    "std_msgs": "std_msgs",
    "std_srvs": "std_srvs",
    "trajectory_msgs": "trajectory_msgs",
    "yaml": "python3-yaml",
}


def imported_modules(dirs: Iterable[str]) -> dict[str, str]:
    """Third-party top-level module -> the first file (relative to the repo) that imports it.

    Every Import/ImportFrom node counts, so imports inside functions and ``try`` blocks (such as
    config.py's ament_index_python) are found; relative imports are the package's own.
    """
    found: dict[str, str] = {}
    for directory in dirs:
        for path in sorted((REPO / directory).rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    names = [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    top = name.partition(".")[0]
                    if top in sys.stdlib_module_names or top == "__future__" or top in OWN_MODULES:
                        continue
                    found.setdefault(top, str(path.relative_to(REPO)))
        for path in sorted((REPO / directory).rglob("*.launch.xml")):
            # an XML launch file needs launch's XML frontend, launch_ros's actions and `ros2 launch`
            for needed in ("launch_xml", "launch_ros", "ros2launch"):
                found.setdefault(needed, str(path.relative_to(REPO)))
    return found


def rosdep_keys(modules: dict[str, str]) -> dict[str, str]:
    """Rosdep key -> the module that needs it; a module missing from ROSDEP_KEYS fails the test."""
    missing = {m: f for m, f in modules.items() if m not in ROSDEP_KEYS}
    assert not missing, "\n".join(
        f"{f} imports {m!r}, which test/test_package_xml.py does not know: add {m!r} -> its rosdep key "
        f"to ROSDEP_KEYS there, and that key to package.xml" for m, f in sorted(missing.items()))
    return {ROSDEP_KEYS[m]: m for m in modules}


def declared(tag: str) -> list[str]:
    """The text of every ``<tag>`` directly under <package>, in file order."""
    return [(e.text or "").strip() for e in ET.parse(PACKAGE_XML).getroot().findall(tag)]


def setup_literal(name: str) -> str:
    """The string setup.py gives ``name``: the module-level ``PACKAGE = "..."`` or ``setup(version="...")``."""
    nodes = list(ast.walk(ast.parse(SETUP_PY.read_text(), filename=str(SETUP_PY))))
    values = [n.value for n in nodes
              if isinstance(n, ast.Assign) and any(isinstance(t, ast.Name) and t.id == name for t in n.targets)]
    values += [n.value for n in nodes if isinstance(n, ast.keyword) and n.arg == name]
    assert values, f"setup.py has no {name}; test_package_xml.py reads the package name/version from it"
    value = values[0]
    assert isinstance(value, ast.Constant) and isinstance(value.value, str), \
        f"setup.py: {name} is not a string literal; test_package_xml.py reads it as one"
    return value.value


def test_every_runtime_import_is_an_exec_depend() -> None:
    modules = imported_modules(RUNTIME_DIRS)
    exec_depends = set(declared("exec_depend"))
    missing = {k: m for k, m in rosdep_keys(modules).items() if k not in exec_depends}
    assert not missing, "\n".join(
        f"{modules[m]} imports {m!r}: add <exec_depend>{k}</exec_depend> to package.xml"
        for k, m in sorted(missing.items()))


def test_every_test_import_is_declared() -> None:
    runtime = imported_modules(RUNTIME_DIRS)
    modules = {m: f for m, f in imported_modules(TEST_DIRS).items() if m not in runtime}
    depends = set(declared("test_depend")) | set(declared("exec_depend"))
    missing = {k: m for k, m in rosdep_keys(modules).items() if k not in depends}
    assert not missing, "\n".join(
        f"{modules[m]} imports {m!r}: add <test_depend>{k}</test_depend> to package.xml"
        for k, m in sorted(missing.items()))


def test_no_dependency_is_declared_that_nothing_imports() -> None:
    runtime = set(rosdep_keys(imported_modules(RUNTIME_DIRS)))
    tests = set(rosdep_keys(imported_modules(TEST_DIRS)))
    problems = []
    for key in declared("exec_depend"):
        if key in tests - runtime:
            problems.append(f"<exec_depend>{key}</exec_depend>: only test/ or tools/ import it; "
                            "make it a <test_depend> in package.xml")
        elif key not in runtime:
            problems.append(f"<exec_depend>{key}</exec_depend>: nothing in ftc_arm_ros/ imports it; "
                            "remove it from package.xml")
    for key in declared("test_depend"):
        if key not in runtime | tests:
            problems.append(f"<test_depend>{key}</test_depend>: nothing in test/ or tools/ imports it; "
                            "remove it from package.xml")
    assert not problems, "\n".join(problems)


def test_dependency_groups_are_sorted_and_unique() -> None:
    """Sorted lists keep diffs small and make a duplicate or a missing key easy to see."""
    for tag in ("exec_depend", "test_depend"):
        keys = declared(tag)
        assert keys == sorted(set(keys)), \
            f"package.xml: sort the <{tag}> entries alphabetically, each once: {sorted(set(keys))}"


def test_package_xml_is_format_3_and_agrees_with_setup_py() -> None:
    root = ET.parse(PACKAGE_XML).getroot()
    assert root.tag == "package" and root.get("format") == "3", \
        f'package.xml: the root must be <package format="3">, not <{root.tag} format="{root.get("format")}">'
    package, version = setup_literal("PACKAGE"), setup_literal("version")
    assert root.findtext("name") == package, \
        f"package.xml <name>{root.findtext('name')}</name> != setup.py PACKAGE {package!r}: make them equal"
    assert root.findtext("version") == version, \
        f"package.xml <version>{root.findtext('version')}</version> != setup.py version {version!r}: make them equal"
    assert root.findtext("export/build_type") == "ament_python", \
        "package.xml: <export><build_type>ament_python</build_type></export> is missing; colcon needs it"
