"""What a run of the graph starts: the nodes, their per-run parameters and remappings.

``ftc_arm run`` and ``launch/ftc_arm.launch.xml`` both come from :func:`graph_nodes`, so they
start the same nodes with the same parameters (a test regenerates the launch file and
compares). No rclpy here: the description is plain data.

The start gates are set here, not only in the parameter file, so a run records step 0 with
any parameter file: the plant waits for the controller (and the recorder) to read
``joint_states`` (and the fault detector, which reads it and the controller's references
transient-local, so it needs no gate of its own), and for the fault injector, the recorder
(and ``ftc_arm run``'s progress watcher) to read the clock (the injector announces the true alpha when it sees the clock
cross the fault time, and a crossing before it reads the clock is one it never sees); the
controller waits for the recorder to read its three outputs; the plant waits for the fault
schedule. Every node remaps ``/clock`` to the relative ``clock``: ``/clock`` at the
root namespace, ``/arm1/clock`` in ``/arm1``, so two arms on one domain keep their own sim time.
"""

from __future__ import annotations

from dataclasses import dataclass

from .core import FtcArmError

NODE_CLASSES = {
    "bag_recorder": "BagRecorder",
    "fault_injector": "FaultInjector",
    "trajectory_generator": "TrajectoryGenerator",
    "fault_detector": "FaultDetectorNode",
    "ftc_controller": "FtcControllerNode",
    "arm_plant": "ArmPlant",
}
"""Every node of the package, the one list: executable (also the node's name and the module
``ftc_arm_ros.nodes.<executable>``, whose ``main`` is the console script) to the node's class.
setup.py reads it (without importing the package) for the console scripts, a composed run for
the classes, ``ftc_arm run`` and the launch file for the order they start in (the gates make
any order work). A literal, so setup.py can read it."""

NODE_EXECUTABLES = tuple(NODE_CLASSES)
"""The executables in start order."""


def console_script(executable: str) -> str:
    """The setuptools console-script line of a node: ``arm_plant = ftc_arm_ros.nodes.arm_plant:main``."""
    return f"{executable} = ftc_arm_ros.nodes.{executable}:main"

CHECKPOINTED = ("arm_plant", "ftc_controller", "fault_injector")
"""The nodes that own run state and write a checkpoint in a separate-process run."""

RESPAWNABLE = frozenset({*CHECKPOINTED, "trajectory_generator"})
"""What ``--respawn`` restarts: not the recorder, whose successor would start a second bag."""

WATCHER = "ftc_arm_run"
"""The node ``ftc_arm run`` follows the run with (sim clock and the controller's status)."""

CLOCK_REMAP = ("/clock", "clock")
"""Each arm's own sim clock: relative, so it lands in the namespace."""


@dataclass(frozen=True)
class NodeStart:
    """One node of a run: its executable (also its node name) and per-run parameters.

    ``parameters`` values are literals as ``--ros-args -p name:=value`` and a launch file's
    ``<param value=...>`` take them (YAML): ``ftc``, ``1``, ``[ftc_controller, bag_recorder]``.
    """

    executable: str
    parameters: tuple[tuple[str, str], ...]
    respawnable: bool

    def ros_overrides(self, extra: dict[str, list[tuple[str, str]]] | None = None) -> list[str]:
        """The parameters, then this node's share of ``extra``, as ``-p name:=value`` literals.

        ``extra`` comes from :func:`split_overrides`. No ``node:`` prefix: rcl matches that
        against the node's full name, so ``arm_plant:x:=1`` misses ``/arm1/arm_plant``; a
        process of one node needs none.
        """
        mine = [*self.parameters, *(extra or {}).get(self.executable, [])]
        return [f"{name}:={value}" for name, value in mine]


class OverrideError(FtcArmError, ValueError):
    """An override that is not ``node:name:=value`` for a node of the graph."""


def split_overrides(overrides: list[str] | tuple[str, ...]) -> dict[str, list[tuple[str, str]]]:
    """``node:name:=value`` overrides by node, in order (later ones win)."""
    out: dict[str, list[tuple[str, str]]] = {}
    for text in overrides:
        target, sep, value = text.partition(":=")
        node, colon, name = target.partition(":")
        if not (sep and colon and node and name):
            raise OverrideError(f"override {text!r}: expected node:name:=value")
        if node not in NODE_EXECUTABLES:
            raise OverrideError(f"override {text!r}: no node {node!r} in the graph; expected one of "
                                + ", ".join(NODE_EXECUTABLES))
        out.setdefault(node, []).append((name, value))
    return out


def _names(names: list[str]) -> str:
    return "[" + ", ".join(names) + "]"


def graph_nodes(controller: str | None, record: bool, bag: str, storage: str = "mcap",
                watcher: bool = False, watcher_reads_states: bool = False) -> list[NodeStart]:
    """The nodes of one run and what each is told beyond the parameter file.

    ``controller``: the control law (None: as the parameter file says). ``record``: start
    ``bag_recorder`` writing ``bag`` (in ``storage``) and make the gates wait for it.
    ``watcher``: the plant also waits for :data:`WATCHER` to read the clock (``ftc_arm run``; a
    launch file has no watcher), and with ``watcher_reads_states`` to read ``joint_states``.
    """
    recorder = ["bag_recorder"] if record else []
    state_readers = ["ftc_controller", "fault_detector", *recorder,
                     *([WATCHER] if watcher and watcher_reads_states else [])]
    params: dict[str, list[tuple[str, str]]] = {
        "bag_recorder": [("output", bag), ("storage", storage), ("wait_for_fault_injector", "1")],
        "fault_injector": [],
        "trajectory_generator": [],
        "fault_detector": [],
        "ftc_controller": [*([("controller", controller)] if controller is not None else []),
                           ("wait_for_readers", _names(recorder)), ("wait_for_fault_injector", "1")],
        "arm_plant": [("wait_for_readers", _names(state_readers)),
                      ("wait_for_clock_readers",
                       _names(["fault_injector", *recorder, *([WATCHER] if watcher else [])])),
                      ("wait_for_fault_injector", "1")],
    }
    return [NodeStart(name, tuple(params[name]), name in RESPAWNABLE)
            for name in NODE_EXECUTABLES if record or name != "bag_recorder"]
