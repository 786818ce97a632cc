"""``ftc_arm sim``: the scenario on the pure core, no ROS: the reference the graph must agree with."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..core import (
    Scenario,
    SimulationError,
    SimulationResult,
    default_config_path,
    describe,
    detection_report,
    early_stop_hint,
    load_scenario,
    result_report,
    simulate,
)
from .common import add_config, print_tables


def add_parser(sub: Any) -> None:
    """The verb's arguments, on ``ftc_arm``'s subparsers."""
    p = sub.add_parser("sim", help="run the scenario on the pure core (no ROS) and print Tables 2 and 3")
    add_config(p)
    p.add_argument(
        "--controller", nargs="+", default=None, metavar="LAW",
        help="control law(s) to run, by name (ftc_arm laws lists those installed; default: the config's "
             "ftc_controller.controller)",
    )
    p.add_argument("--json", action="store_true", help="print the metrics as JSON (keys: docs/analysis.md)")
    p.add_argument(
        "--robot", type=Path, default=None, metavar="FILE.urdf",
        help="run this URDF arm (any fixed-base serial arm) with the config's other values; its per-joint "
             "lists must have one value per joint of the arm, or one value for all",
    )
    p.add_argument(
        "--plots", type=Path, default=None, metavar="DIR",
        help="also write the figures of the runs into DIR, as ftc_arm metrics --plots names them: "
             "fig3_tracking.png and fig5_comparison.png (every law), fig4_alpha_hat.png (the first "
             "estimating law; fig4_alpha_hat_<law>.png for each further one)",
    )
    p.set_defaults(func=command)


def _run(scenario: Scenario, name: str) -> tuple[dict[str, Any], SimulationResult]:
    """One law's report and its run (any arm: ``simulate`` runs a URDF arm on the batch engine's one lane)."""
    result = simulate(scenario, name)
    return {**result_report(result, scenario.fault.fault_time), **detection_report(result, scenario)}, result


def _write_plots(scenario: Scenario, results: list[SimulationResult], out: Path) -> None:
    """Figs. 3-5 of the runs into ``out`` (matplotlib loaded only here); the paths on stderr."""
    from ..analysis.plots import write_figures
    from ..analysis.runs import series_from_trace

    tf = scenario.fault.fault_time
    runs = [series_from_trace(r.trace, r.controller, tf) for r in results]
    figures = write_figures(runs, out, joint_names=scenario.joint_names, every_estimate=True)
    print("figures: " + ", ".join(str(f) for f in figures), file=sys.stderr)


def command(args: argparse.Namespace) -> int:
    """Run each law on the core; a stop in the first steps gets its likely cause.

    With ``--plots DIR``, Figs. 3-5 of the laws that completed are drawn from their traces
    (no second run) before the tables are printed; the figures' paths go to stderr.
    """
    scenario = load_scenario(args.config or default_config_path(), robot=args.robot)
    for note in scenario.warnings:
        print(f"ftc_arm sim: note: {note}", file=sys.stderr)
    if args.plots is not None:
        from ..analysis.plots import check_out_dir

        check_out_dir(args.plots)  # before the runs, not after them
    reports = []
    results: list[SimulationResult] = []
    failed = 0
    # a law that diverges is reported; the others still run
    for name in args.controller or [scenario.controller.controller]:
        try:
            report, result = _run(scenario, name)
        except SimulationError as exc:
            failed += 1
            hint = early_stop_hint(scenario, name, exc.at) if exc.unsafe and exc.at is not None else None
            print(f"ftc_arm sim: error: {exc}" + (f"; {hint}" if hint else ""), file=sys.stderr)
        else:
            reports.append(report)
            results.append(result)
    if not reports:
        return 1
    if args.plots is not None:  # the runs that completed, as simulated above
        _write_plots(scenario, results, args.plots)
    if args.json:
        out: object = reports[0] if len(reports) == 1 else reports
        print(json.dumps(out, indent=2))
        return 1 if failed else 0
    robot = scenario.plant.robot
    arm = "the paper's arm" if robot is None else f"{robot.name} ({robot.n} joints, {robot.source})"
    print(f"scenario: {scenario.source}  ({arm}; {scenario.duration:g} s, dt = {scenario.plant.dt:g} s, "
          f"{describe(scenario.fault)})")
    print()
    print_tables(reports)
    return 1 if failed else 0
