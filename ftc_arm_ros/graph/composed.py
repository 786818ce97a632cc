"""The composed layout: every node of a run in this process, on one executor."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.task import Future

from ..bringup import NODE_CLASSES, split_overrides
from ..nodes.lifecycle import make_executor
from ..nodes.stamps import steady_clock
from .discovery import others_on_domain, refuse_shared_domain
from .errors import GraphError
from .progress import CpuWindow, Progress, RunStats, drain, own_cpu_s, why_stalled
from .ros_env import apply_ros_env, parameters_of, ros_args, run_nodes


def run_composed(
    config: Path,
    overrides: Sequence[str],
    progress: Progress,
    record_to: Path | None,
    storage: str = "mcap",
    timeout_s: float = 600.0,
    quiet: bool = False,
    env: dict[str, str] | None = None,
    controller: str | None = None,
    namespace: str = "/",
) -> RunStats:
    """All nodes in this process on one executor (``quiet``: no node logs on the console).

    ``env`` (from :func:`isolated_env`) sets the ROS domain and discovery range of the run;
    ``controller`` the control law (None: the parameter file's); ``namespace`` the arm's.
    ``overrides`` (``node:name:=value``) come last and win.
    """
    from .. import nodes as node_classes
    from ..nodes import FtcControllerNode
    from ..nodes.param_files import check_node

    factories: dict[str, Callable[..., Node]] = {exe: getattr(node_classes, cls) for exe, cls in NODE_CLASSES.items()}
    nodes = run_nodes(progress, controller, record_to, storage)
    extra = split_overrides(list(overrides))
    look = others_on_domain(dict(os.environ) if env is None else env)
    context = rclpy.Context()
    restore = apply_ros_env(env)
    # quiet only silences the console: /rosout keeps every record
    quiet_args = ["--disable-stdout-logs"] if quiet else []
    progress.nodes_log_here = not quiet
    rclpy.init(args=ros_args(config, [], namespace) + quiet_args, context=context)
    built: list[Node] = []
    try:
        watcher = progress.watcher(context, namespace)
        built.append(watcher)
        if look.needed:
            refuse_shared_domain(watcher, dict(os.environ), [s.executable for s in nodes], namespace, look)
        for start in nodes:  # one process, several nodes: each gets its own overrides
            built.append(factories[start.executable](
                context=context, parameter_overrides=parameters_of(start.ros_overrides(extra))))
            check_node(built[-1], [config])  # its keys in the file against what it declares, as run_node does
        controller_node = next(n for n in built if isinstance(n, FtcControllerNode))
        executor = make_executor(context)
        for node in built:
            executor.add_node(node)
        finished: Future = Future()
        deadline = time.monotonic() + timeout_s

        cpu = CpuWindow(lambda: {"composed": own_cpu_s()})

        hung: list[str] = []

        def tick() -> None:
            progress.report()
            cpu.update(progress)
            now = time.monotonic()
            stall = progress.stalled(now)
            if stall is not None and not finished.done():
                hung.append(f"{stall}; {why_stalled(progress, watcher, [s.executable for s in nodes], now)}")
            if (progress.done or progress.failure is not None or hung or now > deadline) and not finished.done():
                finished.set_result(progress.done)

        watcher.create_timer(0.25, tick, clock=steady_clock())
        while not finished.done():  # a finite timeout: EventsExecutor busy-waits without one
            executor.spin_until_future_complete(finished, timeout_sec=1.0)
        cpu.update(progress)
        if progress.failure is not None:
            raise GraphError(progress.failure)
        if hung:
            raise GraphError(hung[0])
        drain(executor, progress, record_to is not None and progress.finished)
        progress.report(final=True)
        if not progress.done:
            raise GraphError(f"composed run did not finish within {timeout_s:g} s (sim t = {progress.sim_time:g})")
        if controller_node.answered <= 0:
            raise GraphError("ftc_controller answered no state")
        return RunStats(codes={"composed": 0}, cpu_s=cpu.stats, window_s=cpu.window_s)
    finally:
        for node in reversed(built):
            close = getattr(node, "close", None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        restore()
