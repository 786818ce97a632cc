"""ament_python build of ftc_arm_ros; console scripts land in lib/ftc_arm_ros for ros2 run."""

import ast
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "ftc_arm_ros"


def node_executables() -> list[str]:
    """The nodes' executables from ftc_arm_ros/bringup.py's NODE_CLASSES, the one list of them.

    Read as text: setup.py runs before the package (and numpy, which it imports) is installed.
    """
    tree = ast.parse((Path(__file__).resolve().parent / PACKAGE / "bringup.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "NODE_CLASSES" for t in node.targets):
            return list(ast.literal_eval(node.value))
    raise RuntimeError("ftc_arm_ros/bringup.py defines no NODE_CLASSES literal")


def law_names() -> list[str]:
    """The package's own laws from ftc_arm_ros/core/params.py's CONTROLLER_NAMES literal (read as text, as above)."""
    tree = ast.parse((Path(__file__).resolve().parent / PACKAGE / "core" / "params.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.AnnAssign) and getattr(node.target, "id", "") == "CONTROLLER_NAMES":
            assert node.value is not None
            return list(ast.literal_eval(node.value))
    raise RuntimeError("ftc_arm_ros/core/params.py defines no CONTROLLER_NAMES literal")


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE}/config/faults", sorted(glob("config/faults/*.yaml"))),
        (f"share/{PACKAGE}/config/robots", sorted(glob("config/robots/*"))),
        # ros2 launch ftc_arm_ros ftc_arm.launch.xml (or .launch.py) finds them here.
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.xml") + glob("launch/*.launch.py"))),
    ],
    python_requires=">=3.10",
    # ROS wheels are deliberately absent: on a ROS machine rclpy comes from the ROS install;
    # the Makefile installs the PyPI wheels where ROS is absent (requirements.txt).
    install_requires=["numpy", "numba", "PyYAML", "rosbags>=0.11", "matplotlib>=3.8", "setuptools"],
    zip_safe=False,  # numba caches its compiled kernels beside their source
    maintainer="ftc_arm_ros developers",
    maintainer_email="dev@ftc-arm-ros.invalid",
    description="Adaptive fault-tolerant control of a 2-DoF arm as ROS 2 nodes",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        # the same lines as bringup.console_script (test_launch.py checks)
        "console_scripts": ["ftc_arm = ftc_arm_ros.cli:main",
                            *(f"{exe} = ftc_arm_ros.nodes.{exe}:main" for exe in node_executables())],
        # the package's own laws, registered as any other package's law is (docs/your_law.md)
        "ftc_arm_ros.laws": [f"{name} = ftc_arm_ros.core.builtin_laws:{name.upper()}" for name in law_names()],
    },
)
