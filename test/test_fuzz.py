"""Fuzzing as tests: 10,000+ random and malformed messages, parameter sets and service calls.

Seeded (FTC_ARM_FUZZ_SEED, default 20261212), so a failure can be replayed; the seed is in
every assertion message. Each node is fuzzed on its own, in-process, so that what it must
drop follows from the message alone: the test classifies every message it sends with its own
reading of the rules (not the node's code), and the node's drop counters must match that
count exactly. Afterwards each node must still do its job, and /joint_states must never have
carried a NaN or Inf.
"""

from __future__ import annotations

import math
import os
import random
import time
from collections.abc import Callable
from typing import Any

import pytest
import rclpy
from builtin_interfaces.msg import Duration, Time
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ftc_arm_ros import topics
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.core.params import FAULT_PARAMS, PLANT_PARAMS, ParamSpec, validate
from ftc_arm_ros.core.schema import CONTROLLER_PARAMS
from ftc_arm_ros.nodes.arm_plant import ArmPlant
from ftc_arm_ros.nodes.fault_injector import FaultInjector
from ftc_arm_ros.nodes.ftc_controller import FtcControllerNode
from ftc_arm_ros.nodes.lifecycle import make_executor
from ftc_arm_ros.nodes.qos import LATCHED_QOS, STEP_QOS, STEP_READER_QOS

pytestmark = pytest.mark.graph

SEED = int(os.environ.get("FTC_ARM_FUZZ_SEED", "20261212"))
MAX_COMMAND = 1000.0
WEIRD = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, 5e-324, 0.0, -0.0]


def spin_until(executor: Any, cond: Callable[[], bool], what: str, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"seed {SEED}: timed out waiting for {what}"
        executor.spin_once(timeout_sec=0.02)


def number(rng: random.Random, scale: float) -> float:
    return rng.choice(WEIRD) if rng.random() < 0.3 else rng.uniform(-scale, scale)


def values(rng: random.Random, scale: float) -> list[float]:
    n = rng.choice([0, 1, 2, 2, 2, 3, 7])
    return [number(rng, scale) for _ in range(n)]


def pair_ok(v: list[float], lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False) -> bool:
    return (len(v) == 2 and all(math.isfinite(x) for x in v)
            and all((x > lo if lo_open else x >= lo) and x <= hi for x in v))


def schedule_ok(v: list[float]) -> bool:
    """A step timeline (no label): [t_f, alpha1, alpha2] with t_f a time whole nanoseconds hold (|t_f| < 1e9 s)."""
    return len(v) == 3 and math.isfinite(v[0]) and abs(v[0]) < 1e9 and pair_ok(v[1:], 0.0, 1.0, lo_open=True)


def random_param(rng: random.Random, spec: ParamSpec) -> Parameter:
    """A value of the right type most of the time, sometimes the wrong type or out of range."""
    r = rng.random()
    if r < 0.15:
        return Parameter(spec.name, value=rng.choice(["junk", 3, 2.5, [1.0], True]))
    if spec.kind == "double":
        return Parameter(spec.name, value=float(rng.choice([number(rng, 10.0), -1.0, 0.5, 1e9])))
    if spec.kind == "double_array":
        return Parameter(spec.name, value=[float(x) for x in values(rng, 10.0)] or [0.5, 0.5])
    if spec.kind == "integer":
        return Parameter(spec.name, value=rng.choice([-5, 0, 1, 2, 10**6]))
    if spec.kind == "string":
        return Parameter(spec.name, value=rng.choice([*(spec.choices or ()), "bogus", ""]))
    return Parameter(spec.name, value=rng.choice([["a"], []]))


def params_still_valid(node: Node, specs: tuple[ParamSpec, ...]) -> None:
    values_ = node.params.values  # type: ignore[attr-defined]
    for spec in specs:
        try:
            validate(spec, values_[spec.name])
        except ConfigError as exc:  # pragma: no cover - the assertion message is the point
            pytest.fail(f"seed {SEED}: {node.get_name()}.{spec.name} holds an invalid value: {exc}")


def fuzz_params(rng: random.Random, node: Node, specs: tuple[ParamSpec, ...], n: int) -> None:
    for _ in range(n):
        spec = rng.choice(specs)
        try:
            node.set_parameters([random_param(rng, spec)])
        except Exception as exc:  # rclpy raises for a type mismatch with the declared type
            assert type(exc).__name__ in ("InvalidParameterTypeException", "ParameterNotDeclaredException"), \
                f"seed {SEED}: set {spec.name} raised {exc!r}"
    params_still_valid(node, specs)


def test_plant_survives_random_commands_alphas_schedules_and_parameters(context: rclpy.Context) -> None:
    rng = random.Random(SEED)
    plant = ArmPlant(context=context, parameter_overrides=[Parameter("max_command", value=MAX_COMMAND)])
    fuzzer = Node("fuzzer", context=context)
    states: list[JointState] = []
    fuzzer.create_subscription(JointState, topics.JOINT_STATES, states.append, STEP_READER_QOS)
    pubs = {t: fuzzer.create_publisher(Float64MultiArray, t, STEP_QOS if t == topics.COMMANDS else LATCHED_QOS)
            for t in (topics.COMMANDS, topics.ACTUATOR_EFFECTIVENESS, topics.FAULT_SCHEDULE)}
    ex = make_executor(context)
    ex.add_node(plant)
    ex.add_node(fuzzer)
    spin_until(ex, lambda: plant.started and all(p.get_subscription_count() > 0 for p in pubs.values()), "start")
    bad = dict.fromkeys(pubs, 0)
    sent = dict.fromkeys(pubs, 0)
    for i in range(6000):
        topic = rng.choices(list(pubs), weights=[6, 2, 2])[0]
        if topic == topics.COMMANDS:
            data = values(rng, 5.0) if rng.random() < 0.7 else [number(rng, 5 * MAX_COMMAND) for _ in range(2)]
            limit = plant.config.max_command  # the fuzzed parameters may have changed it
            ok = pair_ok(data) and all(abs(x) <= limit for x in data)
        elif topic == topics.ACTUATOR_EFFECTIVENESS:
            data = values(rng, 1.5)
            ok = pair_ok(data, 0.0, 1.0, lo_open=True)
        else:
            data = [number(rng, 20.0), *values(rng, 1.5)[:2]]
            ok = schedule_ok(data)
        bad[topic] += not ok
        sent[topic] += 1
        pubs[topic].publish(Float64MultiArray(data=data))
        # taken before the next one: the latched topics keep only 10 messages in flight
        spin_until(ex, lambda: plant.drops.received[topic] == sent[topic], "a message")  # noqa: B023
        if i % 50 == 0:
            fuzz_params(rng, plant, PLANT_PARAMS, 1)
    for topic, expected in bad.items():
        got = plant.drops.counts[topic]
        assert got == expected, f"seed {SEED}: {topic}: dropped {got}, sent {expected} bad of {sent[topic]}"
    assert all(math.isfinite(v) for m in states for v in (*m.position, *m.velocity, *m.effort)), \
        f"seed {SEED}: a NaN or Inf reached /joint_states"
    k = plant.k  # still alive: one more valid command, one more step
    pubs[topics.COMMANDS].publish(Float64MultiArray(data=[0.1, 0.1]))
    spin_until(ex, lambda: plant.k == k + 1 or plant.refused_steps > 0, "a step after the fuzz")
    assert sum(sent.values()) == 6000
    for n in (plant, fuzzer):
        n.destroy_node()


def joint_state(rng: random.Random, stamp_ns: int) -> tuple[JointState, list[str], list[float], list[float]]:
    msg = JointState()
    names = rng.choice([["joint1", "joint2"]] * 6 + [["joint2", "joint1"], ["a", "b"], ["joint1"], []])
    pos = values(rng, 2.0) if rng.random() < 0.3 else [rng.uniform(-2, 2), rng.uniform(-2, 2)]
    vel = values(rng, 2.0) if rng.random() < 0.3 else [rng.uniform(-2, 2), rng.uniform(-2, 2)]
    msg.header.stamp = Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    msg.name, msg.position, msg.velocity = names, pos, vel
    return msg, names, pos, vel


def trajectory(rng: random.Random, defect: str | None = None) -> tuple[JointTrajectory, bool]:
    """A trajectory that covers [0, 10^6 s] when valid, or one with a defect."""
    msg = JointTrajectory()
    defect = defect or rng.choice(["none", "none", "names", "lengths", "times", "empty", "nan"])
    msg.joint_names = ["joint1", "joint3"] if defect == "names" else ["joint1", "joint2"]
    times = [0, 10**6] if defect != "times" else [5, 5]
    for k, t in enumerate(times):
        p = JointTrajectoryPoint(positions=[0.1 * k, 0.0], velocities=[0.0, 0.0], accelerations=[0.0, 0.0],
                                 time_from_start=Duration(sec=t))
        if defect == "lengths":
            p.velocities = [0.0]
        if defect == "nan":
            p.positions = [math.nan, 0.0]
        msg.points.append(p)
    if defect == "empty":
        msg.points = []
    return msg, defect == "none"


def test_controller_survives_random_states_trajectories_schedules_and_parameters(context: rclpy.Context) -> None:
    rng = random.Random(SEED + 1)
    ctrl = FtcControllerNode(context=context)
    fuzzer = Node("fuzzer", context=context)
    commands: list[Float64MultiArray] = []
    fuzzer.create_subscription(Float64MultiArray, topics.COMMANDS, commands.append, STEP_READER_QOS)
    js = fuzzer.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    traj = fuzzer.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, LATCHED_QOS)
    sched = fuzzer.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS)
    ex = make_executor(context)
    ex.add_node(ctrl)
    ex.add_node(fuzzer)
    first, _ = trajectory(rng, "none")  # a valid one first
    spin_until(ex, lambda: traj.get_subscription_count() > 0 and js.get_subscription_count() > 0, "matching")
    traj.publish(first)
    spin_until(ex, lambda: len(ctrl.trajectories) == 1, "the first trajectory")
    bad = {topics.JOINT_STATES: 0, topics.JOINT_TRAJECTORY: 0, topics.FAULT_SCHEDULE: 0}
    answered = 0
    states_sent = n_traj = n_sched = 0
    last_answered_ns = -1
    stamp_ns = 0
    for i in range(4000):
        r = rng.random()
        if r < 0.8:
            stamp_ns = max(0, stamp_ns + rng.choice([10**6] * 8 + [-5 * 10**6, 0, 10**9]))  # time jumps too
            msg, names, pos, vel = joint_state(rng, stamp_ns)
            well_formed = (sorted(names) == ["joint1", "joint2"] and len(pos) == 2 and len(vel) == 2
                           and all(math.isfinite(v) for v in (*pos, *vel)))
            restart = stamp_ns == 0 and last_answered_ns > 0  # sim time back to 0: a new run
            if well_formed and (stamp_ns > last_answered_ns or restart):  # answered once, in stamp order
                last_answered_ns, answered = stamp_ns, answered + 1
            else:
                bad[topics.JOINT_STATES] += 1
            js.publish(msg)
            states_sent += 1
            spin_until(ex, lambda: ctrl.drops.received[topics.JOINT_STATES] == states_sent, "a state")  # noqa: B023
        elif r < 0.9:  # a valid trajectory covers every later stamp
            m, ok = trajectory(rng)
            bad[topics.JOINT_TRAJECTORY] += not ok
            n_traj += 1
            traj.publish(m)
            spin_until(ex, lambda: ctrl.drops.received[topics.JOINT_TRAJECTORY] == n_traj + 1, "a trajectory")  # noqa: B023
        else:
            data = [number(rng, 20.0), *values(rng, 1.5)[:2]]
            bad[topics.FAULT_SCHEDULE] += not schedule_ok(data)
            n_sched += 1
            sched.publish(Float64MultiArray(data=data))
            spin_until(ex, lambda: ctrl.drops.received[topics.FAULT_SCHEDULE] == n_sched, "a schedule")  # noqa: B023
        if i % 40 == 0:
            fuzz_params(rng, ctrl, tuple(s for s in CONTROLLER_PARAMS if s.name != "controller"), 1)
    for topic, expected in bad.items():
        got = ctrl.drops.counts[topic]
        assert got == expected, f"seed {SEED}: {topic}: dropped {got}, sent {expected} bad"
    # a state is answered or, once a fuzzed gain made the law's command non-finite, withheld and the law
    # failed: the states after it are left unanswered
    assert ctrl.withheld <= 1 and (ctrl.law_failed is None) == (ctrl.withheld == 0)
    assert ctrl.law_failed is not None or ctrl.unanswered == 0
    assert ctrl.answered + ctrl.withheld + ctrl.unanswered == answered, \
        f"seed {SEED}: answered {ctrl.answered}, expected {answered}"
    assert all(math.isfinite(v) for m in commands for v in m.data), f"seed {SEED}: a non-finite command went out"
    for n in (ctrl, fuzzer):
        n.destroy_node()


def test_fault_injector_survives_time_jumps_parameters_and_service_calls(context: rclpy.Context) -> None:
    rng = random.Random(SEED + 2)
    inj = FaultInjector(context=context)
    fuzzer = Node("fuzzer", context=context)
    clock = fuzzer.create_publisher(Clock, topics.CLOCK, STEP_QOS)
    fuzzer.create_subscription(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS, lambda m: None, LATCHED_QOS)
    inject = fuzzer.create_client(Trigger, topics.INJECT_SERVICE)
    clear = fuzzer.create_client(Trigger, topics.CLEAR_SERVICE)
    ex = make_executor(context)
    ex.add_node(inj)
    ex.add_node(fuzzer)
    spin_until(ex, lambda: (inject.service_is_ready() and clear.service_is_ready()
                            and clock.get_subscription_count() > 0), "the services")
    answers = 0
    for _ in range(1000):
        r = rng.random()
        if r < 0.6:
            t = rng.choice([rng.uniform(0, 20), 0.0, 1e6, rng.uniform(0, 1e-3)])  # jumps back and forth
            clock.publish(Clock(clock=Time(sec=int(t), nanosec=int((t % 1) * 1e9))))
        elif r < 0.8:
            future = rng.choice([inject, clear]).call_async(Trigger.Request())
            spin_until(ex, future.done, "a service answer")
            result = future.result()
            assert result is not None and result.message, f"seed {SEED}: empty service answer"
            answers += 1
        else:
            fuzz_params(rng, inj, FAULT_PARAMS, 1)
        ex.spin_once(timeout_sec=0.0)
    future = inject.call_async(Trigger.Request())  # still alive and answering
    spin_until(ex, future.done, "the last answer")
    assert future.result() is not None and future.result().success, f"seed {SEED}: {future.result()}"
    assert inj.alpha is not None and 0.0 < inj.alpha[0] <= 1.0 and 0.0 < inj.alpha[1] <= 1.0
    assert answers > 0
    for n in (inj, fuzzer):
        n.destroy_node()


def test_recorder_and_generator_survive_junk_and_random_parameters(context: rclpy.Context, tmp_path: Any) -> None:
    from rosbags.highlevel import AnyReader

    from ftc_arm_ros.core.params import RECORDER_PARAMS, TRAJECTORY_PARAMS
    from ftc_arm_ros.nodes.bag_recorder import BagRecorder
    from ftc_arm_ros.nodes.trajectory_generator import TrajectoryGenerator

    rng = random.Random(SEED + 3)
    rec = BagRecorder(context=context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")), Parameter("storage", value="mcap")])
    gen = TrajectoryGenerator(context=context)
    fuzzer = Node("fuzzer", context=context)
    trajectories: list[JointTrajectory] = []
    fuzzer.create_subscription(JointTrajectory, topics.JOINT_TRAJECTORY, trajectories.append, LATCHED_QOS)
    pubs: dict[str, Any] = {
        topics.JOINT_STATES: fuzzer.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS),
        topics.CLOCK: fuzzer.create_publisher(Clock, topics.CLOCK, STEP_QOS),
        topics.ALPHA_HAT: fuzzer.create_publisher(Float64MultiArray, topics.ALPHA_HAT, STEP_QOS),
    }
    ex = make_executor(context)
    for n in (rec, gen, fuzzer):
        ex.add_node(n)
    recorded = {t: topics.qualify(t) for t in pubs}  # the recorder counts by resolved name
    spin_until(ex, lambda: all(recorded[t] in rec.counts for t in pubs) and bool(trajectories),
               "the recorder's subscriptions")
    sent = dict.fromkeys(pubs, 0)
    negative = 0
    for i in range(2000):
        topic = rng.choice(list(pubs))
        sec = rng.choice([0, 1, 5, 2**31 - 1, -1, -(2**31)])
        stamp = Time(sec=sec, nanosec=rng.randrange(10**9))
        if topic == topics.JOINT_STATES:
            msg: Any = JointState()
            msg.header.stamp = stamp
            msg.name = rng.choice([["joint1", "joint2"], [], ["x" * 300]])
            msg.position = values(rng, 1e300)
        elif topic == topics.CLOCK:
            msg = Clock(clock=stamp)
        else:
            msg = Float64MultiArray(data=values(rng, 1e300))
        negative += topic != topics.ALPHA_HAT and sec < 0
        sent[topic] += 1
        pubs[topic].publish(msg)
        spin_until(ex, lambda: rec.counts.get(recorded[topic], 0) == sent[topic], "a recorded message")  # noqa: B023
        if i % 20 == 0:
            fuzz_params(rng, rec, RECORDER_PARAMS, 1)
            fuzz_params(rng, gen, TRAJECTORY_PARAMS, 1)
    sent = {recorded[t]: n for t, n in sent.items()}
    assert rec.counts == {**rec.counts, **sent}, f"seed {SEED}: recorded {rec.counts}, sent {sent}"
    assert rec.unreadable_stamps == negative, f"seed {SEED}: {rec.unreadable_stamps} unreadable, {negative} sent"
    assert gen.set_parameters([Parameter("amplitude", value=[0.1, 0.1])])[0].successful  # still serving
    assert gen.params.values["amplitude"] == (0.1, 0.1)
    rec.close()
    with AnyReader([tmp_path / "bag"]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert all(counts[t] == n for t, n in sent.items()), f"seed {SEED}: the bag holds {counts}, sent {sent}"
    for n in (rec, gen, fuzzer):
        n.destroy_node()
