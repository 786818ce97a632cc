"""``ftc_arm sim``: the scenario on the pure core, no ROS: the reference the graph must agree with."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..core import (
    CONTROLLER_NAMES,
    Scenario,
    SimulationError,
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
        "--controller", nargs="+", choices=CONTROLLER_NAMES, default=None,
        help="control law(s) to run (default: the config's ftc_controller.controller)",
    )
    p.add_argument("--json", action="store_true", help="print the metrics as JSON (keys: docs/analysis.md)")
    p.add_argument(
        "--robot", type=Path, default=None, metavar="FILE.urdf",
        help="run this URDF arm (any fixed-base serial arm) with the config's other values; its per-joint "
             "lists must have one value per joint of the arm, or one value for all",
    )
    p.set_defaults(func=command)


def _run(scenario: Scenario, name: str) -> dict[str, Any]:
    """One law's report (any arm: ``simulate`` runs a URDF arm on the batch engine's one lane)."""
    result = simulate(scenario, name)
    return {**result_report(result, scenario.fault.fault_time), **detection_report(result, scenario)}


def command(args: argparse.Namespace) -> int:
    """Run each law on the core; a stop in the first steps gets its likely cause."""
    scenario = load_scenario(args.config or default_config_path(), robot=args.robot)
    reports = []
    failed = 0
    # a law that diverges is reported; the others still run
    for name in args.controller or [scenario.controller.controller]:
        try:
            reports.append(_run(scenario, name))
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
    robot = scenario.plant.robot
    arm = "the paper's arm" if robot is None else f"{robot.name} ({robot.n} joints, {robot.source})"
    print(f"scenario: {scenario.source}  ({arm}; {scenario.duration:g} s, dt = {scenario.plant.dt:g} s, "
          f"{describe(scenario.fault)})")
    print()
    print_tables(reports)
    return 1 if failed else 0
