"""colcon puts every console script where ``ros2 run`` looks: <prefix>/lib/ftc_arm_ros/<exe>."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from importlib.metadata import distribution
from pathlib import Path

import pytest

from ftc_arm_ros.core.faults import PROFILES

pytestmark = pytest.mark.colcon

REPO = Path(__file__).resolve().parents[1]
COLCON = Path(sys.executable).with_name("colcon")


@pytest.fixture(scope="module")
def install_prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if not COLCON.exists():
        pytest.fail(f"colcon is not installed beside {sys.executable}; run `make test` to set up .venv")
    work = tmp_path_factory.mktemp("colcon")
    # Build from a copy so the build leaves nothing in the checkout.
    src = work / "src" / "ftc_arm_ros"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "install", "log", "runs", "*.egg-info", "__pycache__", ".*_cache"))
    proc = subprocess.run(
        [str(COLCON), "--log-base", str(work / "log"), "build", "--base-paths", str(work / "src"),
         "--build-base", str(work / "build"), "--install-base", str(work / "install")],
        cwd=work, capture_output=True, text=True, timeout=300, check=False,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return work / "install" / "ftc_arm_ros"


def _console_scripts() -> list[str]:
    eps = distribution("ftc_arm_ros").entry_points
    return sorted(ep.name for ep in eps if ep.group == "console_scripts")


def test_every_console_script_is_in_lib_package(install_prefix: Path) -> None:
    scripts = _console_scripts()
    assert "ftc_arm" in scripts
    for exe in scripts:
        path = install_prefix / "lib" / "ftc_arm_ros" / exe
        assert path.is_file() and os.access(path, os.X_OK), f"{exe} missing at {path}"
    assert (install_prefix / "share" / "ftc_arm_ros" / "config" / "paper.yaml").is_file()
    assert sorted(p.stem for p in (install_prefix / "share" / "ftc_arm_ros" / "config" / "faults").glob("*.yaml")) == \
        sorted(PROFILES)
    assert (install_prefix / "share" / "ament_index" / "resource_index" / "packages" / "ftc_arm_ros").is_file()
    # ros2 launch ftc_arm_ros <file> looks in share/ftc_arm_ros/launch; every file the launch file
    # names through $(find-pkg-share ftc_arm_ros) must be in the install, not only in the checkout.
    share = install_prefix / "share" / "ftc_arm_ros"
    for launch_file in ("ftc_arm.launch.xml", "ftc_arm.launch.py"):
        assert (share / "launch" / launch_file).is_file(), f"{launch_file} is not installed"
    xml = (share / "launch" / "ftc_arm.launch.xml").read_text()
    named = [part.split('"')[0] for part in xml.split("$(find-pkg-share ftc_arm_ros)")[1:]]
    assert named, "the launch file names no file of the package"
    for relative in named:
        assert relative.startswith("/") and (share / relative.lstrip("/")).is_file(), (
            f"$(find-pkg-share ftc_arm_ros){relative} is not in {share}")


def test_ament_index_finds_the_prefix_as_ros2_run_does(install_prefix: Path) -> None:
    env = {**os.environ, "AMENT_PREFIX_PATH": str(install_prefix)}
    code = (
        "from ament_index_python.packages import get_package_prefix, get_package_share_directory;"
        "print(get_package_prefix('ftc_arm_ros'));print(get_package_share_directory('ftc_arm_ros'))"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=60, check=True).stdout.split()
    assert Path(out[0]) == install_prefix
    assert Path(out[1]) == install_prefix / "share" / "ftc_arm_ros"
    exe = Path(out[0]) / "lib" / "ftc_arm_ros" / "ftc_arm"
    run = subprocess.run([str(exe), "--help"], env=env, capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0 and "usage: ftc_arm" in run.stdout
