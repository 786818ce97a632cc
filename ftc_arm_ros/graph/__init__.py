"""Bring-up of the node graph for ``ftc_arm run``: separate processes or one composed process.

Both ways start the nodes :mod:`ftc_arm_ros.bringup` describes with the same parameter file,
keep discovery on localhost unless asked otherwise, wait until the controller's trajectory
status says "ended", then stop every node with SIGINT (or shutdown, when composed). A run
whose sim time stands still ends with the name of the node that stopped answering.

One room each: :mod:`.progress` follows a run from outside, :mod:`.discovery` looks for
another graph first, :mod:`.ros_env` is what every node is started with, :mod:`.processes`
and :mod:`.composed` are the two layouts. The names below are the public API; they load on
first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import exports

if TYPE_CHECKING:
    from ..signals import RunInterrupted, stop_on_signals
    from .composed import run_composed
    from .discovery import DomainLook, others_on_domain, refuse_shared_domain
    from .errors import DomainTakenError, GraphError
    from .processes import Proc, executable, pin, run_processes, stop_processes
    from .progress import CpuWindow, Progress, RunStats, SeenStatus, why_stalled
    from .ros_env import isolated_env, parameters_of, ros_args, run_nodes

_HOME = {
    "run_composed": "composed",
    "DomainLook": "discovery", "others_on_domain": "discovery", "refuse_shared_domain": "discovery",
    "DomainTakenError": "errors", "GraphError": "errors",
    "Proc": "processes", "executable": "processes", "pin": "processes", "run_processes": "processes",
    "stop_processes": "processes",
    "CpuWindow": "progress", "Progress": "progress", "RunStats": "progress", "SeenStatus": "progress",
    "why_stalled": "progress",
    "isolated_env": "ros_env", "parameters_of": "ros_env", "ros_args": "ros_env", "run_nodes": "ros_env",
    "RunInterrupted": "..signals", "stop_on_signals": "..signals",
}
"""The module each public name lives in."""

__all__ = [
    "CpuWindow",
    "DomainLook",
    "DomainTakenError",
    "GraphError",
    "Proc",
    "Progress",
    "RunInterrupted",
    "RunStats",
    "SeenStatus",
    "executable",
    "isolated_env",
    "others_on_domain",
    "parameters_of",
    "pin",
    "refuse_shared_domain",
    "ros_args",
    "run_composed",
    "run_nodes",
    "run_processes",
    "stop_on_signals",
    "stop_processes",
    "why_stalled",
]

__getattr__ = exports(__name__, _HOME)
