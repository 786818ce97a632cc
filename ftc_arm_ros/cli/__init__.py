"""The ``ftc_arm`` command: run the paper scenario and the benchmarks without ros2cli.

One module per verb (sim, run, metrics, fault, bench, sweep, compare, laws), each with its arguments
(``add_parser``) and what it does (``command``); :mod:`.common` holds what they share.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ..core import FtcArmError
from . import bench, compare, fault, laws, metrics, run, sim, sweep

VERBS = (sim, run, metrics, fault, bench, sweep, compare, laws)
"""In the order ``ftc_arm --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``ftc_arm`` (exposed for tests and docs)."""
    parser = argparse.ArgumentParser(
        prog="ftc_arm",
        description="Fault-tolerant control of a 2-DoF arm (Darajat et al. 2026): "
        "simulate the paper scenario and benchmark it.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for verb in VERBS:
        verb.add_parser(sub)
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

