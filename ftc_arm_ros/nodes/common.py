"""What every node shares: QoS profiles, schema-driven parameters, throttled drops, main()."""

from __future__ import annotations

import array
import math
import os
import sys
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
import rclpy.logging
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from .. import topics
from ..core import checkpoint
from ..core.errors import CheckpointError, ConfigError, ParamFileError
from ..core.params import EXECUTOR_NAMES, ParamSpec, ParamValue, validate
from . import param_files
from .errors import RECORDING_FAILED_EXIT, RecordingError

STEP_DEPTH = 10_000
"""History of per-step topics: 5 s of steps at 2 kHz. The plant never waits for a recorder,
so a recorder that stalls (a flush, a busy machine) must find every step it has not read
yet still in the writers' history; at depth 100 a 50-ms stall lost steps."""
# Lockstep traffic: nothing may be lost.
STEP_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST, depth=STEP_DEPTH,
)
# State a late joiner must still get (true alpha, fault schedule, trajectory).
LATCHED_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST, depth=10,
)

# The sim clock as rclpy's TimeSource and `ros2 bag play --clock` read it: only the latest
# value matters, and a best-effort reader also matches a best-effort clock publisher.
CLOCK_QOS = QoSProfile(
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST, depth=1,
)
# A status that changes seldom and must reach a reader that joins late (the end of a run).
STATUS_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST, depth=1,
)

_TYPES = {
    "double": Parameter.Type.DOUBLE,
    "double_array": Parameter.Type.DOUBLE_ARRAY,
    "string": Parameter.Type.STRING,
    "string_array": Parameter.Type.STRING_ARRAY,
    "integer": Parameter.Type.INTEGER,
}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """ROS descriptor of a schema entry: type, description with the allowed values, range."""
    d = ParameterDescriptor(
        name=spec.name,
        type=_TYPES[spec.kind].value,
        description=f"{spec.description}; {spec.allowed()}",
        read_only=spec.read_only,
    )
    if spec.kind == "double" and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)]
    if spec.kind == "integer" and spec.low is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=2**31 - 1, step=1)]
    return d


def ros_value(spec: ParamSpec, value: Any) -> Any:
    """A parameter value as plain Python for the schema.

    ROS hands arrays over as array.array, and an empty string array can only be declared as
    "string array, no value", which then arrives as None: that None is the empty default.
    """
    if isinstance(value, (array.array, tuple)):
        return list(value)
    if value is None and spec.kind == "string_array":
        return []
    return value


def _reason(node_name: str, exc: ParameterException) -> str:
    """The schema's words out of rclpy's "Invalid parameter value (...). Reason: ...: name"."""
    text = str(exc).split("Reason: ", 1)[-1].rsplit(": ", 1)[0]
    return text if text.startswith(f"{node_name}.") else f"{node_name}: {text}"


class SchemaParameters:
    """Declares a node's parameters from the schema and validates every set against it.

    A refused set returns ``successful=False`` with the schema's reason and changes nothing;
    a refused start-up value (``--ros-args -p``) raises :class:`ConfigError` with that reason.
    ``check`` may add cross-parameter rules; it gets the would-be values and raises
    :class:`ConfigError`. ``on_change`` runs after an accepted set with the changed names.
    """

    def __init__(
        self,
        node: Node,
        specs: Sequence[ParamSpec],
        check: Callable[[dict[str, ParamValue]], None] | None = None,
    ) -> None:
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._check = check
        self.on_change: Callable[[set[str]], None] | None = None
        self.values: dict[str, ParamValue] = {}
        self._declaring = True
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._accepted)
        for spec in specs:
            default: Any = list(spec.default) if isinstance(spec.default, tuple) else spec.default
            ignore_override = False
            if spec.kind == "string_array" and not default:
                default = Parameter.Type.STRING_ARRAY
                # rclpy re-infers an override's type from its value, and [] comes out BYTE_ARRAY:
                # an empty override is the (empty) default, declared as a string array
                override = node._parameter_overrides.get(spec.name)
                ignore_override = override is not None and override.value == []
            try:
                param = node.declare_parameter(spec.name, default, descriptor(spec), ignore_override=ignore_override)
            except ParameterException as exc:  # rclpy wraps the reason _validate gave
                raise ConfigError(_reason(node.get_name(), exc)) from None
            self.values[spec.name] = validate(spec, ros_value(spec, param.value))
        self._declaring = False
        if check is not None:
            try:
                check(dict(self.values))
            except ConfigError as exc:
                raise ConfigError(f"{node.get_name()}: {exc}") from exc

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        proposed = dict(self.values)
        try:
            for p in params:
                spec = self._specs.get(p.name)
                if spec is None:
                    continue  # use_sim_time and other rclpy-owned parameters
                proposed[p.name] = validate(spec, ros_value(spec, p.value), f"{self._node.get_name()}.")
            if self._check is not None and not self._declaring:
                self._check(proposed)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _accepted(self, params: list[Parameter]) -> None:
        changed = set()
        for p in params:
            spec = self._specs.get(p.name)
            if spec is not None:
                self.values[p.name] = validate(spec, ros_value(spec, p.value))
                changed.add(p.name)
        if changed and self.on_change is not None:
            self.on_change(changed)


def closing_logger(node: Node) -> RcutilsLogger:
    """The node's logger, or a console-only one once a signal has shut the context down.

    run_node closes nodes after SIGINT/SIGTERM ended the context; the node's own logger would
    then also try /rosout and print "publisher's context is invalid".
    """
    if node.context.ok():
        logger: RcutilsLogger = node.get_logger()
        return logger
    return rclpy.logging.get_logger(f"{node.get_name()}.shutdown")


class DropCounter:
    """Counts rejected inputs by reason and warns at most once a second per reason."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self.counts: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        """Messages taken per topic, valid or not (drops are a part of them)."""
        self._reported = 0

    def took(self, topic: str) -> None:
        """Count one message taken on ``topic``."""
        self.received[topic] += 1

    @property
    def total(self) -> int:
        """All inputs dropped so far."""
        return sum(self.counts.values())

    def drop(self, topic: str, reason: str) -> None:
        """Record one dropped message on ``topic`` and why."""
        self.counts[topic] += 1
        self._node.get_logger().warning(
            f"dropped a message on {topic}: {reason} ({self.counts[topic]} dropped there so far)",
            throttle_duration_sec=1.0,
        )

    def status(self, values: dict[str, object] | None = None) -> DiagnosticStatus:
        """The node's "inputs" status for /diagnostics, shared by the nodes that report one.

        WARN when inputs were dropped since the previous one; ``values`` go before the counts.
        """
        new = self.total - self._reported
        self._reported = self.total
        return diagnostic(self._node, "inputs", "WARN" if new else "OK",
                          f"{new} inputs dropped since the last report" if new else "no bad input",
                          {**(values or {}), "dropped": dict(self.counts)})


DIAGNOSTICS_PERIOD_S = 1.0
"""Steady seconds between /diagnostics reports (diagnostic_updater's usual rate)."""
LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN, "ERROR": DiagnosticStatus.ERROR}


def diagnostic(node: Node, what: str, level: str, message: str, values: dict[str, object]) -> DiagnosticStatus:
    """One status of ``node`` for /diagnostics; ``level`` is OK, WARN or ERROR.

    Named after the node, with its namespace when it has one (``arm1/ftc_controller: ...``),
    since /diagnostics is shared by every arm on the domain.
    """
    return DiagnosticStatus(
        level=LEVELS[level], name=f"{status_prefix(node)}: {what}", message=message, hardware_id="ftc_arm",
        values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
    )


def status_prefix(node: Node) -> str:
    """The node's name as its statuses give it: ``ftc_controller``, or ``arm1/ftc_controller``."""
    return node.get_fully_qualified_name().lstrip("/")


def diagnostics_publisher(node: Node, report: Callable[[], list[DiagnosticStatus]]) -> None:
    """Publish ``report()`` on /diagnostics every DIAGNOSTICS_PERIOD_S of steady time."""
    pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)

    def tick() -> None:
        if node.context.ok():
            msg = DiagnosticArray(status=report())
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)

    node.create_timer(DIAGNOSTICS_PERIOD_S, tick, clock=steady_clock())


def finite_pair(data: Sequence[float]) -> tuple[float, float] | str:
    """Two finite numbers, or the reason they are not."""
    if len(data) != 2:
        return f"expected 2 values, got {len(data)}"
    a, b = float(data[0]), float(data[1])
    if not (math.isfinite(a) and math.isfinite(b)):
        return f"non-finite value in {[a, b]}"
    return a, b


EXECUTOR_ENV = "FTC_ARM_EXECUTOR"
"""Environment variable naming the executor: ``events`` (default) or ``single`` (for benchmarks)."""


def effectiveness_pair(data: Sequence[float]) -> tuple[float, float] | str:
    """Two actuator effectiveness values, each in (0, 1], or the reason they are not."""
    a = finite_pair(data)
    if isinstance(a, str):
        return a
    if not all(0.0 < v <= 1.0 for v in a):
        return f"alpha {list(a)} outside (0, 1]"
    return a


def schedule_event(data: Sequence[float]) -> tuple[float, tuple[float, float]] | str:
    """A /fault_injector/schedule event ``[t_f, alpha1, alpha2]`` (t_f < 0: none), or why not."""
    if len(data) != 3:
        return f"expected [t, alpha1, alpha2], got {len(data)} values"
    t_f = float(data[0])
    if not math.isfinite(t_f):
        return f"non-finite event time in {list(data)}"
    alpha = effectiveness_pair(data[1:])
    return alpha if isinstance(alpha, str) else (t_f, alpha)


def make_executor(context: rclpy.Context | None = None) -> Executor:
    """The executor every node runs on (README, "Executor choice" for the measurements)."""
    name = os.environ.get(EXECUTOR_ENV, "events")
    if name == "single":
        return SingleThreadedExecutor(context=context)
    if name != "events":
        raise ConfigError(f"{EXECUTOR_ENV}={name!r}: expected one of {', '.join(EXECUTOR_NAMES)}")
    return EventsExecutor(context=context)


def spin_until_shutdown(executor: Executor) -> None:
    """Spin until the context shuts down (SIGINT/SIGTERM through rclpy's handlers).

    EventsExecutor.spin() busy-waits and misses signals in these wheels; waiting on a future
    that never completes, in bounded slices, lets rclpy's signal handler end the loop.
    """
    never: Future = Future()
    while rclpy.ok():
        try:
            executor.spin_until_future_complete(never, timeout_sec=0.5)
        except Exception:
            if rclpy.ok():
                raise
            return  # a callback that ran into the shutdown (its publisher's context is gone): done


def open_checkpoint(node: Node, values: dict[str, ParamValue], kind: str, fingerprint: str,
                    restore: Callable[[checkpoint.Snapshot], str]) -> checkpoint.CheckpointWriter | None:
    """The node's checkpoint writer (None without a ``checkpoint`` file), the one way in for all three.

    An open checkpoint (a crashed run) is resumed first when ``resume`` is set: ``restore``
    takes the snapshot into the node and says where it resumed, for the log; a field it finds
    missing or malformed becomes a :class:`CheckpointError` naming the file.
    """
    path = str(values["checkpoint"])
    if not path:
        return None
    snap = checkpoint.resumable(path, kind, fingerprint) if values["resume"] else None
    if snap is not None:
        try:
            where = restore(snap)
        except (KeyError, IndexError, TypeError, ValueError) as exc:  # CheckpointError is a ValueError
            if isinstance(exc, CheckpointError) and path in str(exc):
                raise
            article = "an" if kind[0] in "aeiou" else "a"
            raise CheckpointError(
                f"{path}: not {article} {kind} state ({exc!r}); start afresh with resume:=0") from exc
        node.get_logger().warning(f"resuming the crashed run from {path}{where}; set resume:=0 to start afresh")
    return checkpoint.CheckpointWriter(path, kind, fingerprint)


PARENT_PID_ENV = "FTC_ARM_PARENT_PID"
"""Set by ``ftc_arm run`` for its node processes: the pid whose death must stop them."""


def die_with_parent() -> None:
    """Ask the kernel for SIGTERM when the process that started this node dies (even by SIGKILL).

    Only under ``ftc_arm run`` (it names itself in :data:`PARENT_PID_ENV`); a node started by
    ``ros2 run`` or ``ros2 launch`` lives on its own as ROS nodes do. rclpy turns the SIGTERM
    into a clean shutdown, so the node still closes its bag or checkpoint.
    """
    expected = os.environ.get(PARENT_PID_ENV)
    if not expected or not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    pr_set_pdeathsig = 1
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(pr_set_pdeathsig, int(signal.SIGTERM), 0, 0, 0) != 0:
        return
    if str(os.getppid()) != expected:  # the parent died before the request: nobody will signal
        os.kill(os.getpid(), signal.SIGTERM)


def interruptible() -> None:
    """Make SIGINT stop the node even when it was started with SIGINT ignored.

    A shell starts ``cmd &`` from a script with SIGINT ignored, and Python then installs no
    handler: ``kill -INT`` would do nothing. rclpy chains to the handler found here.
    """
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Spin one node until Ctrl-C, SIGTERM or an external shutdown; exit cleanly."""
    die_with_parent()
    interruptible()
    argv = sys.argv if args is None else args
    try:  # the files before rclpy, which answers a bad one with a traceback
        files = param_files.read_files(argv)
        rclpy.init(args=args)
    except ParamFileError as exc:
        print(f"error: {param_files.program(argv)}: --params-file {exc.path}: {exc.detail}", file=sys.stderr)
        return 2
    except param_files.RCLError as exc:  # rcl refused the arguments (e.g. a trailing --params-file)
        print(f"error: {param_files.program(argv)}: {param_files.rcl_reason(exc)}", file=sys.stderr)
        return 2
    node: Node | None = None
    code = 0
    try:
        node = factory()
        param_files.check_node(node, files)
        executor = make_executor()
        executor.add_node(node)
        spin_until_shutdown(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParamFileError as exc:
        print(f"error: {param_files.program(argv)}: --params-file {exc.path}: {exc.detail}", file=sys.stderr)
        return 2
    except (ConfigError, CheckpointError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except param_files.RCLError as exc:
        if node is not None:
            raise  # a failure while running, not at start-up
        print(f"error: {param_files.program(argv)}: {param_files.rcl_reason(exc)}", file=sys.stderr)
        return 2
    except RecordingError as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        code = RECORDING_FAILED_EXIT
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    if node is not None and getattr(node, "failure", None):  # e.g. a bag that could not be finished
        code = code or RECORDING_FAILED_EXIT
    return code


def to_stamp(t: float) -> Time:
    """Sim time in seconds as a ROS stamp, rounded to the nanosecond."""
    ns = round(t * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def from_stamp(stamp: Time) -> float:
    """A ROS stamp as seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def steady_clock() -> Clock:
    """A clock that runs without /clock: timers that pace or start the graph need it."""
    return Clock(clock_type=ClockType.STEADY_TIME)
