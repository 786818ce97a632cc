"""What every node of a run is started with: its ROS arguments, parameters, domain and discovery range."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

import yaml
from rclpy.parameter import Parameter

from .. import topics
from ..bringup import CLOCK_REMAP, NodeStart, graph_nodes
from .progress import Progress


def ros_args(config: Path, overrides: Sequence[str], namespace: str = "/") -> list[str]:
    """Command-line ROS arguments of a node of the run.

    The parameter file, sim time, the arm's own clock (:data:`~ftc_arm_ros.bringup.CLOCK_REMAP`),
    the namespace (when not the root), then the ``-p`` overrides (``name:=value`` for the node
    of a one-node process), which win.
    """
    args = ["--ros-args", "--params-file", str(config), "-p", "use_sim_time:=true",
            "-r", f"{CLOCK_REMAP[0]}:={CLOCK_REMAP[1]}"]
    ns = topics.normalize_namespace(namespace)
    if ns != "/":
        args += ["-r", f"__ns:={ns}"]
    for o in overrides:
        args += ["-p", o]
    return args


def parameters_of(overrides: Sequence[str]) -> list[Parameter]:
    """``name:=value`` overrides as rclpy parameters, the values read as YAML as rcl reads ``-p``.

    An empty list can only be a string array here (the reader lists), which rclpy cannot infer.
    """
    out = []
    for text in overrides:
        name, _, literal = text.partition(":=")
        value = yaml.safe_load(literal)
        out.append(Parameter(name, Parameter.Type.STRING_ARRAY, []) if value == [] else Parameter(name, value=value))
    return out


def run_nodes(progress: Progress, controller: str | None, record_to: Path | None, storage: str) -> list[NodeStart]:
    """The nodes of an ``ftc_arm run`` (:func:`~ftc_arm_ros.bringup.graph_nodes`, with the watcher)."""
    return graph_nodes(controller, record_to is not None, str(record_to), storage, watcher=True,
                       watcher_reads_states=progress.collect_states)


def isolated_env(domain_id: int | None, network: bool = False) -> dict[str, str]:
    """Environment with a ROS domain and localhost-only discovery unless ``network``."""
    env = dict(os.environ)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    if not network:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


_ROS_ENV = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")


def apply_ros_env(env: dict[str, str] | None) -> Callable[[], None]:
    """Put the run's domain and discovery range into this environment; returns the undo.

    rclpy.init reads both from the environment, so they must be set before it runs.
    """
    if env is None:
        return lambda: None
    old = {k: os.environ.get(k) for k in _ROS_ENV}
    for k in _ROS_ENV:
        if k in env:
            os.environ[k] = env[k]
        else:
            os.environ.pop(k, None)

    def restore() -> None:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return restore
