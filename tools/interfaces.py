"""Render docs/interfaces.md from the package's own definitions, so the document cannot go stale.

Run from the repository root: ``python -m tools.interfaces > docs/interfaces.md`` (or
``python tools/interfaces.py > docs/interfaces.md``). ``test/test_interfaces_doc.py`` fails
when the committed file differs from a fresh rendering.

What is generated and from where:

- executables and node names: ``ftc_arm_ros.bringup`` (``NODE_EXECUTABLES``, ``RESPAWNABLE``,
  ``CHECKPOINTED``, ``WATCHER``, ``graph_nodes``);
- topic and service names, and the recorded topics' message types: ``ftc_arm_ros.topics``;
- every node's parameters: ``ftc_arm_ros.core.params`` (``NODE_PARAMS`` of ``ParamSpec``).

Who publishes what, QoS and the types of the topics the recorder leaves out are not in those
modules; they are the hand-written tables below (:data:`TOPIC_NOTES`, :data:`SERVICE_NOTES`).
The renderer refuses to run when a name in ``topics`` has no entry there, or an entry names
nothing that exists, so the prose cannot silently drift from the code. Only the three modules
above are imported.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from ftc_arm_ros import bringup, topics
from ftc_arm_ros.core import params, schema
from ftc_arm_ros.core import registry as law_registry

REGENERATE = "python -m tools.interfaces > docs/interfaces.md"
"""The command that rewrites the document (run from the repository root)."""

STEP = "reliable, transient local (written; the nodes that answer steps read volatile), keep last 10000"
LATCHED = "reliable, transient local, keep last 10"
STATUS = "reliable, transient local, keep last 1"


@dataclass(frozen=True)
class TopicNote:
    """What the code of ``topics.py`` does not say about one topic."""

    publishers: str
    subscribers: str
    qos: str
    meaning: str
    msg_type: str = ""
    """Only for topics missing from ``topics.RECORDED``, which gives the type of the others."""


TOPIC_NOTES: dict[str, TopicNote] = {
    topics.CLOCK: TopicNote(
        "`arm_plant`", "every node with `use_sim_time` (rclpy's TimeSource); `fault_injector` and "
        "`ftc_arm_run` read it best-effort, depth 1", STEP,
        "Sim time, every `clock_period` sim seconds (10 ms in `config/paper.yaml`; 0 = every step). "
        "Every node remaps `/clock` to the relative `clock`, so each namespace has its own clock."),
    topics.JOINT_STATES: TopicNote(
        "`arm_plant`", "`ftc_controller`, `fault_detector`", STEP,
        "The state of step k, stamped t_k = k dt: position, velocity (as measured: with the sensor "
        "noise, if any), and as effort the torque applied over the step that ended at the stamp."),
    topics.GROUND_TRUTH: TopicNote(
        "`arm_plant`", "", STEP,
        "While sensor noise is on (`position_noise_std`, `velocity_noise_std` > 0): the true state "
        "of each step, with the same stamp as joint_states. The metrics use it when a bag has it."),
    topics.COMMANDS: TopicNote(
        "`ftc_controller`", "`arm_plant`", STEP,
        "u_k, one per answered state, unstamped. One zero command after the trajectory ends."),
    topics.JOINT_TRAJECTORY: TopicNote(
        "`trajectory_generator`", "`ftc_controller`", LATCHED,
        "The whole reference, points every `point_period`, published once and again on a "
        "parameter change (from the current sim time on)."),
    topics.REFERENCE: TopicNote(
        "`ftc_controller`", "`fault_detector` (the command it answered each state with)", STEP,
        "Per answered step, with the step's stamp: q_d as position, qdot_d as velocity, u as "
        "effort. The analysis aligns the steps on these stamps."),
    topics.ALPHA_HAT: TopicNote(
        "`ftc_controller`", "", STEP,
        "The effectiveness estimate per answered step, unstamped. `ctc` publishes [1, 1]; "
        "`mrac_pid` publishes 1/theta."),
    topics.ACTUATOR_EFFECTIVENESS: TopicNote(
        "`fault_injector`", "`arm_plant`", LATCHED,
        "The alpha of a step fault when it begins and whatever `inject` and `clear` set; never at "
        "start-up (the plant starts healthy). The plant applies it from the next step it starts "
        "after receiving it, until the next timeline; a profile whose alpha varies is on the schedule only."),
    topics.FAULT_SCHEDULE: TopicNote(
        "`fault_injector`", "`arm_plant`, `ftc_controller`", LATCHED,
        "The fault timeline `[t_f, alpha1, alpha2, *profile values]`, the profile in "
        "`layout.dim[0].label` (docs/faults.md), sent ahead of time and on every parameter change. "
        "The plant evaluates it at each step (in whole ns); the FC laws read the known fault from it."),
    topics.TRAJECTORY_STATUS: TopicNote(
        "`ftc_controller`", "`ftc_arm_run`", STATUS,
        "On every change: `state` (waiting, running, ended), `end_time_s`, `answered`. "
        "\"ended\" is the end of a run.", msg_type="diagnostic_msgs/msg/DiagnosticArray"),
    topics.RECORDER_STATUS: TopicNote(
        "`bag_recorder`", "`ftc_arm_run`", STATUS,
        "Messages written per topic, whenever the counts change (at most 10 Hz); an ERROR if a "
        "write fails.", msg_type="diagnostic_msgs/msg/DiagnosticArray"),
    topics.DETECTOR_STATUS: TopicNote(
        "`fault_detector`", "", STATUS,
        "On every change of an actuator's level or detection, or of the intervals missed: one status per "
        "actuator (`fault_detector: joint1`, `fault_detector: joint2`; OK, WARN while the test fails within "
        "its hold, ERROR once a fault is declared, latched for the run) with `actuator`, `detected_at` "
        "(sim s, empty while none), `estimated_alpha`, `missed_intervals` (the run's intervals it did not "
        "take: before its first state, or with a lost command) and `coverage` (the share it took, as of "
        "the stamp) (docs/detection.md)."),
    topics.DIAGNOSTICS: TopicNote(
        "`arm_plant`, `ftc_controller`, `fault_detector`", "`ftc_arm_run`, any monitor",
        "reliable, volatile, keep last 10",
        "Status at 1 Hz: commands, watchdog, saturation, dropped inputs (plant); one status per "
        "actuator from alpha_hat, dropped inputs (controller); the detector's per-actuator statuses "
        "and dropped inputs. Names carry the namespace.",
        msg_type="diagnostic_msgs/msg/DiagnosticArray"),
}
"""Keyed by the names in ``topics.py``. Publishers found by ``create_publisher`` in ``ftc_arm_ros/nodes``."""


@dataclass(frozen=True)
class ServiceNote:
    """Server, type and effect of one service."""

    server: str
    srv_type: str
    meaning: str


SERVICE_NOTES: dict[str, ServiceNote] = {
    topics.INJECT_SERVICE: ServiceNote(
        "`fault_injector`", "std_srvs/srv/Trigger",
        "Start the configured fault profile now: `fault_time` becomes the injector's sim time "
        "(`ftc_arm fault inject`)."),
    topics.CLEAR_SERVICE: ServiceNote(
        "`fault_injector`", "std_srvs/srv/Trigger",
        "End the fault: `fault_time` = -1, healthy (alpha = [1, 1], no bias, nothing stuck) from "
        "the next step (`ftc_arm fault clear`)."),
}

NODE_ROLES: dict[str, str] = {
    "arm_plant": "the 2-DoF arm: integrates the dynamics with RK4, applies faults and disturbance",
    "trajectory_generator": "the reference q_d(t) as one latched JointTrajectory",
    "ftc_controller": "the control law (`ftc`, `ftc_rls`, `ctc` or a comparison method) and the alpha_hat estimate",
    "fault_detector": "fault detection and isolation: which actuator failed, when, and its effectiveness",
    "fault_injector": "owns the fault: the timeline of the chosen profile, the inject and clear services",
    "bag_recorder": "writes the topics to a rosbag2 folder (mcap or sqlite3), as received (raw bytes)",
}


def _names() -> tuple[dict[str, str], dict[str, str]]:
    """Topic and service names of ``topics.py``: its upper-case string constants, by constant."""
    found = {key: value for key, value in vars(topics).items() if key.isupper() and isinstance(value, str)}
    services = {k: v for k, v in found.items() if k.endswith("_SERVICE")}
    return {k: v for k, v in found.items() if k not in services}, services


def check() -> list[str]:
    """Everything the hand-written tables lack or name in vain; empty if they match the code."""
    problems = []
    topic_names, service_names = _names()
    for name in [*topics.RECORDED, *topic_names.values()]:
        if name not in TOPIC_NOTES:
            problems.append(f"topic {name}: no entry in TOPIC_NOTES")
    for name in TOPIC_NOTES:
        if name not in topic_names.values():
            problems.append(f"TOPIC_NOTES names {name}, which ftc_arm_ros/topics.py does not define")
        elif name not in topics.RECORDED and not TOPIC_NOTES[name].msg_type:
            problems.append(f"topic {name} is not in topics.RECORDED: TOPIC_NOTES must give its type")
    for name in service_names.values():
        if name not in SERVICE_NOTES:
            problems.append(f"service {name}: no entry in SERVICE_NOTES")
    for name in SERVICE_NOTES:
        if name not in service_names.values():
            problems.append(f"SERVICE_NOTES names {name}, which ftc_arm_ros/topics.py does not define")
    for node in [*bringup.NODE_EXECUTABLES, *schema.NODE_PARAMS]:
        if node not in NODE_ROLES:
            problems.append(f"node {node}: no entry in NODE_ROLES")
    for node in NODE_ROLES:
        if node not in bringup.NODE_EXECUTABLES:
            problems.append(f"NODE_ROLES names {node}, which is not in bringup.NODE_EXECUTABLES")
    return sorted(set(problems))


def _cell(text: str) -> str:
    """``text`` safe inside a Markdown table cell."""
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def _code(text: str) -> str:
    return f"`{text}`" if text else ""


def _value(value: params.ParamValue) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, str):
        return f"'{value}'"
    return repr(value)


def _kind(spec: params.ParamSpec) -> str:
    kind = {"double_array": "double[]", "string_array": "string[]"}.get(spec.kind, spec.kind)
    return kind.replace("[]", f"[{spec.length}]") if spec.length is not None else kind


def _flags(spec: params.ParamSpec) -> str:
    flags = []
    if spec.read_only:
        flags.append("read-only")
    if not spec.required:
        flags.append("optional")
    return ", ".join(flags)


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return lines


def render() -> str:
    """The whole of docs/interfaces.md."""
    problems = check()
    if problems:
        raise ValueError("tools/interfaces.py is out of date with ftc_arm_ros:\n  " + "\n  ".join(problems))
    out = [
        "# Interfaces: executables, topics, services, parameters",
        "",
        "<!-- Generated by tools/interfaces.py from ftc_arm_ros/topics.py, ftc_arm_ros/bringup.py and",
        f"     ftc_arm_ros/core/params.py; do not edit. Regenerate: {REGENERATE} -->",
        "",
        "This file is generated from the package's own definitions, and a test fails when it",
        f"differs from a fresh rendering. Regenerate it with `{REGENERATE}`.",
        "How the nodes work together is in [design.md](design.md) and",
        "[ros_integration.md](ros_integration.md).",
        "",
        "## Executables and nodes",
        "",
        "Each executable runs one node of the same name. `ftc_arm run` starts them in this order",
        "without waiting between them; the start gates make any order work. `ftc_arm run` follows",
        f"the run with one more node of its own, `{bringup.WATCHER}`.",
        "",
    ]
    rows = []
    for i, exe in enumerate(bringup.NODE_EXECUTABLES, 1):
        rows.append([str(i), _code(exe), _code(exe), NODE_ROLES[exe],
                     "yes" if exe in bringup.CHECKPOINTED else "no",
                     "yes" if exe in bringup.RESPAWNABLE else "no"])
    out += _table(["start", "executable", "node", "what it is", "checkpoint", "`--respawn`"], rows)
    out += [
        "",
        "`checkpoint`: the node keeps its run state in the file its `checkpoint` parameter names.",
        "`--respawn`: `ftc_arm run --respawn N` restarts it when it dies, and it resumes from the checkpoint.",
        "",
        "## Topics",
        "",
        "Names are relative to the node's namespace: with `-r __ns:=/arm1`, `joint_states` is",
        "`/arm1/joint_states`, and at the root `/joint_states`. `/clock`, `/diagnostics` and `/rosout`",
        "stay absolute, and every node remaps `/clock` to `clock`.",
        "",
    ]
    topic_names, service_names = _names()
    ordered = [*topics.RECORDED, *[n for n in topic_names.values() if n not in topics.RECORDED]]
    rows = []
    for name in dict.fromkeys(ordered):
        note = TOPIC_NOTES[name]
        msg_type = topics.RECORDED.get(name, note.msg_type)
        rows.append([_code(name), msg_type, note.publishers, note.subscribers or "only `bag_recorder`",
                     "yes" if name in topics.RECORDED else "no", note.qos, note.meaning])
    out += _table(["name", "type", "published by", "read by", "recorded", "QoS", "what it carries"], rows)
    out += [
        "",
        "\"recorded\": in `topics.RECORDED`, what `bag_recorder` records when its `topics` parameter",
        "is empty. `bag_recorder` reads every recorded topic; \"read by\" names the other readers.",
        "QoS is the publisher's.",
        "",
        "## Services",
        "",
    ]
    rows = [[_code(name), SERVICE_NOTES[name].srv_type, SERVICE_NOTES[name].server,
             SERVICE_NOTES[name].meaning] for name in service_names.values()]
    out += _table(["name", "type", "served by", "what it does"], rows)
    out += [
        "",
        "## Control laws",
        "",
        f"Laws are entry points of the group `{law_registry.ENTRY_POINT_GROUP}`; the package registers its own",
        "(below) that way, and `ftc_controller`'s `controller` takes any installed one by name",
        "(`ftc_arm laws [--json]` lists them; a law's own parameters join `ftc_controller`'s).",
        "Writing one: [your_law.md](your_law.md).",
        "",
    ]
    rows = [[_code(name), entry.plugin.summary, "yes" if entry.plugin.estimates else "no",
             ", ".join(_code(s.name) for s in entry.plugin.params)]
            for name, entry in law_registry.builtins().laws.items()]
    out += _table(["law", "what it is", "alpha_hat estimated", "its parameters"], rows)
    out += [
        "",
        "## Parameters",
        "",
        "Every node declares its parameters from one schema (`ftc_arm_ros/core/params.py`), and the",
        "config loader checks files against the same schema, so a value is refused with the same words",
        "in both. \"allowed\" is the text those messages use. \"read-only\": a change at run time is",
        "refused. \"optional\": a config file may leave it out and gets the default. Every node also",
        "takes `use_sim_time`.",
    ]
    for node in schema.NODE_PARAMS:
        # the package's own laws only: a law installed from another package adds its parameters here
        specs = schema.controller_params(law_registry.builtins()) if node == "ftc_controller" else \
            schema.NODE_PARAMS[node]
        out += ["", f"### {node}", ""]
        rows = [[_code(s.name), _kind(s), _code(_value(s.default)), s.allowed(), _flags(s), s.description]
                for s in specs]
        out += _table(["parameter", "type", "default", "allowed", "flags", "description"], rows)
    out += [
        "",
        "## What `ftc_arm run` and the launch file set",
        "",
        "These values override the parameter file, so a run records step 0 whatever the file says",
        "(`bringup.graph_nodes`). Shown for `ftc_arm run --controller ftc --out DIR`. The launch file",
        "sets the same without `ftc_arm_run`, which only `ftc_arm run` has, and with `record:=false`",
        "leaves `bag_recorder` out of the graph and of the gates. `ftc_arm run --respawn` also gives",
        "each checkpointed node a `checkpoint` file in `DIR/checkpoints/`.",
        "",
    ]
    rows = []
    for start in bringup.graph_nodes("ftc", record=True, bag="DIR/bag", watcher=True):
        for name, value in start.parameters:
            rows.append([_code(start.executable), _code(name), _code(value)])
    out += _table(["node", "parameter", "value"], rows)
    return "\n".join(out) + "\n"


def main() -> int:
    """Print the document on stdout; on a mismatch with the code, say what and exit 1."""
    try:
        text = render()
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 1
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
