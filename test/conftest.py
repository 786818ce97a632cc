"""Shared fixtures: the paper scenario and variations of it."""

from __future__ import annotations

import copy
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from ftc_arm_ros.core.config import Scenario, scenario_from_mapping

# Every test run gets its own ROS domain with discovery on this host only, so parallel runs
# on a shared machine cannot hear each other (set before any test imports rclpy).
os.environ["ROS_DOMAIN_ID"] = str(10 + os.getpid() % 90)  # 10..99: clear of ephemeral ports
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

REPO = Path(__file__).resolve().parents[1]
PAPER_YAML = REPO / "config" / "paper.yaml"


def paper_document() -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load(PAPER_YAML.read_text())
    return doc


def scenario_with(**overrides: Any) -> Scenario:
    """The paper scenario with ``node__key=value`` overrides (e.g. ftc_controller__gamma=[1, 1])."""
    doc = copy.deepcopy(paper_document())
    for name, value in overrides.items():
        node, key = name.split("__")
        doc[node]["ros__parameters"][key] = value
    return scenario_from_mapping(doc, "test")


@pytest.fixture(scope="session")
def paper() -> Scenario:
    return scenario_with()


@pytest.fixture
def context() -> Iterator[Any]:
    """An rclpy Context of its own for one test, shut down after it (rclpy imported here, after
    the environment above is set)."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)
