"""ftc_arm sweep --backend dask: a LocalCluster of 2 worker processes gives the local backend's results.csv.

Marked graph: it starts processes (dask's scheduler in this process, a nanny and a worker process each).
"""

from __future__ import annotations

import csv
import multiprocessing
from pathlib import Path
from typing import Any

import pytest
from dask import distributed

from ftc_arm_ros.sweep import load_campaign, run_sweep

from .test_sweep import write_campaign

pytestmark = pytest.mark.graph

CAMPAIGN: dict[str, Any] = {
    "controllers": ["ftc", "ctc"],
    "grid": {"fault_injector.fault_time": [0.1, 0.2], "fault_injector.alpha_fault": [[0.5, 0.7], [0.6, 0.4]]},
    "random": {"samples": 3, "seed": 7,
               "arm_plant.link_masses": {"uniform": [[0.9, 0.7], [1.1, 0.9]]},
               "fault_injector.profile": {"choice": ["step", "ramp"]}},
}
"""24 runs; batches of 5 make 6 tasks, so two workers finish them out of order."""


def sorted_rows(path: Path) -> list[list[str]]:
    """results.csv's rows by run id, without exec_time_s (a wall time, the one column that is measured)."""
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    keep = [i for i, name in enumerate(rows[0]) if name != "exec_time_s"]
    return [[rows[0][i] for i in keep], *sorted(([r[i] for i in keep] for r in rows[1:]), key=lambda r: r[0])]


def test_two_worker_processes_give_the_local_backends_results_bit_for_bit(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    campaign = load_campaign(write_campaign(tmp_path, CAMPAIGN))
    local = run_sweep(campaign, tmp_path / "local", batch_size=5, progress=None, plots=False)
    clusters: list[Any] = []

    original: Any = distributed.LocalCluster  # dask's classes are not annotated

    def recorded(*args: Any, **kwargs: Any) -> Any:
        cluster = original(*args, **kwargs)
        clusters.append((cluster, kwargs, len(cluster.workers), len(multiprocessing.active_children())))
        return cluster

    monkeypatch.setattr(distributed, "LocalCluster", recorded)
    remote = run_sweep(campaign, tmp_path / "dask", backend="dask", workers=2, batch_size=5, progress=None,
                       plots=False)
    assert (local.done, remote.done) == (24, 24)
    assert sorted_rows(tmp_path / "dask" / "results.csv") == sorted_rows(tmp_path / "local" / "results.csv")
    assert remote.summary["controllers"].keys() == local.summary["controllers"].keys()
    for controller, stats in local.summary["controllers"].items():
        theirs = remote.summary["controllers"][controller]
        assert {k: v for k, v in theirs.items() if k != "metrics"} == {k: v for k, v in stats.items() if k != "metrics"}
        assert {k: v for k, v in theirs["metrics"].items() if not k.startswith("exec_time")} == \
            {k: v for k, v in stats["metrics"].items() if not k.startswith("exec_time")}
    # the cluster the sweep started had 2 single-threaded worker processes, and is closed
    assert len(clusters) == 1
    cluster, kwargs, workers, processes = clusters[0]
    assert (kwargs["n_workers"], kwargs["threads_per_worker"], kwargs["processes"]) == (2, 1, True)
    assert workers == 2 and processes >= 2
    assert cluster.status.name == "closed"
    assert len(cluster.workers) == 0 or all(w.status.name == "closed" for w in cluster.workers.values())
    alive = multiprocessing.active_children()  # the worker processes the nannies spawned, if any were left
    assert not alive, alive
