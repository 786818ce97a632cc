"""How a node process lives and ends: executor, spin, main(), parent death, signals."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable

import rclpy
import rclpy.logging
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from rclpy.task import Future

from ..core.errors import CheckpointError, ConfigError, ParamFileError
from ..core.params import EXECUTOR_NAMES
from ..domain import domain_of
from ..errors import DomainIdError
from . import param_files
from .errors import RECORDING_FAILED_EXIT

EXECUTOR_ENV = "FTC_ARM_EXECUTOR"
"""Environment variable naming the executor: ``events`` (default) or ``single`` (for benchmarks)."""


def make_executor(context: rclpy.Context | None = None) -> Executor:
    """The executor every node runs on (docs/benchmarks.md, "Node graph", for the measurements)."""
    name = os.environ.get(EXECUTOR_ENV, "events")
    if name == "single":
        return SingleThreadedExecutor(context=context)
    if name != "events":
        raise ConfigError(f"{EXECUTOR_ENV}={name!r}: expected one of {', '.join(EXECUTOR_NAMES)}")
    return EventsExecutor(context=context)


TEARDOWN_S = 10.0
"""s a node's process may spend in the middleware's teardown (destroying the node, shutting rclpy
down) after the node has closed: beyond it the process exits anyway, with the code it would have
had. Fast DDS has been seen to hang there for over 15 s on a quiet host, after a complete run whose
node had closed its checkpoint and logged its summary; a Ctrl-C must still end the process."""
SHUTDOWN_SETTLE_S = 2.0
"""How long a failure may precede the context's shutdown and still be the shutdown's doing.

rclpy's signal handler only wakes a thread that then shuts the contexts down, so for a moment
after SIGINT/SIGTERM a call can fail on a half-torn context ("context is invalid", "Unable to
convert call argument") while ``rclpy.ok()`` still says True."""


def ended_by_shutdown(context: rclpy.Context | None = None, settle_s: float = SHUTDOWN_SETTLE_S) -> bool:
    """Whether the context is (or within ``settle_s`` becomes) shut down: a failure now is the run's end.

    A failure with the context still up after ``settle_s`` is a real one. Only the failures that
    a shutdown can cause pay the wait; the package's own validation errors ask with 0.
    """
    ctx = context or rclpy.get_default_context()
    deadline = time.monotonic() + settle_s
    while ctx.ok():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.02)
    return True


def spin_until_shutdown(executor: Executor, ended: Future | None = None) -> None:
    """Spin until the context shuts down (SIGINT/SIGTERM through rclpy's handlers).

    EventsExecutor.spin() busy-waits and misses signals in these wheels; waiting on a future
    that never completes, in bounded slices, lets rclpy's signal handler end the loop; so does
    ``ended`` once done (the node's own end). A callback failing goes to run_node, which tells a
    failure the shutdown caused from a real one.
    """
    until: Future = ended if ended is not None else Future()  # a node's own end (a failed recording), or never
    while rclpy.ok() and not until.done():
        executor.spin_until_future_complete(until, timeout_sec=0.5)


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
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Spin one node until Ctrl-C, SIGTERM or an external shutdown; exit cleanly."""
    die_with_parent()
    interruptible()
    argv = sys.argv if args is None else args
    try:  # the files and the domain before rclpy, which answers a bad one with a traceback
        domain_of(os.environ)
        files = param_files.read_files(argv)
        rclpy.init(args=args)
    except DomainIdError as exc:
        print(f"error: {param_files.program(argv)}: {exc}", file=sys.stderr)
        return 2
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
        spin_until_shutdown(executor, getattr(node, "ended", None))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParamFileError as exc:
        if not ended_by_shutdown(settle_s=0.0):
            print(f"error: {param_files.program(argv)}: --params-file {exc.path}: {exc.detail}", file=sys.stderr)
            code = 2  # the teardown's exit code too, should the middleware hang there
            return code
    except (ConfigError, CheckpointError) as exc:
        if not ended_by_shutdown(settle_s=0.0):
            print(f"error: {exc}", file=sys.stderr)
            code = 2  # the teardown's exit code too, should the middleware hang there
            return code
    except param_files.RCLError as exc:  # e.g. a publisher created as the signal tore the context down
        if not ended_by_shutdown():
            if node is not None:
                raise  # a failure while running, not at start-up
            print(f"error: {param_files.program(argv)}: {param_files.rcl_reason(exc)}", file=sys.stderr)
            code = 2  # the teardown's exit code too, should the middleware hang there
            return code
    except Exception:  # anything else a shutdown mid-start can break (a half-built node, a torn context)
        if not ended_by_shutdown():
            raise
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if callable(close):
                close()
        failed = node is not None and bool(getattr(node, "failure", None))  # a failed recording, a bag not finished
        exit_code = (code or RECORDING_FAILED_EXIT) if failed else code
        teardown(node, lambda: _report_failure(argv, failed), exit_code)
    _report_failure(argv, failed)
    return exit_code


def _report_failure(argv: list[str], failed: bool) -> None:
    """The one line a failed recording ends with (the node logged the reason as it happened: once is enough)."""
    if failed:
        print(f"error: {param_files.program(argv)}: the recording failed (the reason is logged above); "
              f"exit {RECORDING_FAILED_EXIT}", file=sys.stderr, flush=True)


def teardown(node: Node | None, last_words: Callable[[], None], code: int, limit_s: float = TEARDOWN_S) -> None:
    """Destroy the node and shut rclpy down; if the middleware hangs there beyond ``limit_s``, exit with ``code``.

    The node has closed by now (checkpoint, summary, bag): only the middleware's teardown is left, so
    ending the process there loses nothing. ``last_words`` runs before such an exit.

    A hang inside the middleware's C code that holds the GIL stops the watchdog thread too. For
    that case the kernel ends the process: an interval timer raises SIGALRM, left at its default
    action, at :func:`hard_stop_s` of ``limit_s`` (status -14, 142 in a shell; no last words).
    """
    done = threading.Event()
    armed = _arm_hard_stop(hard_stop_s(limit_s))

    def watchdog() -> None:
        if done.wait(limit_s):
            return
        print(f"warning: the ROS middleware did not finish its teardown within {limit_s:g} s after the node "
              "closed; exiting anyway", file=sys.stderr, flush=True)
        last_words()
        sys.stdout.flush()
        os._exit(code)

    threading.Thread(target=watchdog, name="teardown-watchdog", daemon=True).start()
    try:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    finally:
        done.set()
        if armed:
            signal.setitimer(signal.ITIMER_REAL, 0.0)


def hard_stop_s(limit_s: float) -> float:
    """When the kernel ends a teardown the watchdog thread could not: well after the watchdog's own limit."""
    return 2.0 * limit_s + 5.0


def _arm_hard_stop(after_s: float) -> bool:
    """SIGALRM at its default action (the kernel ends the process) after ``after_s``; False where that cannot be set."""
    try:
        signal.signal(signal.SIGALRM, signal.SIG_DFL)  # only the main thread may
    except ValueError:
        return False
    signal.setitimer(signal.ITIMER_REAL, after_s)
    return True


def closing_logger(node: Node) -> RcutilsLogger:
    """The node's logger, or a console-only one once a signal has shut the context down.

    run_node closes nodes after SIGINT/SIGTERM ended the context; the node's own logger would
    then also try /rosout and print "publisher's context is invalid".
    """
    if node.context.ok():
        logger: RcutilsLogger = node.get_logger()
        return logger
    return rclpy.logging.get_logger(f"{node.get_name()}.shutdown")
