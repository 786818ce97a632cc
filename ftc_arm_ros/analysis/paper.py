"""The figures the paper reports (Tables 2 and 3), to print beside ours."""

from __future__ import annotations

from typing import NamedTuple


class Table3Row(NamedTuple):
    """One method's post-fault tracking figures and execution time."""

    method: str
    rmse_q: float
    rmse_qdot: float
    peak_q: float
    ss_mae_q: float
    exec_time_s: float


TABLE3: dict[str, Table3Row] = {
    "ftc": Table3Row("Proposed FTC", 0.0019, 0.0289, 0.0095, 0.0004, 0.4222),
    "pid_fc": Table3Row("PID + FC", 0.0048, 0.0033, 0.0104, 0.0030, 0.3742),
    "mrac_pid": Table3Row("MRAC-PID", 0.0062, 0.0315, 0.0365, 0.0017, 0.2384),
    "ftsmc_fc": Table3Row("FTSMC-FC", 0.0003, 0.0007, 0.0004, 0.0002, 1.6631),
    "ctc": Table3Row("No FTC", 0.1255, 0.0797, 0.2114, 0.1077, 0.1497),
}

# Table 2 (proposed FTC): settling time after the fault, MAE over 8-10 s, relative MAE in %.
TABLE2_SETTLING_S = (0.084, 0.238)
TABLE2_MAE = (0.0080, 0.0395)
TABLE2_REL_MAE_PCT = (1.6, 5.6)


BEYOND_PAPER: dict[str, str] = {"ftc_rls": "FTC-RLS"}
"""Names of our laws that the paper does not have (no paper row to print beside them)."""


PAPER_JOINTS = 2
"""The paper's arm has two joints: its Tables 2 and 3 describe that arm only."""


def paper_rows_apply(joints: int) -> bool:
    """Whether the paper's figures may stand beside ours: only for an arm of the paper's joint count.

    The one rule Tables 2 and 3 and Fig. 5 follow; a 7-joint arm's row beside the 2-DoF paper's
    would compare unlike things.
    """
    return joints == PAPER_JOINTS


def method_label(controller: str) -> str:
    """The paper's name for one of our controllers, ours for a law beyond it (else the key)."""
    row = TABLE3.get(controller)
    return row.method if row else BEYOND_PAPER.get(controller, controller)
