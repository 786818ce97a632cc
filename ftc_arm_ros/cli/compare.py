"""``ftc_arm compare``: control laws side by side on the same draws, one torque limit, intervals."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from .common import add_campaign_options


def add_parser(sub: Any) -> None:
    """The verb's arguments, on ``ftc_arm``'s subparsers."""
    p = sub.add_parser(
        "compare", help="run a campaign and compare its control laws on the same random draws under one torque "
                        "limit: medians and rates with intervals, paired ratios to a reference, the equal "
                        "feedback budget (docs/comparison.md)")
    p.add_argument("campaign", type=Path, metavar="CAMPAIGN.yaml",
                   help="the campaign file (docs/campaigns.md), with an optional compare: block")
    p.add_argument("--out", type=Path, metavar="DIR", required=True,
                   help="folder for the sweep's files and compare.json, compare.md, compare.png; the same "
                        "folder and campaign again resumes (done runs are skipped)")
    add_campaign_options(p)
    p.add_argument("--no-plots", action="store_true", help="write no figures (compare.png, the sweep's)")
    p.add_argument("--json", action="store_true", help="print compare.json instead of the table")
    p.set_defaults(func=command)


class _Relabelled:
    """A stream that writes the sweep's progress lines under this verb's name."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        """Write ``text`` with ``ftc_arm sweep:`` read as ``ftc_arm compare:``."""
        return self.stream.write(text.replace("ftc_arm sweep:", "ftc_arm compare:"))

    def flush(self) -> None:
        """Flush the stream."""
        self.stream.flush()

    def isatty(self) -> bool:
        """Whether the stream is a terminal (the progress line is then rewritten in place)."""
        return self.stream.isatty()


def command(args: argparse.Namespace) -> int:
    """Check the campaign for a comparison, run it (or resume), write and print the comparison."""
    from ..sweep import BackendError, SweepInterrupted, load_campaign
    from ..sweep.compare import check_campaign, run_compare
    from ..sweep.runner import check_backend

    if args.max_runs < 1:
        raise BackendError(f"--max-runs: {args.max_runs}; expected at least 1")
    check_backend(args.backend, args.workers, args.scheduler)
    start = time.monotonic()
    campaign = load_campaign(args.campaign, max_runs=args.max_runs)
    for note in campaign.notes:
        print(f"ftc_arm compare: note: {note}", file=sys.stderr)
    spec, limit, _ = check_campaign(campaign)  # refused here, before the first run
    print(f"ftc_arm compare: {campaign.runs:,} runs ({campaign.points:,} points x {len(campaign.controllers)} laws), "
          f"reference {spec.reference}, torque limit {'/'.join(f'{v:g}' for v in limit)} N m, into {args.out}",
          file=sys.stderr)
    from ..signals import stop_on_signals

    line = shlex.join(["ftc_arm", "compare", str(args.campaign), "--out", str(args.out)])
    stream: Any = _Relabelled(sys.stderr)
    try:
        with stop_on_signals(again="ftc_arm compare: {signal} again: still stopping; the rows written are kept"):
            result = run_compare(campaign, args.out, backend=args.backend, workers=args.workers,
                                 scheduler=args.scheduler, progress=stream, plots=not args.no_plots, command=line)
    except SweepInterrupted as exc:
        print(f"\nftc_arm compare: interrupted: {exc.done:,} of {exc.total:,} runs are done and kept in "
              f"{exc.results}; run the same command again to resume", file=sys.stderr)
        return 128 + exc.signum
    if args.json:
        print(json.dumps(result.comparison.to_json(), indent=2))
    else:
        print(result.comparison.table())
        print()
        for note in result.comparison.notes():
            print(note)
    elapsed = time.monotonic() - start
    print(f"ftc_arm compare: {result.sweep.done:,} runs ({result.sweep.ran:,} now) in {elapsed:.1f} s; wrote "
          + ", ".join(p.name for p in result.files) + f" in {result.out}", file=sys.stderr)
    return 0
