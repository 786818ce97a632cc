"""What needs no ROS loads no rclpy: the command line, a sweep and the analysis.

Each import runs in a fresh interpreter (this one may have loaded rclpy for other tests), so
the module sits with the tests that start processes.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

pytestmark = pytest.mark.graph


@pytest.mark.parametrize("modules", ["ftc_arm_ros.cli", "ftc_arm_ros.signals, ftc_arm_ros.sweep.runner",
                                     "ftc_arm_ros.core, ftc_arm_ros.analysis.report"])
def test_what_needs_no_ros_loads_no_rclpy(modules: str) -> None:
    """The command line, a sweep and the analysis start where rclpy is not installed (and faster)."""
    code = f"import sys, {modules}; sys.exit(1 if 'rclpy' in sys.modules else 0)"
    assert subprocess.run([sys.executable, "-c", code], timeout=120).returncode == 0, modules
