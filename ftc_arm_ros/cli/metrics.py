"""``ftc_arm metrics``: Tables 2 and 3 (and Figs. 3-5) from recorded bags."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..core import (
    FtcArmError,
    default_config_path,
    load_scenario,
)
from .common import print_tables


def add_parser(sub: Any) -> None:
    """The verb's arguments, on ``ftc_arm``'s subparsers."""
    p = sub.add_parser(
        "metrics", help="Tables 2 and 3 (and Figs. 3-5) from recorded bags, one bag per controller run")
    p.add_argument("bags", type=Path, nargs="+", metavar="BAG",
                   help="rosbag2 folder (or .mcap / .db3 file); one killed mid-run is recovered first")
    p.add_argument("--controller", nargs="+", metavar="LAW",
                   help="the controller of each bag, in order (default: from run.json beside each bag); "
                        "refused if run.json or the bag's alpha_hat says otherwise")
    p.add_argument("--config", type=Path, default=None,
                   help="ROS parameter file of the scenario the bags ran: fault time if a bag has no "
                        "schedule, duration and dt its data must cover (default: the config run.json "
                        "names, else the package's config/paper.yaml)")
    p.add_argument("--namespace", default=None, metavar="NS",
                   help="the arm whose topics to read (default: the one arm the bag holds)")
    p.add_argument("--json", action="store_true",
                   help="print the metrics as JSON (keys in docs/analysis.md: span_s, duration_s, gaps, "
                        "complete: how much of the run the bag covers)")
    p.add_argument("--plots", type=Path, metavar="DIR",
                   help="write fig3_tracking.png, fig4_alpha_hat.png, fig5_comparison.png and "
                        "metrics.json into DIR")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """Analyse each bag against its scenario: --config, else the config its run.json names, else paper.yaml.

    An incomplete bag (cut short, gaps) still exits 0, marked under each table and on stderr;
    a recovery is reported as soon as it is done, so also when the analysis then fails.
    """
    from ..analysis.analyse import analyse_bag, recovery_line, scenario_of_run
    from ..analysis.tables import coverage_text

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
        from ..analysis.plots import write_figures

        figures = write_figures([r.run for r in results], args.plots)
        (args.plots / "metrics.json").write_text(json.dumps(reports, indent=2) + "\n")
        print("figures: " + ", ".join(str(f) for f in figures) + f"\nmetrics: {args.plots / 'metrics.json'}",
              file=sys.stderr)
    if args.json:
        print(json.dumps(reports[0] if len(reports) == 1 else reports, indent=2))
    else:
        print_tables(reports)
    return 0
