"""Topic and service names of the graph, relative to each node's namespace.

At the root namespace they resolve to ``/joint_states``, ``/ftc_controller/reference`` and so
on; a node started with ``-r __ns:=/arm1`` finds them all under ``/arm1``. ``/clock``,
``/diagnostics`` and ``/rosout`` stay absolute, as in every ROS graph; two simulated arms on
one domain each remap their own clock (``-r /clock:=/arm1/clock``, :func:`clock_topic`).
"""

from __future__ import annotations

CLOCK = "/clock"
JOINT_STATES = "joint_states"
# The true state (JointState, the same stamps as joint_states), published while sensor noise is on:
# joint_states then carries what a sensor measures, this what the arm did.
GROUND_TRUTH = "arm_plant/ground_truth"
COMMANDS = "effort_controller/commands"
JOINT_TRAJECTORY = "ftc_controller/joint_trajectory"
REFERENCE = "ftc_controller/reference"
ALPHA_HAT = "ftc_controller/alpha_hat"
# diagnostic_msgs/DiagnosticArray, latched, on every change: waiting, running, ended (the end
# of a run is this message: the controller sends a zero command and publishes "ended").
TRAJECTORY_STATUS = "ftc_controller/trajectory_status"
# diagnostic_msgs/DiagnosticArray, latched, whenever the counts changed (at most 10 Hz): how many
# messages bag_recorder has written per topic, so a bring-up stops it only once it has them all.
RECORDER_STATUS = "bag_recorder/status"
ACTUATOR_EFFECTIVENESS = "fault_injector/actuator_effectiveness"
# The fault timeline [t_f, alpha1, alpha2, *the profile's values], the profile in layout.dim[0].label
# (core.faults.FaultTimeline.to_message): the plant evaluates it at each step, whatever the delivery delay.
FAULT_SCHEDULE = "fault_injector/schedule"
# diagnostic_msgs/DiagnosticArray, latched, on every change of an actuator's level or detection:
# one status per actuator ("fault_detector: joint1"), key values actuator, detected_at, estimated_alpha.
DETECTOR_STATUS = "fault_detector/status"
INJECT_SERVICE = "fault_injector/inject"
CLEAR_SERVICE = "fault_injector/clear"

DIAGNOSTICS = "/diagnostics"  # diagnostic_msgs/DiagnosticArray from arm_plant, ftc_controller and fault_detector, 1 Hz

JOINT_NAMES = ("joint1", "joint2")

# What bag_recorder records by default, with message types (names relative to its namespace).
RECORDED: dict[str, str] = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    JOINT_STATES: "sensor_msgs/msg/JointState",
    GROUND_TRUTH: "sensor_msgs/msg/JointState",
    COMMANDS: "std_msgs/msg/Float64MultiArray",
    JOINT_TRAJECTORY: "trajectory_msgs/msg/JointTrajectory",
    REFERENCE: "sensor_msgs/msg/JointState",
    ALPHA_HAT: "std_msgs/msg/Float64MultiArray",
    ACTUATOR_EFFECTIVENESS: "std_msgs/msg/Float64MultiArray",
    FAULT_SCHEDULE: "std_msgs/msg/Float64MultiArray",
    DETECTOR_STATUS: "diagnostic_msgs/msg/DiagnosticArray",
}


class NamespaceError(ValueError):
    """A namespace that ROS would refuse."""


def normalize_namespace(namespace: str) -> str:
    """``''``, ``'/'``, ``'arm1'`` or ``'/arm1/'`` as ROS writes it: ``'/'`` or ``'/arm1'``.

    Raises :class:`NamespaceError` naming the bad part: each token must start with a letter or
    an underscore and hold only letters, digits and underscores, with no ``__`` (rcl's rules).
    """
    tokens = [t for t in namespace.strip("/").split("/")] if namespace.strip("/") else []
    for token in tokens:
        if not token:
            raise NamespaceError(f"namespace {namespace!r}: empty token (a '//' in it)")
        if not (token[0].isascii() and (token[0].isalpha() or token[0] == "_")):
            raise NamespaceError(f"namespace {namespace!r}: token {token!r} must start with a letter or '_'")
        if not all(c.isascii() and (c.isalnum() or c == "_") for c in token):
            raise NamespaceError(f"namespace {namespace!r}: token {token!r} may hold only letters, digits and '_'")
        if "__" in token:
            raise NamespaceError(f"namespace {namespace!r}: token {token!r} holds '__', which ROS reserves")
    return "/" + "/".join(tokens)


def qualify(name: str, namespace: str = "/") -> str:
    """The absolute name a node in ``namespace`` gives the relative ``name`` (absolute ones stay)."""
    if name.startswith("/"):
        return name
    ns = normalize_namespace(namespace)
    return f"/{name}" if ns == "/" else f"{ns}/{name}"


def clock_topic(namespace: str = "/") -> str:
    """The sim clock of the arm in ``namespace``: ``/clock`` at the root, ``<ns>/clock`` below it."""
    ns = normalize_namespace(namespace)
    return CLOCK if ns == "/" else f"{ns}/clock"
