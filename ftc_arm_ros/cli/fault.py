"""``ftc_arm fault``: inject, clear or show the fault of a running graph (what ros2 service call / param set do)."""

from __future__ import annotations

import argparse
from typing import Any

from ..core import (
    PROFILES,
)


def add_parser(sub: Any) -> None:
    """The verb's arguments, on ``ftc_arm``'s subparsers."""
    p = sub.add_parser("fault", help="inject, clear or show the fault of a running graph")
    p.add_argument("action", choices=("inject", "clear", "status"))
    p.add_argument("--alpha", type=float, nargs=2, metavar=("A1", "A2"),
                   help="inject only: set alpha_fault first (each in (0, 1]; checked before the graph is asked)")
    p.add_argument("--profile", choices=PROFILES,
                   help="inject only: the fault profile to start now (docs/faults.md); with its options below")
    p.add_argument("--ramp-duration", type=float, metavar="S", help="ramp: seconds from 1 to alpha_fault")
    p.add_argument("--period", type=float, metavar="S", help="intermittent: length of one cycle in s")
    p.add_argument("--duty", type=float, metavar="D", help="intermittent: faulted fraction of a cycle, in (0, 1)")
    p.add_argument("--events", type=float, nargs="+", metavar="V",
                   help="sequence: t a1 a2 [t a1 a2 ...], times from now's sim time on, increasing")
    p.add_argument("--bias", type=float, nargs=2, metavar=("B1", "B2"), help="bias: torque added, N m")
    p.add_argument("--stuck-joints", type=int, nargs=2, metavar=("S1", "S2"),
                   help="stuck: 1 = that joint's actuator keeps its torque, 0 = free")
    p.add_argument("--timeout", type=float, default=5.0,
                   help="seconds to wait for the graph (a finite number > 0; default 5)")
    p.add_argument("--namespace", default="/", metavar="NS",
                   help="namespace of the fault_injector (its -r __ns:=NS; default: /)")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """One fault call on a running graph, its options checked before any ROS node exists."""
    from ..faultcli import fault_command

    # fault_command checks the profile options (the schema's rules, inject only), --timeout
    # and the namespace before any ROS node exists: a refusal is a FaultCallError (an
    # FtcArmError) with the reason, which main prints on one line with exit code 2.
    settings = {"profile": args.profile, "alpha_fault": args.alpha, "ramp_duration": args.ramp_duration,
          "period": args.period, "duty": args.duty, "events": args.events, "bias": args.bias,
          "stuck_joints": args.stuck_joints}
    print(fault_command(args.action, settings, args.timeout, namespace=args.namespace))
    return 0
