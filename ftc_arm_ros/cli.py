"""The ``ftc_arm`` command: run the paper scenario and the benchmarks without ros2cli."""

from __future__ import annotations

import argparse
import datetime
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import bench, topics
from .analysis import detection_table, table2, table3
from .core import (
    CONTROLLER_NAMES,
    ESTIMATING_CONTROLLERS,
    EXECUTOR_NAMES,
    PROFILES,
    FtcArmError,
    SimulationError,
    default_config_path,
    describe,
    detection_report,
    early_stop_hint,
    load_scenario,
    result_report,
    simulate,
)
from .domain import MAX_DOMAIN_ID, domain_for


def _add_config(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config", type=Path, default=None,
        help="ROS parameter file of the scenario (default: the package's config/paper.yaml)",
    )


def _cmd_sim(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.config or default_config_path())
    reports = []
    failed = 0
    # a law that diverges is reported; the others still run
    for name in args.controller or [scenario.controller.controller]:
        try:
            result = simulate(scenario, name)
            reports.append({**result_report(result, scenario.fault.fault_time), **detection_report(result, scenario)})
        except SimulationError as exc:
            failed += 1
            hint = early_stop_hint(scenario, name, exc.at) if exc.unsafe and exc.at is not None else None
            print(f"ftc_arm sim: error: {exc}" + (f"; {hint}" if hint else ""), file=sys.stderr)
    if not reports:
        return 1
    if args.json:
        out: object = reports[0] if len(reports) == 1 else reports
        print(json.dumps(out, indent=2))
        return 1 if failed else 0
    print(f"scenario: {scenario.source}  ({scenario.duration:g} s, dt = {scenario.plant.dt:g} s, "
          f"{describe(scenario.fault)})")
    print()
    _print_tables(reports)
    return 1 if failed else 0


def _cmd_run(args: argparse.Namespace) -> int:
    from .analysis.analyse import RUN_INFO, analyse_bag
    from .analysis.plots import write_figures
    from .graph import (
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
    args.controller = args.controller or scenario.controller.controller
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
            _write_run_info(out, info | _ended(progress, "failed", str(exc)))
            if _said_already(exc, progress, args.composed):  # the reason once, then where the bag is
                exc.args = ("the run stopped on the failure above",)
            hint = early_stop_hint(scenario, args.controller, progress.sim_time) if progress.alarm else None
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
    _print_tables([result.report])
    print(f"\nbag: {bag}\nmetrics: {out / 'metrics.json'}\nfigures: "
          + ", ".join(str(f) for f in figures), file=sys.stderr)
    return 0


def _said_already(exc: FtcArmError, progress: Any, composed: bool) -> bool:
    """Whether the console already holds the reason ``exc`` gives, printed when it happened.

    Progress prints a failed recording and a node's alarm as they arrive; composed, the
    recorder in this process logs its own failure here before raising it.
    """
    from .nodes.errors import RecordingError

    if progress.out is not None and str(exc) in (progress.recording_failed, progress.alarm):
        return True
    return composed and isinstance(exc, RecordingError)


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
    from .analysis.analyse import RUN_INFO

    tmp = out / (RUN_INFO + ".tmp")
    try:
        tmp.write_text(json.dumps(info, indent=2) + "\n")
        tmp.replace(out / RUN_INFO)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        print(f"ftc_arm run: cannot write {out / RUN_INFO}: {exc.strerror or exc}", file=sys.stderr)


def _print_tables(reports: Sequence[dict[str, object]]) -> None:
    print(table3(reports))
    for rep in reports:
        if rep["controller"] in ESTIMATING_CONTROLLERS:
            print()
            print(table2(rep))
    detections = detection_table(reports)
    if detections is not None:
        print()
        print(detections)


def _cmd_metrics(args: argparse.Namespace) -> int:
    """Analyse each bag against its scenario: --config, else the config its run.json names, else paper.yaml.

    An incomplete bag (cut short, gaps) still exits 0, marked under each table and on stderr;
    a recovery is reported as soon as it is done, so also when the analysis then fails.
    """
    from .analysis.analyse import analyse_bag, recovery_line, scenario_of_run
    from .analysis.tables import coverage_text

    controllers = args.controller or [None] * len(args.bags)
    if len(controllers) != len(args.bags):
        raise FtcArmError(f"--controller: {len(controllers)} names for {len(args.bags)} bags; give one per bag")
    given = load_scenario(args.config) if args.config is not None else None
    default = given or load_scenario(default_config_path())
    results = []
    for bag, name in zip(args.bags, controllers, strict=True):
        recorded, problem = (None, None) if given else scenario_of_run(Path(bag))
        if problem is not None:
            print(f"ftc_arm metrics: warning: {problem}; judged against {default.source} instead", file=sys.stderr)
        scenario = given or recorded or default
        result = analyse_bag(bag, name, scenario.fault.fault_time, namespace=args.namespace, scenario=scenario,
                             on_recovery=lambda rec: print(recovery_line(rec), file=sys.stderr))
        for warning in result.warnings:
            print(f"ftc_arm metrics: warning: {warning}", file=sys.stderr)
        partial = coverage_text(result.report)
        if partial is not None:
            print(f"ftc_arm metrics: warning: {bag}: INCOMPLETE run, {partial}; its metrics cover that part only",
                  file=sys.stderr)
        results.append(result)
    reports = [r.report for r in results]
    if args.plots is not None:
        from .analysis.plots import write_figures

        figures = write_figures([r.run for r in results], args.plots)
        (args.plots / "metrics.json").write_text(json.dumps(reports, indent=2) + "\n")
        print("figures: " + ", ".join(str(f) for f in figures) + f"\nmetrics: {args.plots / 'metrics.json'}",
              file=sys.stderr)
    if args.json:
        print(json.dumps(reports[0] if len(reports) == 1 else reports, indent=2))
    else:
        _print_tables(reports)
    return 0


def _cmd_fault(args: argparse.Namespace) -> int:
    from .faultcli import fault_command

    # fault_command checks the profile options (the schema's rules, inject only), --timeout
    # and the namespace before any ROS node exists: a refusal is a FaultCallError (an
    # FtcArmError) with the reason, which main prints on one line with exit code 2.
    settings = {"profile": args.profile, "alpha_fault": args.alpha, "ramp_duration": args.ramp_duration,
                "period": args.period, "duty": args.duty, "events": args.events, "bias": args.bias,
                "stuck_joints": args.stuck_joints}
    print(fault_command(args.action, settings, args.timeout, namespace=args.namespace))
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    config = (args.config or default_config_path()).resolve()
    # every option first: a bad one must not cost the measurements before it, nor start a graph
    graph_runs = args.graph or args.realtime or (args.table3 and not args.offline_only)
    domain_id = domain_for(args.domain_id, os.environ) if graph_runs else None
    if args.batch and args.runs < 1:
        raise FtcArmError(f"--runs: {args.runs}; give at least 1")
    if args.realtime:
        bench.check_realtime(args.duration, args.rate)
    results: dict[str, object] = {}
    texts = []
    if args.batch:
        b = bench.batch(config, runs=args.runs, repeat=args.repeat or 3)
        results["batch"] = b
        texts.append(bench.format_batch(b))
    if args.offline or not (args.graph or args.table3 or args.realtime or args.batch):
        offline = bench.offline(load_scenario(config), repeat=args.repeat or 7)
        results["offline"] = offline
        texts.append(bench.format_offline(offline))
    if args.realtime:
        rt = bench.realtime(config, duration=args.duration, rate_hz=args.rate, load=not args.no_load,
                            domain_id=domain_id, pin=not args.no_pin)
        results["realtime"] = rt
        texts.append(bench.format_realtime(rt))
    if args.table3:
        t3 = bench.table3(config, args.plots, repeat=args.repeat or 5, graph=not args.offline_only,
                          domain_id=domain_id)
        results["table3"] = t3
        texts.append(bench.format_table3(t3))
    if args.graph:
        executors = args.executor or (EXECUTOR_NAMES if args.full else ("events",))
        layouts = bench.GRAPH_LAYOUTS if args.full else bench.QUICK_GRAPH_LAYOUTS
        graph = bench.graph(config, repeat=args.repeat or 3, executors=executors, layouts=layouts,
                            record=not args.no_record, domain_id=domain_id)
        results["graph"] = graph
        texts.append(bench.format_graph(graph))
    print(json.dumps(results, indent=2) if args.json else "\n\n".join(texts))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    """Run a campaign (docs/campaigns.md), or with --emit-config write the parameter file of one of its runs."""
    from .sweep import BackendError, SweepInterrupted, emit_config, load_campaign, run_sweep
    from .sweep.runner import check_backend

    if args.emit_config is not None:
        if args.campaign is not None or args.out is not None:
            raise BackendError("--emit-config DIR RUN_ID takes no campaign file and no --out")
        folder, run_id = args.emit_config
        text = emit_config(Path(folder), run_id)
        if args.output is None:
            sys.stdout.write(text)
        else:
            args.output.write_text(text, encoding="utf-8")
            print(f"ftc_arm sweep: wrote {args.output} (run {run_id})", file=sys.stderr)
        return 0
    if args.campaign is None or args.out is None:
        raise BackendError("give a campaign file and --out DIR (or --emit-config DIR RUN_ID)")
    if args.output is not None:
        raise BackendError("-o/--output is for --emit-config")
    if args.max_runs < 1:
        raise BackendError(f"--max-runs: {args.max_runs}; expected at least 1")
    check_backend(args.backend, args.workers, args.scheduler)
    campaign = load_campaign(args.campaign, max_runs=args.max_runs)
    if args.backend == "local":
        where = "in this process"
    elif args.scheduler is not None:
        where = f"on the dask cluster at {args.scheduler}"
    else:
        where = f"on a local dask cluster of {args.workers} worker processes" if args.workers else \
            "on a local dask cluster of one worker process per CPU"
    print(f"ftc_arm sweep: {campaign.runs:,} runs ({campaign.grid_points:,} grid points x {campaign.samples:,} "
          f"samples x {len(campaign.controllers)} controllers) {where}, into {args.out}", file=sys.stderr)
    from .signals import stop_on_signals

    try:
        # SIGTERM and SIGHUP end it as Ctrl-C does, with the line below
        with stop_on_signals(again="ftc_arm sweep: {signal} again: still stopping; the rows written are kept"):
            result = run_sweep(campaign, args.out, backend=args.backend, workers=args.workers,
                               scheduler=args.scheduler, progress=sys.stderr)
    except SweepInterrupted as exc:
        print(f"\nftc_arm sweep: interrupted: {exc.done:,} of {exc.total:,} runs are done and kept in "
              f"{exc.results}; run the same command again to resume", file=sys.stderr)
        return 128 + exc.signum
    counts = result.summary["controllers"]
    diverged = sum(c["diverged"] for c in counts.values())
    refused = sum(c["refused"] for c in counts.values())
    print(f"ftc_arm sweep: {result.done:,} runs ({result.ran:,} now; {diverged:,} diverged, {refused:,} refused) "
          f"in {result.out}: results.csv, summary.json, campaign.json"
          + (f", {len(result.figures)} figures" if result.figures else ""), file=sys.stderr)
    if args.json:
        print(json.dumps(result.summary, indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``ftc_arm`` (exposed for tests and docs)."""
    parser = argparse.ArgumentParser(
        prog="ftc_arm",
        description="Fault-tolerant control of a 2-DoF arm (Darajat et al. 2026): "
        "simulate the paper scenario and benchmark it.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p_sim = sub.add_parser("sim", help="run the scenario on the pure core (no ROS) and print Tables 2 and 3")
    _add_config(p_sim)
    p_sim.add_argument(
        "--controller", nargs="+", choices=CONTROLLER_NAMES, default=None,
        help="control law(s) to run (default: the config's ftc_controller.controller)",
    )
    p_sim.add_argument("--json", action="store_true", help="print the metrics as JSON (keys: docs/analysis.md)")
    p_sim.set_defaults(func=_cmd_sim)

    p_run = sub.add_parser("run", help="run the node graph on the scenario, record a bag, print Tables 2 and 3")
    _add_config(p_run)
    p_run.add_argument("--controller", choices=CONTROLLER_NAMES, default=None,
                       help="control law (default: the config's ftc_controller.controller)")
    p_run.add_argument("--out", type=Path, required=True, help="folder for bag/, logs/ and metrics.json")
    p_run.add_argument("--composed", action="store_true", help="all nodes in this process on one executor")
    p_run.add_argument("--domain-id", default=None, metavar="N",
                       help=f"ROS_DOMAIN_ID for the nodes, 0-{MAX_DOMAIN_ID} (default: the environment's)")
    p_run.add_argument("--network", action="store_true", help="discover beyond localhost (default: localhost only)")
    p_run.add_argument("--namespace", default="/", metavar="NS",
                       help="the arm's namespace, e.g. /arm1: every topic and service moves under it and "
                            "the arm keeps its own sim clock (NS/clock), so several arms share one domain")
    p_run.add_argument("--pin", type=int, metavar="CPU", default=None,
                       help="separate processes: run arm_plant and ftc_controller (which take turns in "
                            "lockstep) on this CPU and the other nodes on the others; faster here "
                            "(docs/benchmarks.md)")
    p_run.add_argument("--respawn", type=int, metavar="N", default=0,
                       help="separate processes: restart arm_plant, ftc_controller, fault_injector or "
                            "trajectory_generator when it dies, up to N times each; it resumes the run from "
                            "its checkpoint in DIR/checkpoints, which the nodes then write (a cost: see "
                            "docs/reliability.md); default 0: a death ends the run")
    p_run.set_defaults(func=_cmd_run)

    p_metrics = sub.add_parser(
        "metrics", help="Tables 2 and 3 (and Figs. 3-5) from recorded bags, one bag per controller run")
    p_metrics.add_argument("bags", type=Path, nargs="+", metavar="BAG",
                           help="rosbag2 folder (or .mcap / .db3 file); one killed mid-run is recovered first")
    p_metrics.add_argument("--controller", choices=CONTROLLER_NAMES, nargs="+",
                           help="the controller of each bag, in order (default: from run.json beside each bag); "
                                "refused if run.json or the bag's alpha_hat says otherwise")
    p_metrics.add_argument("--config", type=Path, default=None,
                           help="ROS parameter file of the scenario the bags ran: fault time if a bag has no "
                                "schedule, duration and dt its data must cover (default: the config run.json "
                                "names, else the package's config/paper.yaml)")
    p_metrics.add_argument("--namespace", default=None, metavar="NS",
                           help="the arm whose topics to read (default: the one arm the bag holds)")
    p_metrics.add_argument("--json", action="store_true",
                           help="print the metrics as JSON (keys in docs/analysis.md: span_s, duration_s, gaps, "
                                "complete: how much of the run the bag covers)")
    p_metrics.add_argument("--plots", type=Path, metavar="DIR",
                           help="write fig3_tracking.png, fig4_alpha_hat.png, fig5_comparison.png and "
                                "metrics.json into DIR")
    p_metrics.set_defaults(func=_cmd_metrics)

    p_fault = sub.add_parser("fault", help="inject, clear or show the fault of a running graph")
    p_fault.add_argument("action", choices=("inject", "clear", "status"))
    p_fault.add_argument("--alpha", type=float, nargs=2, metavar=("A1", "A2"),
                         help="inject only: set alpha_fault first (each in (0, 1]; checked before the graph is asked)")
    p_fault.add_argument("--profile", choices=PROFILES,
                         help="inject only: the fault profile to start now (docs/faults.md); with its options below")
    p_fault.add_argument("--ramp-duration", type=float, metavar="S", help="ramp: seconds from 1 to alpha_fault")
    p_fault.add_argument("--period", type=float, metavar="S", help="intermittent: length of one cycle in s")
    p_fault.add_argument("--duty", type=float, metavar="D", help="intermittent: faulted fraction of a cycle, in (0, 1)")
    p_fault.add_argument("--events", type=float, nargs="+", metavar="V",
                         help="sequence: t a1 a2 [t a1 a2 ...], times from now's sim time on, increasing")
    p_fault.add_argument("--bias", type=float, nargs=2, metavar=("B1", "B2"), help="bias: torque added, N m")
    p_fault.add_argument("--stuck-joints", type=int, nargs=2, metavar=("S1", "S2"),
                         help="stuck: 1 = that joint's actuator keeps its torque, 0 = free")
    p_fault.add_argument("--timeout", type=float, default=5.0,
                         help="seconds to wait for the graph (a finite number > 0; default 5)")
    p_fault.add_argument("--namespace", default="/", metavar="NS",
                         help="namespace of the fault_injector (its -r __ns:=NS; default: /)")
    p_fault.set_defaults(func=_cmd_fault)

    p_bench = sub.add_parser("bench", help="benchmarks (median wall times, ratios measured in one run)")
    _add_config(p_bench)
    p_bench.add_argument("--offline", action="store_true",
                         help="time the 10-s scenario on the pure core for ctc and ftc (the default)")
    p_bench.add_argument("--graph", action="store_true",
                         help="real-time factor and CPU per process of the lockstep node graph, separate "
                              "processes and composed, beside the offline core")
    p_bench.add_argument("--table3", action="store_true",
                         help="all five methods offline and through the graph: Table 3 beside the paper's, "
                              "time ratios to ctc, chattering, Fig. 5")
    p_bench.add_argument("--offline-only", action="store_true", help="table3: skip the graph runs")
    p_bench.add_argument("--batch", action="store_true",
                         help="the batch engine: per-run cost of a batch against one scalar run, and the whole "
                              "ftc_arm sweep command of as many runs")
    p_bench.add_argument("--runs", type=int, default=1000, help="batch: runs per batch (default 1000)")
    p_bench.add_argument("--realtime", action="store_true",
                         help="realtime sync under load: late steps and command latency p50/p99")
    p_bench.add_argument("--duration", type=float, default=60.0, help="realtime: seconds to run (default 60)")
    p_bench.add_argument("--rate", type=float, default=500.0, help="realtime: plant rate in Hz (default 500)")
    p_bench.add_argument("--no-load", action="store_true", help="realtime: do not load the other cores")
    p_bench.add_argument("--no-pin", action="store_true",
                         help="realtime: leave plant and controller unpinned (default: last CPU, load elsewhere)")
    p_bench.add_argument("--plots", type=Path, default=Path("runs/table3"),
                         help="table3: folder for fig5_comparison.png (default runs/table3)")
    p_bench.add_argument("--repeat", type=int, default=None,
                         help="runs per case (offline: at least 5, default 7; graph: at least 3, default 3)")
    p_bench.add_argument("--executor", action="append", choices=EXECUTOR_NAMES,
                         help="graph: executor to measure (repeatable; default: events, with --full both)")
    p_bench.add_argument("--full", action="store_true",
                         help="graph: every executor and layout (separate, respawn, pinned, composed; about "
                              "15 minutes here); default: the events executor, separate and composed")
    p_bench.add_argument("--no-record", action="store_true", help="graph: run without the bag recorder")
    p_bench.add_argument("--domain-id", default=None, metavar="N",
                         help=f"graph, realtime, table3: ROS domain, 0-{MAX_DOMAIN_ID} (default: ROS_DOMAIN_ID)")
    p_bench.add_argument("--json", action="store_true", help="print the figures as JSON")
    p_bench.set_defaults(func=_cmd_bench)

    p_sweep = sub.add_parser(
        "sweep", help="run a parameter campaign (grid x random samples x controllers) on the offline core "
                      "into results.csv, summary.json and heat maps (docs/campaigns.md)")
    p_sweep.add_argument("campaign", type=Path, nargs="?", metavar="CAMPAIGN.yaml",
                         help="the campaign file: base, controllers, grid, random")
    p_sweep.add_argument("--out", type=Path, metavar="DIR",
                         help="folder for results.csv, summary.json, campaign.json and the figures; the same "
                              "folder and campaign again resumes (done runs are skipped)")
    p_sweep.add_argument("--backend", choices=("local", "dask"), default="local",
                         help="local: batches in this process, in order (default); dask: one task per batch")
    p_sweep.add_argument("--workers", type=int, metavar="N",
                         help="dask: start a local cluster of N single-threaded worker processes "
                              "(default: one per CPU)")
    p_sweep.add_argument("--scheduler", metavar="ADDRESS",
                         help="dask: use a running cluster, e.g. tcp://host:8786 (its workers need ftc_arm_ros)")
    p_sweep.add_argument("--max-runs", type=int, default=100_000, metavar="N",
                         help="refuse a campaign of more runs than this (default 100,000)")
    p_sweep.add_argument("--json", action="store_true", help="print summary.json at the end")
    p_sweep.add_argument("--emit-config", nargs=2, metavar=("DIR", "RUN_ID"),
                         help="write the ROS parameter file of run RUN_ID (e.g. r000042-ftc) of the sweep in DIR, "
                              "for ftc_arm run --config FILE (it sets the run's controller)")
    p_sweep.add_argument("-o", "--output", type=Path, metavar="FILE",
                         help="--emit-config: write to FILE (default: stdout)")
    p_sweep.set_defaults(func=_cmd_sweep)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ftc_arm`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "bench" and args.repeat is not None:
        least = 3 if args.graph and not (args.offline or args.table3) else 5
        if args.repeat < least:
            parser.error(f"--repeat: at least {least} runs are needed for a median here (got {args.repeat})")
    try:
        code: int = args.func(args)
    except FtcArmError as exc:
        print(f"ftc_arm {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except OSError as exc:  # e.g. a full disk while writing the results: one line, not a traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"ftc_arm {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    return code


if __name__ == "__main__":
    sys.exit(main())
