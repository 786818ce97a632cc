"""``ftc_arm run``: the node graph on the scenario, recorded to a bag, then its metrics and figures."""

from __future__ import annotations

import argparse
import datetime
import json
import os
import sys
from pathlib import Path
from typing import Any

from .. import topics
from ..core import (
    FtcArmError,
    default_config_path,
    early_stop_hint,
    load_scenario,
)
from ..core.simulation import make_controller
from ..domain import MAX_DOMAIN_ID, domain_for
from .common import add_config, print_tables


def add_parser(sub: Any) -> None:
    """The verb's arguments, on ``ftc_arm``'s subparsers."""
    p = sub.add_parser("run", help="run the node graph on the scenario, record a bag, print Tables 2 and 3")
    add_config(p)
    p.add_argument("--controller", default=None, metavar="LAW",
                   help="control law, by name (ftc_arm laws lists those installed; default: the config's "
                        "ftc_controller.controller)")
    p.add_argument("--out", type=Path, required=True, help="folder for bag/, logs/ and metrics.json")
    p.add_argument("--composed", action="store_true", help="all nodes in this process on one executor")
    p.add_argument("--domain-id", default=None, metavar="N",
                   help=f"ROS_DOMAIN_ID for the nodes, 0-{MAX_DOMAIN_ID} (default: the environment's)")
    p.add_argument("--network", action="store_true", help="discover beyond localhost (default: localhost only)")
    p.add_argument("--namespace", default="/", metavar="NS",
                   help="the arm's namespace, e.g. /arm1: every topic and service moves under it and "
                        "the arm keeps its own sim clock (NS/clock), so several arms share one domain")
    p.add_argument("--pin", type=int, metavar="CPU", default=None,
                   help="separate processes: run arm_plant and ftc_controller (which take turns in "
                        "lockstep) on this CPU and the other nodes on the others; faster here "
                        "(docs/benchmarks.md)")
    p.add_argument("--respawn", type=int, metavar="N", default=0,
                   help="separate processes: restart arm_plant, ftc_controller, fault_injector or "
                        "trajectory_generator when it dies, up to N times each; it resumes the run from "
                        "its checkpoint in DIR/checkpoints, which the nodes then write (a cost: see "
                        "docs/reliability.md); default 0: a death ends the run")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """Bring the graph up, follow it to the end, then analyse its bag; run.json says how it ended."""
    from ..analysis.analyse import RUN_INFO, analyse_bag
    from ..analysis.plots import write_figures
    from ..graph import (
        DomainTakenError,
        Progress,
        RunInterrupted,
        isolated_env,
        run_composed,
        run_processes,
        stop_on_signals,
    )

    domain_id = domain_for(args.domain_id, os.environ)  # before anything: rcl and the probes fail on a bad one
    if args.pin is not None and args.composed:
        raise FtcArmError("--pin: only for separate processes (a composed run is one process)")
    if args.respawn < 0:
        raise FtcArmError(f"--respawn: {args.respawn} is negative; give how many restarts per node to allow (>= 0)")
    if args.respawn and args.composed:
        raise FtcArmError("--respawn: only for separate processes (a composed run is one process)")
    try:
        namespace = topics.normalize_namespace(args.namespace)
    except topics.NamespaceError as exc:
        raise FtcArmError(f"--namespace: {exc}") from None
    config = (args.config or default_config_path()).resolve()
    scenario = load_scenario(config)
    robot = scenario.plant.robot or scenario.controller.robot or scenario.detector.robot
    if robot is not None:  # the nodes would refuse it one by one (core.config: they run the analytic arm only)
        raise FtcArmError(f"--config: {config.name} has a URDF arm ({robot.name}, {robot.n} joints, "
                          "robot_description); the ROS graph runs the paper's analytic 2-joint arm only: "
                          "run it with ftc_arm sim")
    args.controller = args.controller or scenario.controller.controller
    make_controller(scenario.controller, args.controller)  # installed, not broken, builds: before any node starts
    out: Path = args.out
    bag = out / "bag"
    if bag.exists():
        raise FtcArmError(f"--out: {bag} already exists; choose a new folder (bags are never overwritten)")
    out.mkdir(parents=True, exist_ok=True)
    progress = Progress(duration=scenario.duration)
    where = "network-wide discovery" if args.network else "discovery limited to localhost"
    mode = "one composed process" if args.composed else "separate processes"
    if args.pin is not None:
        mode += f", arm_plant and ftc_controller on CPU {args.pin}"
    if args.respawn:
        mode += f", a node that dies restarted (up to {args.respawn} times) from its checkpoint"
    if namespace != "/":
        mode += f", in namespace {namespace}"
    print(f"running {args.controller} on {config.name}: {mode}, {where}, recording to {bag}", file=sys.stderr)
    env = isolated_env(domain_id, args.network)
    info: dict[str, object] = {
        "controller": args.controller, "config": str(config),
        "layout": "composed" if args.composed else "separate", "domain_id": domain_id,
        "namespace": namespace, "status": "running", "started": _now(),
    }
    _write_run_info(out, info)  # at the start: an aborted run still says what it was
    try:
        with stop_on_signals():
            if args.composed:
                stats = run_composed(config, [], progress, bag, env=env, controller=args.controller,
                                     namespace=namespace)
            else:
                stats = run_processes(config, [], progress, bag, out / "logs", env, pin_cpu=args.pin,
                                      checkpoint_dir=out / "checkpoints" if args.respawn else None,
                                      respawn=args.respawn, controller=args.controller, namespace=namespace)
    except RunInterrupted as exc:
        _write_run_info(out, info | _ended(progress, "interrupted", f"stopped by {exc.signal_name}"))
        sim = f"at sim t = {progress.sim_time:.3f} s of {scenario.duration:g} s" if progress.sim_time >= 0 else \
            "before the first step"
        print(f"\nftc_arm run: stopped by {exc.signal_name} {sim}; every node is stopped and the bag closed. "
              f"The partial run is in {out} (bag: {bag}; {RUN_INFO} says status \"interrupted\"); "
              f"ftc_arm metrics {bag} analyses what was recorded.", file=sys.stderr)
        return 128 + exc.signum
    except FtcArmError as exc:
        if not isinstance(exc, DomainTakenError):
            hint = early_stop_hint(scenario, args.controller, progress.sim_time) if progress.alarm else None
            # run.json keeps the whole reason, with the likely cause of a stop in the first steps
            _write_run_info(out, info | _ended(progress, "failed", f"{exc}; {hint}" if hint else str(exc)))
            if _said_already(exc, progress):  # the reason once, then where the bag is
                exc.args = ("the run stopped on the failure above",)
            if hint is not None:  # the plant stopped it (a refused command) in its first steps
                exc.args = (f"{exc}; {hint}",)
            if bag.exists():
                exc.args = (f"{exc}\n(what was recorded is kept in {bag}; ftc_arm metrics {bag} analyses it)",)
        else:
            _write_run_info(out, info | _ended(progress, "refused", str(exc)))
        raise
    cpu = ", ".join(f"{n} {p:.0f} %" for n, p in sorted(stats.cpu_percent().items(), key=lambda kv: -kv[1]))
    print(f"real-time factor {progress.real_time_factor:.2f}; CPU while stepping: {cpu}", file=sys.stderr)
    if stats.respawns:
        print("respawned: " + ", ".join(f"{n} {c}x" for n, c in stats.respawns.items()), file=sys.stderr)
    _write_run_info(out, info | _ended(progress, "complete" if progress.finished else "incomplete", "")
                    | {"respawns": stats.respawns})
    result = analyse_bag(bag, args.controller, scenario.fault.fault_time, namespace=namespace, scenario=scenario)
    (out / "metrics.json").write_text(json.dumps(result.report, indent=2) + "\n")
    figures = write_figures([result.run], out)
    print_tables([result.report])
    print(f"\nbag: {bag}\nmetrics: {out / 'metrics.json'}\nfigures: "
          + ", ".join(str(f) for f in figures), file=sys.stderr)
    return 0


def _said_already(exc: FtcArmError, progress: Any) -> bool:
    """Whether the console already holds the reason ``exc`` gives.

    Progress prints a failed recording and a node's alarm as they arrive (composed, the
    recorder's own log line says it instead).
    """
    return str(exc) in (progress.recording_failed, progress.alarm)


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def _ended(progress: Any, status: str, reason: str) -> dict[str, object]:
    """The end of a run for run.json: how it ended, and how far sim time got."""
    out: dict[str, object] = {"status": status, "ended": _now(),
                              "sim_time_s": round(max(progress.sim_time, 0.0), 9)}
    if reason:
        out["reason"] = reason
    return out


def _write_run_info(out: Path, info: dict[str, object]) -> None:
    """Write run.json whole or not at all (a full disk must not leave half a file)."""
    from ..analysis.analyse import RUN_INFO

    tmp = out / (RUN_INFO + ".tmp")
    try:
        tmp.write_text(json.dumps(info, indent=2) + "\n")
        tmp.replace(out / RUN_INFO)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        print(f"ftc_arm run: cannot write {out / RUN_INFO}: {exc.strerror or exc}", file=sys.stderr)
