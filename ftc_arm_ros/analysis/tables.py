"""Tables 2 and 3 as plain text, our rows beside the paper's, and the fault detector's verdicts."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from .paper import (
    PAPER_JOINTS,
    TABLE2_MAE,
    TABLE2_REL_MAE_PCT,
    TABLE2_SETTLING_S,
    TABLE3,
    method_label,
    paper_rows_apply,
)

TABLE3_KEYS = ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q", "exec_time_s")
TABLE3_HEAD = ("RMSE(q)", "RMSE(qdot)", "Peak(q)", "SS MAE(q)", "Time (s)")


def _num(x: Any) -> str:
    if x is None:
        return "-"
    return f"{x:.4g}"


def _pct(x: Any) -> str:
    """A relative MAE in %; '-' where it is not defined (null: the true alpha is 0, a stuck actuator)."""
    return "-" if x is None else f"{x:.2f}"


def coverage_text(report: Mapping[str, Any]) -> str | None:
    """What part of its run an incomplete report's data covers; None if complete or not from a bag.

    E.g. ``data covers 0.000-2.000 s of 4 s (1 gap: 1.499-1.550 s)``, from the keys of
    :func:`analysis.analyse.coverage`.
    """
    if report.get("complete", True):
        return None
    first, last = report["span_s"]
    text = f"data covers {first:.3f}-{last:.3f} s"
    if report.get("duration_s") is not None:
        text += f" of {report['duration_s']:g} s"
    gaps = report.get("gaps") or []
    if gaps:
        shown = ", ".join(f"{a:.3f}-{b:.3f} s" for a, b in gaps[:3]) + (", ..." if len(gaps) > 3 else "")
        text += f" ({len(gaps)} gap{'s' if len(gaps) > 1 else ''}: {shown})"
    return text


def _marks(reports: Iterable[Mapping[str, Any]]) -> list[str]:
    """One line per incomplete report, under its table: its metrics are of that part only."""
    return [f"INCOMPLETE {method_label(rep['controller'])}: {text}; metrics of this part only"
            for rep in reports if (text := coverage_text(rep)) is not None]


def table3(reports: Iterable[Mapping[str, Any]]) -> str:
    """Table 3: for each report, our row then the paper's row for the same method.

    An incomplete run (a bag cut short or with gaps) gets a line under the table.
    """
    reports = list(reports)
    lines = [f"{'Table 3 (t >= t_f)':<26}" + "".join(f"{h:>12}" for h in TABLE3_HEAD)]
    for rep in reports:
        ours = [rep.get(k) for k in TABLE3_KEYS]
        name = method_label(rep["controller"])
        lines.append(f"{name + ' (ours)':<26}" + "".join(f"{_num(v):>12}" for v in ours))
        joints = len(rep.get("rmse_q_joint") or [0] * PAPER_JOINTS)
        paper = TABLE3.get(rep["controller"]) if paper_rows_apply(joints) else None
        if paper is not None:
            lines.append(f"{name + ' (paper)':<26}" + "".join(f"{_num(v):>12}" for v in paper[1:]))
    return "\n".join(lines + _marks(reports))


JOINT_KEYS = (("rmse_q_joint", "RMSE(q)"), ("peak_q_joint", "Peak(q)"), ("rmse_qdot_joint", "RMSE(qdot)"))
"""The per-joint tracking figures of Table 3's per-joint part, as the JSON names them."""


def table3_joints(reports: Iterable[Mapping[str, Any]]) -> str | None:
    """Table 3's tracking figures per joint (t >= t_f): each report's RMSE(q), Peak(q) and RMSE(qdot).

    None when no report has them (a bag's report without per-joint keys); an incomplete run gets
    a line under the table, as in :func:`table3`.
    """
    reports = [r for r in reports if r.get("rmse_q_joint")]
    if not reports:
        return None
    joints = max(len(r["rmse_q_joint"]) for r in reports)
    lines = [f"{'Table 3 per joint':<26}{'':<12}" + "".join(f"{'joint ' + str(j + 1):>12}" for j in range(joints))]
    for rep in reports:
        name = method_label(rep["controller"]) + " (ours)"
        for key, head in JOINT_KEYS:
            values = list(rep.get(key) or [])
            lines.append(f"{name:<26}{head:<12}" + "".join(f"{_num(v):>12}" for v in values))
            name = ""
    return "\n".join(lines + _marks(reports))


def table2(report: Mapping[str, Any]) -> str:
    """Table 2 for one report (meaningful for the FTC, which estimates alpha); marked as table3 is."""
    title = f"Table 2 ({method_label(report['controller'])})"
    lines = [f"{title:<26}{'settling (s)':>14}{'MAE':>10}{'rel. MAE %':>12}"]
    joints = len(report["alpha_mae"])
    for j in range(joints):
        ours = (report["alpha_settling_s"][j], report["alpha_mae"][j], report["alpha_rel_mae_pct"][j])
        lines.append(
            f"{'alpha_hat_' + str(j + 1) + ' (ours)':<26}{_num(ours[0]):>14}{_num(ours[1]):>10}{_pct(ours[2]):>12}"
        )
        if paper_rows_apply(joints):
            lines.append(
                f"{'alpha_hat_' + str(j + 1) + ' (paper)':<26}{TABLE2_SETTLING_S[j]:>14.3f}"
                f"{TABLE2_MAE[j]:>10.4f}{TABLE2_REL_MAE_PCT[j]:>12.1f}"
            )
    return "\n".join(lines + _marks([report]))


def detection_table(reports: Iterable[Mapping[str, Any]]) -> str | None:
    """What the fault detector declared, one line per report; None if no report has the keys.

    A delay is the time from the actuator's fault to its declaration (docs/detection.md); a
    bag's line also says how much of the run the detector took (``detector_coverage``).
    """
    lines = []
    for rep in reports:
        if "detection_delay_s" not in rep:
            continue
        delays = ", ".join(f"actuator {i + 1} " + ("-" if d is None else f"+{d:.3f} s")
                           for i, d in enumerate(rep["detection_delay_s"]))
        alarm = "FALSE ALARM" if rep.get("false_alarm") else "no false alarm"
        coverage = rep.get("detector_coverage")  # only bags have it (docs/analysis.md)
        seen = ("" if coverage is None else f"; detector coverage {coverage:.4g}" if coverage == 1.0
                else f"; DETECTOR COVERAGE {coverage:.4g}: it judged only part of the run")
        lines.append(f"{method_label(rep['controller']) + ' (ours)':<26}{delays}; {alarm}{seen}")
    if not lines:
        return None
    return "\n".join([f"{'Fault detection':<26}delay after each actuator's fault (- = none declared)", *lines])
