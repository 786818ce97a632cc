"""The Table 3 ranking README.md claims ("Where our ranking differs from the paper's, and why"), on the core.

Each claim is an ordering, so the test asserts orderings of what the core computes for
config/paper.yaml, not numbers copied from a run: the README's figures may move with a retune,
the order it argues from may not without the text changing too.
"""

from __future__ import annotations

from typing import Any

import pytest

from ftc_arm_ros.analysis.paper import TABLE3
from ftc_arm_ros.core.config import Scenario, load_scenario
from ftc_arm_ros.core.metrics import total_variation_rate
from ftc_arm_ros.core.params import CONTROLLER_NAMES
from ftc_arm_ros.core.simulation import result_report, simulate

from .conftest import PAPER_YAML

pytestmark = pytest.mark.unit

OURS = ("ftsmc_fc", "ftc", "mrac_pid", "pid_fc", "ctc")
"""README: "Ours is FTSMC-FC (2.2e-5) < FTC (1.6e-4) < MRAC-PID (6.2e-4) < PID+FC (2.0e-3) < no FTC (0.12)"."""
PAPERS = ("ftsmc_fc", "ftc", "pid_fc", "mrac_pid", "ctc")
"""README: "The paper's order is FTSMC-FC < FTC < PID+FC < MRAC-PID < no FTC"."""


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario(PAPER_YAML)


@pytest.fixture(scope="module")
def runs(scenario: Scenario) -> dict[str, tuple[dict[str, Any], float]]:
    """Each method's Table 3 report (t >= t_f) and chattering figure (N m/s) on the paper scenario."""
    out = {}
    for name in TABLE3:  # the paper's five; ftc_rls is beyond the paper (docs/estimator.md)
        res = simulate(scenario, name)
        rep = result_report(res, scenario.fault.fault_time)
        out[name] = (rep, total_variation_rate(res.trace.u, scenario.duration))
    return out


def _ranked(values: dict[str, float]) -> tuple[str, ...]:
    return tuple(sorted(values, key=values.__getitem__))


def test_the_five_methods_are_all_ranked() -> None:
    assert sorted(OURS) == sorted(PAPERS) == sorted(TABLE3)
    assert set(TABLE3) <= set(CONTROLLER_NAMES)


def test_our_rmse_q_after_the_fault_ranks_as_the_readme_says(runs: dict[str, tuple[dict[str, Any], float]]) -> None:
    rmse = {name: rep["rmse_q"] for name, (rep, _) in runs.items()}
    assert _ranked(rmse) == OURS, rmse
    assert len(set(rmse.values())) == len(rmse), rmse  # strictly: no ties to hide a swap


def test_the_papers_rmse_q_ranks_as_the_readme_says() -> None:
    """The README's paper order against our transcription of the paper's Table 3 (analysis/paper.py)."""
    assert _ranked({name: row.rmse_q for name, row in TABLE3.items()}) == PAPERS


def test_the_orders_agree_at_both_ends_and_swap_mrac_pid_and_pid_fc_only() -> None:
    """README: "The two ends agree." and "MRAC-PID and PID+FC swap places"."""
    assert OURS[0] == PAPERS[0] and OURS[-1] == PAPERS[-1]
    differ = [i for i, (a, b) in enumerate(zip(OURS, PAPERS, strict=True)) if a != b]
    assert [OURS[i] for i in differ] == ["mrac_pid", "pid_fc"] and [PAPERS[i] for i in differ] == ["pid_fc", "mrac_pid"]


def test_ftsmc_fc_chatters_least(runs: dict[str, tuple[dict[str, Any], float]]) -> None:
    """README: FTSMC-FC "chatters less than the others (3 N m/s)": the lowest total variation of u per second."""
    tv = {name: rate for name, (_, rate) in runs.items()}
    assert _ranked(tv)[0] == "ftsmc_fc", tv
