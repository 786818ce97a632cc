"""``ftc_arm sweep``: a parameter campaign on the batch engine, and ``--emit-config`` of one of its runs."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from .common import add_campaign_options


def add_parser(sub: Any) -> None:
    """The verb's arguments, on ``ftc_arm``'s subparsers."""
    p = sub.add_parser(
        "sweep", help="run a parameter campaign (grid x random samples x controllers) on the offline core "
                      "into results.csv, summary.json and heat maps (docs/campaigns.md)")
    p.add_argument("campaign", type=Path, nargs="?", metavar="CAMPAIGN.yaml",
                   help="the campaign file: base, controllers, grid, random")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="folder for results.csv, summary.json, campaign.json and the figures; the same "
                        "folder and campaign again resumes (done runs are skipped)")
    add_campaign_options(p)
    p.add_argument("--json", action="store_true", help="print summary.json at the end")
    p.add_argument("--emit-config", nargs=2, metavar=("DIR", "RUN_ID"),
                   help="write the ROS parameter file of run RUN_ID (e.g. r000042-ftc) of the sweep in DIR, "
                        "for ftc_arm run --config FILE (it sets the run's controller)")
    p.add_argument("-o", "--output", type=Path, metavar="FILE",
                   help="--emit-config: write to FILE (default: stdout)")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """Run a campaign (docs/campaigns.md), or with --emit-config write the parameter file of one of its runs."""
    from ..sweep import BackendError, SweepInterrupted, emit_config, load_campaign, run_sweep
    from ..sweep.runner import check_backend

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
    for note in campaign.notes:
        print(f"ftc_arm sweep: note: {note}", file=sys.stderr)
    if args.backend == "local":
        where = "in this process"
    elif args.scheduler is not None:
        where = f"on the dask cluster at {args.scheduler}"
    else:
        where = f"on a local dask cluster of {args.workers} worker processes" if args.workers else \
            "on a local dask cluster of one worker process per CPU"
    print(f"ftc_arm sweep: {campaign.runs:,} runs ({campaign.grid_points:,} grid points x {campaign.samples:,} "
          f"samples x {len(campaign.controllers)} controllers) {where}, into {args.out}", file=sys.stderr)
    from ..signals import stop_on_signals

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
