"""Tables 2 and 3 as plain text, our rows beside the paper's."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from .paper import TABLE2_MAE, TABLE2_REL_MAE_PCT, TABLE2_SETTLING_S, TABLE3, method_label

TABLE3_KEYS = ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q", "exec_time_s")
TABLE3_HEAD = ("RMSE(q)", "RMSE(qdot)", "Peak(q)", "SS MAE(q)", "Time (s)")


def _num(x: Any) -> str:
    if x is None:
        return "-"
    return f"{x:.4g}"


def table3(reports: Iterable[Mapping[str, Any]]) -> str:
    """Table 3: for each report, our row then the paper's row for the same method."""
    lines = [f"{'Table 3 (t >= t_f)':<26}" + "".join(f"{h:>12}" for h in TABLE3_HEAD)]
    for rep in reports:
        ours = [rep.get(k) for k in TABLE3_KEYS]
        name = method_label(rep["controller"])
        lines.append(f"{name + ' (ours)':<26}" + "".join(f"{_num(v):>12}" for v in ours))
        paper = TABLE3.get(rep["controller"])
        if paper is not None:
            lines.append(f"{name + ' (paper)':<26}" + "".join(f"{_num(v):>12}" for v in paper[1:]))
    return "\n".join(lines)


def table2(report: Mapping[str, Any]) -> str:
    """Table 2 for one report (meaningful for the FTC, which estimates alpha)."""
    title = f"Table 2 ({method_label(report['controller'])})"
    lines = [f"{title:<26}{'settling (s)':>14}{'MAE':>10}{'rel. MAE %':>12}"]
    for j in range(2):
        ours = (report["alpha_settling_s"][j], report["alpha_mae"][j], report["alpha_rel_mae_pct"][j])
        lines.append(
            f"{'alpha_hat_' + str(j + 1) + ' (ours)':<26}{_num(ours[0]):>14}{_num(ours[1]):>10}{ours[2]:>12.2f}"
        )
        lines.append(
            f"{'alpha_hat_' + str(j + 1) + ' (paper)':<26}{TABLE2_SETTLING_S[j]:>14.3f}"
            f"{TABLE2_MAE[j]:>10.4f}{TABLE2_REL_MAE_PCT[j]:>12.1f}"
        )
    return "\n".join(lines)
