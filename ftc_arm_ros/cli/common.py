"""What several verbs share: the --config option and the tables they print."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from ..analysis import detection_table, table2, table3
from ..analysis.tables import table3_joints
from ..core.registry import registry


def add_config(p: argparse.ArgumentParser) -> None:
    """``--config FILE``: the scenario's ROS parameter file."""
    p.add_argument(
        "--config", type=Path, default=None,
        help="ROS parameter file of the scenario (default: the package's config/paper.yaml)",
    )


def print_tables(reports: Sequence[dict[str, object]]) -> None:
    """Table 3 overall and per joint, Table 2 of each estimating law and the detection table (sim, run, metrics)."""
    print(table3(reports))
    per_joint = table3_joints(reports)
    if per_joint is not None:
        print()
        print(per_joint)
    for rep in reports:
        if registry().estimates(str(rep["controller"])):
            print()
            print(table2(rep))
    detections = detection_table(reports)
    if detections is not None:
        print()
        print(detections)


def add_campaign_options(p: argparse.ArgumentParser) -> None:
    """Where and how many runs a campaign verb (sweep, compare) may run: backend, workers, scheduler, max-runs."""
    p.add_argument("--backend", choices=("local", "dask"), default="local",
                   help="local: batches in this process, in order (default); dask: one task per batch")
    p.add_argument("--workers", type=int, metavar="N",
                   help="dask: start a local cluster of N single-threaded worker processes "
                        "(default: one per CPU)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="dask: use a running cluster, e.g. tcp://host:8786 (its workers need ftc_arm_ros)")
    p.add_argument("--max-runs", type=int, default=100_000, metavar="N",
                   help="refuse a campaign of more runs than this (default 100,000)")
