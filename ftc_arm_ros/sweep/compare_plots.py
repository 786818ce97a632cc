"""compare.png of ``ftc_arm compare``: per law its median RMSE(q) and its diverged rate, each with its interval.

The only module of the comparison that imports matplotlib; like :mod:`.plots` it draws on an
explicit Agg canvas (no pyplot, no global backend). It draws from compare.json's content (so a
compare.json can be drawn again, and :mod:`.compare` is not imported here). One row per law, in
the campaign's order:

- left: the median RMSE(q) after t_f and its bootstrap interval, on a log axis; the reference's
  median is a dashed line. An infinite median or bound (half the runs could have diverged) is
  drawn at the axis' right edge as a ``>``.
- right: the diverged rate and its Wilson interval, in %.

The reference's label is bold and says so; a law over the equal feedback budget is red, its
label marked ``(over budget)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.typing import RcKeyType

DPI = 130
FLAGGED = "tab:red"
WITHIN = "tab:blue"
REFERENCE = "black"
_RC: dict[RcKeyType, Any] = {"font.size": 9, "axes.titlesize": 10, "axes.titleweight": "bold",
                             "figure.facecolor": "white", "savefig.facecolor": "white"}


def _number(x: object) -> float | None:
    """A compare.json number: ``"inf"`` is inf, null None."""
    if x is None:
        return None
    return float(x) if isinstance(x, (int, float, str)) else None


def _finite(values: list[float | None]) -> list[float]:
    return [v for v in values if v is not None and math.isfinite(v) and v > 0]


def write_compare_figure(report: Mapping[str, Any], path: Path) -> Path:
    """Draw compare.png of a compare.json's content (:meth:`~.compare.Comparison.to_json`) into ``path``."""
    laws: Mapping[str, Mapping[str, Any]] = report["laws"]
    names = list(laws)
    reference = str(report["reference"])
    pct = round(100 * float(report["confidence"]), 3)

    def interval(law: str, key: str) -> tuple[float | None, float | None, float | None]:
        entry = laws[law][key]
        return _number(entry["value"]), _number(entry["low"]), _number(entry["high"])

    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(10.0, 1.0 + 0.45 * len(names)), layout="constrained")
        FigureCanvasAgg(fig)
        left, right = fig.subplots(1, 2, sharey=True, width_ratios=(3, 2))
        ys = list(range(len(names)))[::-1]  # the first law on top
        bounds = _finite([v for law in names for v in interval(law, "rmse_q")])
        lo = min(bounds) / 3 if bounds else 1e-6
        hi = max(bounds) * 3 if bounds else 1.0
        edge = hi / 1.5  # where an infinite value is drawn
        for y, law in zip(ys, names, strict=True):
            flagged = bool(laws[law]["flagged"])
            colour = REFERENCE if law == reference else FLAGGED if flagged else WITHIN
            value, low, high = interval(law, "rmse_q")
            if value is not None and low is not None and high is not None:
                shown = [v if math.isfinite(v) else edge for v in (value, low, high)]
                left.plot([max(shown[1], lo), shown[2]], [y, y], color=colour, lw=2.0, solid_capstyle="butt")
                left.plot([shown[0]], [y], marker="o" if math.isfinite(value) else ">", color=colour, ms=6)
                if not math.isfinite(high):
                    left.plot([edge], [y], marker=">", color=colour, ms=6)
                if not math.isfinite(value):
                    left.text(edge, y + 0.18, "median inf (half diverged)", ha="right", va="bottom", fontsize=7,
                              color=colour)
            rate, low, high = interval(law, "diverged_rate")
            if rate is not None and low is not None and high is not None:
                right.plot([100 * low, 100 * high], [y, y], color=colour, lw=2.0, solid_capstyle="butt")
                right.plot([100 * rate], [y], marker="o", color=colour, ms=6)
        ref_median = interval(reference, "rmse_q")[0]
        if ref_median is not None and math.isfinite(ref_median):
            left.axvline(ref_median, color=REFERENCE, ls="--", lw=0.8)
        left.set_xscale("log")
        left.set_xlim(lo, hi)
        left.set_yticks(ys, [_label(law, reference, bool(laws[law]["flagged"])) for law in names])
        for tick, law in zip(left.get_yticklabels(), names, strict=True):
            tick.set_color(REFERENCE if law == reference else FLAGGED if laws[law]["flagged"] else "black")
            if law == reference:
                tick.set_fontweight("bold")
        left.set_xlabel(f"median RMSE(q) after t_f, rad ({pct:g} % bootstrap CI; diverged = inf)")
        left.grid(True, axis="x", which="both", alpha=0.3)
        right.set_xlim(-2.0, 102.0)
        right.set_xlabel(f"diverged runs, % ({pct:g} % Wilson CI)")
        right.grid(True, axis="x", alpha=0.3)
        left.set_ylim(-0.6, len(names) - 0.4)
        limit = "/".join(f"{float(v):g}" for v in report["torque_limit"])
        fig.suptitle(f"{report['points']} points, the same draws and a {limit} N m torque limit for every law; "
                     f"red: over {reference}'s feedback budget")
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI)
    return path


def _label(law: str, reference: str, flagged: bool) -> str:
    if law == reference:
        return f"{law} (reference)"
    return f"{law} (over budget)" if flagged else law
