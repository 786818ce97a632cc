"""The separate-process layout: each node its own process, as ``ros2 run`` starts it; supervision and respawn."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import rclpy

from ..bringup import CHECKPOINTED, CLOCK_REMAP, RESPAWNABLE, split_overrides
from ..nodes.lifecycle import PARENT_PID_ENV, make_executor
from .discovery import others_on_domain, refuse_shared_domain
from .errors import GraphError
from .progress import CpuWindow, Progress, RunStats, drain, own_cpu_s, process_cpu_s, why_stalled
from .ros_env import apply_ros_env, ros_args, run_nodes


@dataclass
class Proc:
    """One started node process (``argv`` to start it again)."""

    name: str
    popen: subprocess.Popen[str]
    log: Path
    argv: list[str]
    respawns: int = 0


def executable(name: str) -> str:
    """A console script of this install (beside the running interpreter), else from PATH."""
    beside = Path(sys.executable).with_name(name)
    return str(beside) if beside.exists() else name


def run_processes(
    config: Path,
    overrides: Sequence[str],
    progress: Progress,
    record_to: Path | None,
    log_dir: Path,
    env: dict[str, str],
    storage: str = "mcap",
    timeout_s: float = 600.0,
    pin_cpu: int | None = None,
    checkpoint_dir: Path | None = None,
    respawn: int = 0,
    controller: str | None = None,
    namespace: str = "/",
) -> RunStats:
    """Each node as its own process through its console script, as ``ros2 run`` would.

    The nodes start in :data:`~ftc_arm_ros.bringup.NODE_EXECUTABLES` order without waiting on
    each other: the start gates hold the first step until every reader named is there.
    ``pin_cpu``: put the lockstep pair on that CPU and the other nodes on the rest (see :func:`pin`).
    ``checkpoint_dir``: the plant, controller and injector keep a checkpoint there (any left
    from an earlier run is removed first: this is a fresh run). ``respawn``: restart a node of
    :data:`RESPAWNABLE` that dies, up to that many times each, as launch's ``respawn`` does;
    with checkpoints it resumes the run where it stopped. Any other death ends the run with a
    :class:`GraphError` giving the exit status and the last log lines.
    """
    log_dir.mkdir(parents=True, exist_ok=True)
    procs: list[Proc] = []
    env = {**env, PARENT_PID_ENV: str(os.getpid())}  # the nodes stop themselves if this process dies
    look = others_on_domain(env)
    context = rclpy.Context()
    restore = apply_ros_env(env)
    rclpy.init(args=["--ros-args", "-r", f"{CLOCK_REMAP[0]}:={CLOCK_REMAP[1]}"], context=context)
    watcher = progress.watcher(context, namespace)
    executor = make_executor(context)
    executor.add_node(watcher)
    extra_by_node = split_overrides(list(overrides))
    starts = run_nodes(progress, controller, record_to, storage)
    try:
        if look.needed:
            refuse_shared_domain(watcher, env, [s.executable for s in starts], namespace, look)
        for start in starts:
            name = start.executable
            extra = start.ros_overrides(extra_by_node)
            if checkpoint_dir is not None and name in CHECKPOINTED:
                checkpoint_dir.mkdir(parents=True, exist_ok=True)
                ckpt = checkpoint_dir / f"{name}.ckpt"
                ckpt.unlink(missing_ok=True)
                extra += [f"checkpoint:={ckpt}"]
            log = log_dir / f"{name}.log"
            argv = [executable(name), *ros_args(config, extra, namespace)]
            procs.append(Proc(name, _spawn(argv, log, env, "w"), log, argv))
            if pin_cpu is not None:
                pin(procs[-1].popen.pid, name, pin_cpu)
        cpu = CpuWindow(lambda: {"ftc_arm": own_cpu_s()} | {p.name: process_cpu_s(p.popen.pid) for p in procs})
        deadline = time.monotonic() + timeout_s
        last = 0.0
        while not progress.done:
            executor.spin_once(timeout_sec=0.05)
            cpu.update(progress)
            _supervise(procs, respawn, progress, env, pin_cpu, checkpoint_dir is not None)
            if progress.failure is not None:
                raise GraphError(progress.failure)
            now = time.monotonic()
            stall = progress.stalled(now)
            if stall is not None:
                raise GraphError(f"{stall}; {why_stalled(progress, watcher, [s.executable for s in starts], now)}")
            if time.monotonic() - last > 0.25:
                progress.report()
                last = time.monotonic()
            if time.monotonic() > deadline:
                raise GraphError(f"run did not finish within {timeout_s:g} s (sim t = {progress.sim_time:g})")
        cpu.update(progress)
        drain(executor, progress, record_to is not None and progress.finished)
        progress.report(final=True)
    finally:
        codes = stop_processes(procs)
        watcher.destroy_node()
        rclpy.try_shutdown(context=context)
        restore()
    failed = {n: c for n, c in codes.items() if c != 0}
    if failed:
        raise GraphError("node(s) exited with an error: " + ", ".join(
            f"{n} (exit {c}; log {log_dir / (n + '.log')})" for n, c in failed.items()))
    return RunStats(codes=codes, cpu_s=cpu.stats, window_s=cpu.window_s,
                    respawns={p.name: p.respawns for p in procs if p.respawns})


def _spawn(argv: list[str], log: Path, env: dict[str, str], mode: str) -> subprocess.Popen[str]:
    with log.open(mode) as handle:  # the child has its own copy of the descriptor
        return subprocess.Popen(argv, env=env, stdout=handle, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True)


def _supervise(procs: list[Proc], respawn: int, progress: Progress, env: dict[str, str], pin_cpu: int | None,
               resumes: bool) -> None:
    """Restart a dead node that may be restarted; for any other, raise with its status and log."""
    for p in procs:
        code = p.popen.poll()
        if code is None:
            continue
        if p.name not in RESPAWNABLE or p.respawns >= respawn:
            hint = ""
            if p.name in RESPAWNABLE and respawn == 0:
                hint = "\n(--respawn N restarts a node that dies; it resumes the run from its checkpoint)"
            raise _died(p, code, hint)
        p.respawns += 1
        progress.hold(RESPAWN_GRACE_S)
        how = "on its checkpoint" if resumes and p.name in CHECKPOINTED else "afresh"
        when = f"at sim t = {progress.sim_time:.3f} s" if progress.sim_time >= 0.0 else "before the first step"
        note = f"{p.name} exited with status {code} {when}; respawned ({p.respawns} of {respawn}), {how}"
        print(f"ftc_arm run: {note}", file=sys.stderr, flush=True)
        with p.log.open("a") as log:
            log.write(f"--- {note} ---\n")
        p.popen = _spawn(p.argv, p.log, env, "a")
        if pin_cpu is not None:
            pin(p.popen.pid, p.name, pin_cpu)


RESPAWN_GRACE_S = 90.0
"""How long sim time may stand still while a respawned node starts (imports, discovery, its checkpoint)."""
LOCKSTEP_PAIR = frozenset({"arm_plant", "ftc_controller"})


def pin(pid: int, name: str, cpu: int) -> None:
    """CPU affinity of a just-started node: the lockstep pair on ``cpu``, the others elsewhere.

    In lockstep the plant and the controller take turns, so one CPU serves both, and a wake-up
    on the same CPU is cheaper than one across CPUs (docs/benchmarks.md). Set right after the
    process starts, before it creates its DDS threads, which inherit it.
    """
    allowed = os.sched_getaffinity(0)
    if cpu not in allowed:
        raise GraphError(f"--pin: CPU {cpu} is not available here; choose one of {sorted(allowed)}")
    others = allowed - {cpu} or {cpu}
    os.sched_setaffinity(pid, {cpu} if name in LOCKSTEP_PAIR else others)


def _died(p: Proc, code: int, hint: str = "") -> GraphError:
    tail = p.log.read_text(errors="replace").strip().splitlines()[-8:]
    return GraphError(f"{p.name} exited early with status {code}; last log lines:\n  " + "\n  ".join(tail) + hint)


def _check_alive(procs: list[Proc]) -> None:
    for p in procs:
        code = p.popen.poll()
        if code is not None:
            raise _died(p, code)


STOP_GRACE_S = 20.0
"""How long a node may take to exit after SIGINT before it is killed: a bound for a hang, not a
speed. A plant once took over 5 s to tear its DDS participant down on a loaded host (the
previous bound) after a complete run, and was reported as failed."""


def stop_processes(procs: list[Proc], grace_s: float = STOP_GRACE_S) -> dict[str, int]:
    """SIGINT every process, wait (all of them within ``grace_s`` together), then SIGKILL what is left.

    SIGCONT first: a node stopped by SIGSTOP (a hung run's suspect) could not act on SIGINT.
    """
    for p in procs:
        if p.popen.poll() is None:
            p.popen.send_signal(signal.SIGCONT)
            p.popen.send_signal(signal.SIGINT)
    codes: dict[str, int] = {}
    deadline = time.monotonic() + grace_s
    for p in procs:
        try:
            codes[p.name] = p.popen.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            p.popen.kill()
            codes[p.name] = p.popen.wait()
    return codes
