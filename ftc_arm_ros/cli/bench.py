"""``ftc_arm bench``: the benchmarks; median wall times, ratios measured side by side in one run."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from .. import bench
from ..core import (
    EXECUTOR_NAMES,
    FtcArmError,
    default_config_path,
    load_scenario,
)
from ..domain import MAX_DOMAIN_ID, domain_for
from .common import add_config


def add_parser(sub: Any) -> None:
    """The verb's arguments, on ``ftc_arm``'s subparsers."""
    p = sub.add_parser("bench", help="benchmarks (median wall times, ratios measured in one run)")
    add_config(p)
    p.add_argument("--offline", action="store_true",
                   help="time the 10-s scenario on the pure core for ctc and ftc (the default)")
    p.add_argument("--graph", action="store_true",
                   help="real-time factor and CPU per process of the lockstep node graph, separate "
                        "processes and composed, beside the offline core")
    p.add_argument("--table3", action="store_true",
                   help="all five methods offline and through the graph: Table 3 beside the paper's, "
                        "time ratios to ctc, chattering, Fig. 5")
    p.add_argument("--offline-only", action="store_true", help="table3: skip the graph runs")
    p.add_argument("--batch", action="store_true",
                   help="the batch engine: per-run cost of a batch against one scalar run, and the whole "
                        "ftc_arm sweep command of as many runs")
    p.add_argument("--runs", type=int, default=1000, help="batch: runs per batch (default 1000)")
    p.add_argument("--realtime", action="store_true",
                   help="realtime sync under load: late steps and command latency p50/p99")
    p.add_argument("--duration", type=float, default=60.0, help="realtime: seconds to run (default 60)")
    p.add_argument("--rate", type=float, default=500.0, help="realtime: plant rate in Hz (default 500)")
    p.add_argument("--no-load", action="store_true", help="realtime: do not load the other cores")
    p.add_argument("--no-pin", action="store_true",
                   help="realtime: leave plant and controller unpinned (default: last CPU, load elsewhere)")
    p.add_argument("--plots", type=Path, default=Path("runs/table3"),
                   help="table3: folder for fig5_comparison.png (default runs/table3)")
    p.add_argument("--repeat", type=int, default=None,
                   help="runs per case (offline: at least 5, default 7; graph: at least 3, default 3)")
    p.add_argument("--executor", action="append", choices=EXECUTOR_NAMES,
                   help="graph: executor to measure (repeatable; default: events, with --full both)")
    p.add_argument("--full", action="store_true",
                   help="graph: every executor and layout (separate, respawn, pinned, composed; about "
                        "15 minutes here); default: the events executor, separate and composed")
    p.add_argument("--no-record", action="store_true", help="graph: run without the bag recorder")
    p.add_argument("--domain-id", default=None, metavar="N",
                   help=f"graph, realtime, table3: ROS domain, 0-{MAX_DOMAIN_ID} (default: ROS_DOMAIN_ID)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--against", type=Path, default=None, metavar="DIR",
                   help="run the chosen benchmarks on this checkout and on the one at DIR (another version, "
                        "e.g. a git worktree of an older commit) in alternating rounds, and print both and "
                        "their ratio")
    p.add_argument("--rounds", type=int, default=3, help="against: alternating rounds (default 3)")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """The benchmarks asked for, every option checked before the first measurement."""
    config = (args.config or default_config_path()).resolve()
    # every option first: a bad one must not cost the measurements before it, nor start a graph
    graph_runs = args.graph or args.realtime or (args.table3 and not args.offline_only)
    domain_id = domain_for(args.domain_id, os.environ) if graph_runs else None
    if args.batch and args.runs < 1:
        raise FtcArmError(f"--runs: {args.runs}; give at least 1")
    if args.realtime:
        bench.check_realtime(args.duration, args.rate)
    if args.against is not None:
        return _against(args)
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


def _against(args: argparse.Namespace) -> int:
    """``--against DIR``: the offline, batch and graph figures of both checkouts, alternating."""
    if args.rounds < 1:
        raise FtcArmError(f"--rounds: {args.rounds}; give at least 1")
    flags = [f for f, on in (("--offline", args.offline), ("--batch", args.batch), ("--graph", args.graph)) if on]
    flags = flags or ["--offline"]
    if args.batch:
        flags += ["--runs", str(args.runs)]
    if args.repeat is not None:
        flags += ["--repeat", str(args.repeat)]
    if args.config is not None:
        flags += ["--config", str(args.config.resolve())]
    if args.domain_id is not None:
        flags += ["--domain-id", str(args.domain_id)]
    result = bench.against(args.against, flags, rounds=args.rounds)
    print(json.dumps(result, indent=2) if args.json else bench.format_against(result))
    return 0
