"""The paper's Figs. 3-5 from run records (:class:`~ftc_arm_ros.analysis.runs.RunSeries`).

The only module of the package that imports matplotlib. It draws on explicit Agg canvases
(no pyplot, no global backend switch), so it works headless and leaves an interactive
session's backend alone. Build the records with ``series_from_trace`` (core simulation) or
``series_from_bag`` (a recorded run): the figures do not care where a run came from.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.typing import LineStyleType, RcKeyType

from ..core import FloatArray
from ..core.metrics import estimation_metrics, settling_times, tracking_metrics
from .errors import PlotError
from .paper import TABLE3, paper_rows_apply
from .runs import RunSeries

DPI = 150
FIG3_NAME = "fig3_tracking.png"
FIG4_NAME = "fig4_alpha_hat.png"
FIG5_NAME = "fig5_comparison.png"

_RC: dict[RcKeyType, Any] = {
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.titleweight": "bold",
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 9,
    "legend.framealpha": 0.9,
    "figure.titlesize": 13,
    "figure.titleweight": "bold",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.4,
    "savefig.facecolor": "white",
    "figure.facecolor": "white",
}

LineStyle = LineStyleType

# One colour and dash per controller, the same in every figure.
_STYLES: dict[str, tuple[str, LineStyle]] = {
    "ftc": ("#1f77b4", "-"),
    "ctc": ("#d62728", "--"),
    "pid_fc": ("#2ca02c", "-."),
    "mrac_pid": ("#9467bd", (0.0, (1.0, 1.2))),
    "ftsmc_fc": ("#ff7f0e", (0.0, (6.0, 1.5, 1.0, 1.5, 1.0, 1.5))),
    "ftc_rls": ("#17becf", (0.0, (3.0, 1.0))),
}
_SPARE_COLOURS = ("#8c564b", "#e377c2", "#bcbd22", "#7f7f7f", "#393b79")
_SPARE_DASHES: tuple[LineStyle, ...] = ("-", "--", "-.", (0.0, (1.0, 1.2)), (0.0, (4.0, 1.0, 1.0, 1.0)))
_REF_STYLE: dict[str, Any] = {"color": "black", "linestyle": (0.0, (4.0, 2.0)), "linewidth": 1.1, "zorder": 5}
_FAULT_COLOUR = "0.35"


@contextmanager
def _style() -> Iterator[None]:
    with matplotlib.rc_context(_RC):
        yield


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path | str) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with _style():
        fig.savefig(out, dpi=DPI)
    return out


def _styles(runs: Sequence[RunSeries]) -> list[tuple[str, LineStyle]]:
    """A distinct (colour, dash) per run: the controller's own, or a spare one if taken."""
    used: set[str] = set()
    spare = 0
    out: list[tuple[str, LineStyle]] = []
    for run in runs:
        style = _STYLES.get(run.controller)
        if style is None or style[0] in used:
            free = [c for c in _SPARE_COLOURS if c not in used]
            colour = free[0] if free else _SPARE_COLOURS[spare % len(_SPARE_COLOURS)]
            style = (colour, _SPARE_DASHES[spare % len(_SPARE_DASHES)])
            spare += 1
        used.add(style[0])
        out.append(style)
    return out


def _check_runs(runs: Sequence[RunSeries], name: str = "runs") -> list[RunSeries]:
    if isinstance(runs, RunSeries):
        raise PlotError(f"{name}: expected a sequence of RunSeries, got a single RunSeries; pass [run]")
    if isinstance(runs, (str, bytes)) or not isinstance(runs, Sequence):
        raise PlotError(f"{name}: expected a sequence of RunSeries, got {type(runs).__name__}")
    if len(runs) == 0:
        raise PlotError(f"{name}: no run given; expected at least one RunSeries")
    for i, run in enumerate(runs):
        if not isinstance(run, RunSeries):
            raise PlotError(f"{name}[{i}]: expected a RunSeries, got {type(run).__name__}")
    labels = [r.label for r in runs]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        raise PlotError(f"{name}: labels must be distinct for the legend; repeated: {', '.join(map(repr, dup))}")
    joints = sorted({r.joints for r in runs})
    if len(joints) > 1:
        raise PlotError(f"{name}: the runs have different numbers of joints {joints}; "
                        "the figures compare runs of one arm")
    faults = sorted({r.fault_time for r in runs})
    if len(faults) > 1:
        raise PlotError(f"{name}: the runs have different fault_time values {faults}; "
                        "the figures compare runs of one scenario")
    return list(runs)


def _fault_note(run: RunSeries) -> str:
    """'t_f = 4 s, alpha = [0.5, 0.7]' (or 'no fault') for titles."""
    if not run.has_fault:
        return "no fault"
    note = f"fault at $t_f$ = {run.fault_time:g} s"
    if run.alpha_true is not None:
        a = run.alpha_true[-1]
        note += ", $\\alpha$ = [" + ", ".join(f"{v:.3g}" for v in a) + "]"
    return note


def _mark_fault(ax: Axes, run: RunSeries, text: bool = True, at_top: bool = True) -> None:
    """Vertical line at t_f; with ``text``, a label just left of it, at the top or bottom."""
    if not run.has_fault:
        return
    ax.axvline(run.fault_time, color=_FAULT_COLOUR, linestyle=":", linewidth=1.3, zorder=1)
    if text:
        ax.text(run.fault_time, 0.97 if at_top else 0.03, f"fault  \n$t_f$ = {run.fault_time:g} s  ",
                transform=ax.get_xaxis_transform(), ha="right", va="top" if at_top else "bottom",
                fontsize=8.5, color=_FAULT_COLOUR, zorder=6)


def _fault_handle() -> Line2D:
    return Line2D([], [], color=_FAULT_COLOUR, linestyle=":", linewidth=1.3, label="fault time $t_f$")


def _xlim(ax: Axes, runs: Sequence[RunSeries]) -> None:
    ax.set_xlim(min(float(r.t[0]) for r in runs), max(float(r.t[-1]) for r in runs))


PANEL_COLUMNS = 3
"""Joints side by side at most in Figs. 3-5 of an arm of more than 2 joints; more wrap onto
further rows of this many (the sweep's per-joint figures use :func:`joint_grid` too)."""


def joint_grid(joints: int, columns: int = PANEL_COLUMNS) -> tuple[int, int]:
    """(rows, columns) of one panel per joint: a row up to ``columns`` joints, then rows of that many.

    Joint j (from 0) sits at row ``j // columns``, column ``j % columns``.
    """
    cols = min(joints, columns)
    return -(-joints // cols), cols


def _joint_labels(joint_names: Sequence[str] | None, joints: int, word: str) -> list[str]:
    """Each joint's name for the titles: ``joint_names`` when given, else '<word> 1', '<word> 2', ..."""
    if joint_names is None:
        return [f"{word} {j + 1}" for j in range(joints)]
    if isinstance(joint_names, (str, bytes)) or not isinstance(joint_names, Sequence):
        raise PlotError(f"joint_names: expected a sequence of {joints} names, got {type(joint_names).__name__}")
    names = list(joint_names)
    if len(names) != joints or not all(isinstance(x, str) and x for x in names):
        raise PlotError(f"joint_names: expected {joints} non-empty names, one per joint of the runs, "
                        f"got {names!r}")
    return names


def draw_fig3(runs: Sequence[RunSeries], *, joint_names: Sequence[str] | None = None) -> Figure:
    """The Figure :func:`fig3_tracking` saves (not saved: to inspect or embed it)."""
    checked = _check_runs(runs)
    styles = _styles(checked)
    first = checked[0]
    n = first.joints
    titles = _joint_labels(joint_names, n, "Joint")
    blocks, cols = joint_grid(n)
    with _style():
        if blocks == 1:
            fig = _figure(6.0 * cols if n <= 2 else 5.4 * cols, 9.2)
        else:
            fig = _figure(5.4 * cols, 6.6 * blocks + 1.3)
        grid = fig.add_gridspec(3 * blocks, cols, height_ratios=[1.0, 1.0, 0.75] * blocks)
        # panels[j] = (q, qdot, e) of joint j; made row by row, as the paper's 3 x 2 grid always was
        made: dict[tuple[int, int], Axes] = {}
        for b in range(blocks):
            for r in range(3):
                for c in range(cols):
                    if b * cols + c < n:
                        made[(b * cols + c, r)] = fig.add_subplot(grid[3 * b + r, c])
        panels = [[made[(j, r)] for r in range(3)] for j in range(n)]
        for q_ax, qdot_ax, e_ax in panels:
            qdot_ax.sharex(q_ax)
            e_ax.sharex(q_ax)
        rows: tuple[tuple[str, str, str, str], ...] = (
            ("q", "q_d", "$q_{j}$ (rad)", "position"),
            ("qdot", "qdot_d", "$\\dot q_{j}$ (rad/s)", "velocity"),
        )
        for r, (name, ref_name, ylabel, what) in enumerate(rows):
            for j in range(n):
                ax = panels[j][r]
                ax.plot(first.t, getattr(first, ref_name)[:, j], **_REF_STYLE)
                for run, (colour, dash) in zip(checked, styles, strict=True):
                    ax.plot(run.t, getattr(run, name)[:, j], color=colour, linestyle=dash)
                ax.set_ylabel(ylabel.replace("{j}", str(j + 1)))
                ax.set_title(f"{titles[j]} {what}")
                _mark_fault(ax, first, text=(r == 0))
        for j in range(n):
            ax = panels[j][2]
            ax.axhline(0.0, color="black", linewidth=0.8, zorder=1)
            for run, (colour, dash) in zip(checked, styles, strict=True):
                ax.plot(run.t, run.e_q[:, j], color=colour, linestyle=dash)
            ax.set_title(f"{titles[j]} position error")
            ax.set_ylabel(f"$e_{{{j + 1}}} = q_{{{j + 1}}} - q_{{d,{j + 1}}}$ (rad)")
            ax.set_xlabel("t (s)")
            _mark_fault(ax, first, text=False)
            _xlim(ax, checked)
        for r in range(2):
            for j in range(n):
                panels[j][r].tick_params(labelbottom=False)
        handles = [Line2D([], [], **{**_REF_STYLE, "zorder": None}, label="reference $q_d$, $\\dot q_d$")]
        handles += [Line2D([], [], color=col, linestyle=dash, label=run.label)
                    for run, (col, dash) in zip(checked, styles, strict=True)]
        if first.has_fault:
            handles.append(_fault_handle())
        fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 8), frameon=False)
        fig.suptitle(f"Fig. 3 - Joint tracking under actuator loss of effectiveness ({_fault_note(first)})")
        return fig


def fig3_tracking(runs: Sequence[RunSeries], path: Path, *, joint_names: Sequence[str] | None = None) -> Path:
    """Fig. 3: joint positions and velocities of every run against the reference.

    Per joint a column of three panels over t (s): q_i (rad), qdot_i (rad/s) and the position
    error e_i (rad), the fault time marked. The paper's 2-joint arm gives its 3 x 2 grid; an
    arm of more joints has a column per joint up to :data:`PANEL_COLUMNS` (3) and, beyond,
    further bands of three rows (q, qdot, e) for the next three joints (7 joints: 9 rows x 3
    columns, the last band holding joint 7 alone). Panels are titled with ``joint_names``
    (one per joint of the runs) when given, else 'Joint i'. Returns ``path``.
    """
    return _save(draw_fig3(runs, joint_names=joint_names), path)


def _zoom_limits(values: list[FloatArray]) -> tuple[float, float]:
    lo = min(float(np.min(v)) for v in values if v.size)
    hi = max(float(np.max(v)) for v in values if v.size)
    pad = max(0.08 * (hi - lo), 0.02)
    return lo - pad, hi + pad


def fig4_alpha(run: RunSeries, path: Path, band: float = 0.1, *,
               joint_names: Sequence[str] | None = None) -> Path:
    """Fig. 4: the estimate alpha_hat_i of ``run`` against the true alpha_i per actuator.

    The +-``band`` settling band around the true value after the fault is shaded and the
    settling time (core.metrics ``settling_times``) annotated with the MAE over the last 2 s;
    a lower panel zooms on the fault transient. One column per actuator: the paper's two side
    by side; an arm of more joints has up to :data:`PANEL_COLUMNS` (3) columns and, beyond,
    further bands (full run, zoom) for the next three (7 joints: 6 rows x 3 columns).
    Panels are titled with ``joint_names`` (one per joint) when given, else 'Actuator i'.
    Returns ``path``.
    """
    return _save(draw_fig4(run, band, joint_names=joint_names), path)


def draw_fig4(run: RunSeries, band: float = 0.1, *, joint_names: Sequence[str] | None = None) -> Figure:
    """The Figure :func:`fig4_alpha` saves (not saved: to inspect or embed it)."""
    if not isinstance(run, RunSeries):
        raise PlotError(f"run: expected a RunSeries, got {type(run).__name__}")
    if run.alpha_hat is None:
        raise PlotError(f"run: {run.label!r} (controller {run.controller!r}) has no alpha_hat; "
                        "Fig. 4 needs a controller that estimates it, such as 'ftc'")
    try:
        band = float(band)
    except (TypeError, ValueError):
        raise PlotError(f"band: expected a positive number, got {band!r}") from None
    if not (np.isfinite(band) and band > 0.0):
        raise PlotError(f"band: expected a positive number, got {band!r}")
    alpha_hat, truth, t = run.alpha_hat, run.alpha_true, run.t
    fault = run.has_fault
    n = run.joints
    titles = _joint_labels(joint_names, n, "Actuator")
    settle: list[float | None] = [None] * n
    mae: list[float] | None = None
    rel: list[float | None] | None = None
    if truth is not None and fault:
        settle = settling_times(t, alpha_hat, truth, run.fault_time, band)
        em = estimation_metrics(t, alpha_hat, truth, run.fault_time, band=band)
        mae, rel = em.alpha_mae, em.alpha_rel_mae_pct
    colour = _STYLES["ftc"][0] if run.controller not in _STYLES else _STYLES[run.controller][0]
    band_colour = "#2ca02c"
    with _style():
        zoom = fault
        blocks, cols = joint_grid(n)
        per_block = 2 if zoom else 1
        if blocks == 1:
            fig = _figure(6.0 * cols if n <= 2 else 5.4 * cols, 8.0 if zoom else 4.8)
        else:
            fig = _figure(5.4 * cols, (6.4 if zoom else 3.6) * blocks + 1.2)
        grid = fig.add_gridspec(per_block * blocks, cols, height_ratios=([1.0, 0.85] if zoom else [1.0]) * blocks)
        post = t >= run.fault_time - 1e-9 if fault else np.zeros(t.size, dtype=bool)
        end = float(t[-1])
        known = [s for s in settle if s is not None]
        width = min(max(0.5, 2.5 * max(known)) if known else 1.5, end - run.fault_time) if fault else 0.0
        window = (run.fault_time - 0.15 * max(width, 0.2), run.fault_time + max(width, 1e-3))
        for c in range(n):
            row, col = divmod(c, cols)
            top = fig.add_subplot(grid[per_block * row, col])
            panels = [top]
            if zoom:
                panels.append(fig.add_subplot(grid[per_block * row + 1, col]))
            for k, ax in enumerate(panels):
                if truth is not None and fault:
                    ax.fill_between(t[post], truth[post, c] - band, truth[post, c] + band, color=band_colour,
                                    alpha=0.15, linewidth=0, zorder=0)
                if truth is not None:
                    ax.plot(t, truth[:, c], **_REF_STYLE)
                ax.plot(t, alpha_hat[:, c], color=colour, linewidth=1.6, zorder=4)
                _mark_fault(ax, run, text=(k == 0), at_top=False)
                s = settle[c]
                if s is not None and k == 1:
                    ax.axvline(run.fault_time + s, color=band_colour, linestyle="--", linewidth=1.1, zorder=2)
                ax.set_ylabel(f"$\\alpha_{{{c + 1}}}$ (-)")
            top.set_xlim(float(t[0]), end)
            top.set_title(f"{titles[c]}: estimate $\\hat\\alpha_{{{c + 1}}}$ vs true $\\alpha_{{{c + 1}}}$")
            lines = []
            if fault and truth is not None:
                s = settle[c]
                lines.append(f"settling: {s:.3f} s after $t_f$" if s is not None
                             else f"settling: not within $\\pm${band:g} by the end")
                if mae is not None and rel is not None:
                    r = rel[c]  # None: the true alpha is 0 (stuck), no relative error
                    lines.append(f"MAE (last 2 s): {mae[c]:.4f}" + (f" ({r:.1f} %)" if r is not None else ""))
            elif not fault:
                lines.append("no fault in this run")
            else:
                lines.append("true $\\alpha$ not recorded")
            top.text(0.98, 0.96, "\n".join(lines), transform=top.transAxes, ha="right", va="top", fontsize=9,
                     bbox={"boxstyle": "round,pad=0.35", "facecolor": "white", "edgecolor": "0.7"}, zorder=7)
            if zoom:
                ax = panels[1]
                ax.set_xlim(*window)
                sel = (t >= window[0]) & (t <= window[1])
                vals = [alpha_hat[sel, c]]
                if truth is not None:
                    vals.append(truth[sel, c])
                    vals += [truth[sel & post, c] - band, truth[sel & post, c] + band]
                ax.set_ylim(*_zoom_limits(vals))
                ax.set_title(f"{titles[c]}: fault transient (zoom)")
                ax.set_xlabel("t (s)")
                s = settle[c]
                if s is not None:
                    y = ax.get_ylim()
                    ax.annotate(f"settled\n$t_f$ + {s:.3f} s", xy=(run.fault_time + s, y[0] + 0.5 * (y[1] - y[0])),
                                xytext=(8, 0), textcoords="offset points", ha="left", va="center", fontsize=9,
                                color="#1a6e1a")
            else:
                top.set_xlabel("t (s)")
        handles: list[Line2D | Patch] = [Line2D([], [], color=colour, linewidth=1.6,
                                                label="estimate $\\hat\\alpha_i$")]
        if truth is not None:
            handles.append(Line2D([], [], **{**_REF_STYLE, "zorder": None}, label="true $\\alpha_i$"))
            if fault:
                handles.append(Patch(color=band_colour, alpha=0.15, label=f"$\\pm${band:g} settling band"))
                handles.append(Line2D([], [], color=band_colour, linestyle="--", linewidth=1.1,
                                      label="settling time"))
        if fault:
            handles.append(_fault_handle())
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False)
        fig.suptitle(f"Fig. 4 - Estimated actuator effectiveness, {run.label}: {_fault_note(run)}")
        return fig


def _post_fault_rmse(run: RunSeries) -> float:
    return tracking_metrics(run.t, run.q, run.q_d, run.qdot, run.qdot_d, run.fault_time).rmse_q


def _positive_floor(values: list[FloatArray]) -> float:
    """A lower y limit for |e| on a log axis: the 2nd percentile of the positive values.

    The downward spikes at the zero crossings would otherwise squash the plot.
    """
    pos = np.concatenate([v[v > 0] for v in values])
    if pos.size == 0:
        return 1e-12
    return float(10.0 ** np.floor(np.log10(max(np.percentile(pos, 2.0), 1e-15))))


def _rmse_bars(ax: Axes, runs: list[RunSeries], styles: list[tuple[str, LineStyle]], rmse: list[float],
               first: RunSeries) -> None:
    """Horizontal RMSE(q) bars, one group per run, top to bottom in run order.

    Each group: ours, and the paper's Table 3 value (hatched) when the controller has one and
    the arm has the paper's 2 joints (as the tables: its rows belong to its arm only); log
    axis, values written beside the bars.
    """
    own_arm = paper_rows_apply(first.joints)
    paper = [TABLE3[r.controller].rmse_q if own_arm and r.controller in TABLE3 else None for r in runs]
    has_paper = any(p is not None for p in paper)
    y = -np.arange(len(runs), dtype=float)
    height = 0.38 if has_paper else 0.6
    ours_y = y + height / 2 if has_paper else y
    ax.barh(ours_y, rmse, height=height, color=[s[0] for s in styles], edgecolor="black", linewidth=0.6, zorder=3)
    for yi, v in zip(ours_y, rmse, strict=True):
        ax.annotate(f"{v:.2g}", (v, yi), xytext=(3, 0), textcoords="offset points", ha="left", va="center",
                    fontsize=8.5)
    if has_paper:
        for yi, p, (colour, _) in zip(y - height / 2, paper, styles, strict=True):
            if p is None:
                continue
            ax.barh(yi, p, height=height, facecolor="white", edgecolor=colour, hatch="///", linewidth=1.2, zorder=3)
            ax.annotate(f"{p:.2g}", (p, yi), xytext=(3, 0), textcoords="offset points", ha="left", va="center",
                        fontsize=8.5, color="0.35")
    ax.set_xscale("log")
    values = [v for v in rmse if v > 0] + [p for p in paper if p is not None and p > 0]
    if values:
        ax.set_xlim(10.0 ** np.floor(np.log10(min(values)) - 0.5), 10.0 ** (np.log10(max(values)) + 1.0))
    ax.set_yticks(y, [r.label for r in runs])
    ax.set_ylim(float(y[-1]) - 0.7, 0.7 + (0.55 if has_paper else 0.0))
    ax.grid(axis="y", visible=False)
    window = f"t $\\geq$ {first.fault_time:g} s" if first.has_fault else "the whole run"
    ax.set_xlabel("RMSE(q) (rad, log scale)")
    ax.set_title(f"RMSE(q) over {window}")
    if has_paper:
        ax.legend(handles=[Patch(facecolor="0.55", edgecolor="black", label="this package"),
                           Patch(facecolor="white", edgecolor="0.3", hatch="///", label="paper, Table 3")],
                  loc="upper right", ncol=2, fontsize=8.5)


def draw_fig5(runs: Sequence[RunSeries], *, joint_names: Sequence[str] | None = None) -> Figure:
    """The Figure :func:`fig5_comparison` saves (not saved: to inspect or embed it)."""
    checked = _check_runs(runs)
    styles = _styles(checked)
    first = checked[0]
    n = first.joints
    titles = _joint_labels(joint_names, n, "Joint")
    rmse = [_post_fault_rmse(r) for r in checked]
    rows, cols = joint_grid(n, 1 if n <= 2 else PANEL_COLUMNS)
    with _style():
        fig = _figure(13.0, 7.4) if n <= 2 else _figure(4.6 * cols + 4.6, max(6.0, 3.0 * rows + 1.6))
        grid = fig.add_gridspec(rows, cols + 1, width_ratios=[2.5, 1.0] if cols == 1 else [1.0] * (cols + 1))
        err_axes = [fig.add_subplot(grid[0, 0])]
        err_axes += [fig.add_subplot(grid[j // cols, j % cols], sharex=err_axes[0]) for j in range(1, n)]
        errs = [np.abs(r.e_q) for r in checked]
        floor = _positive_floor([e.ravel() for e in errs])
        top = max(float(np.max(e)) for e in errs)
        for c, ax in enumerate(err_axes):
            for run, err, (colour, dash) in zip(checked, errs, styles, strict=True):
                ax.plot(run.t, np.maximum(err[:, c], floor), color=colour, linestyle=dash, linewidth=1.1)
            ax.set_yscale("log")
            ax.set_ylim(floor, 10.0 ** np.ceil(np.log10(max(top, floor * 10.0)) + 0.3))
            ax.set_ylabel(f"$|q_{{{c + 1}}} - q_{{d,{c + 1}}}|$ (rad)")
            ax.set_title(f"{titles[c]} position error")
            _mark_fault(ax, first, text=(c == 0))
            _xlim(ax, checked)
            if c + cols < n:  # a panel below it in the same column carries the time axis
                ax.tick_params(labelbottom=False)
            else:
                ax.set_xlabel("t (s)")

        _rmse_bars(fig.add_subplot(grid[:, cols]), checked, styles, rmse, first)

        handles: list[Line2D] = [Line2D([], [], color=col, linestyle=dash, label=run.label)
                                 for run, (col, dash) in zip(checked, styles, strict=True)]
        if first.has_fault:
            handles.append(_fault_handle())
        fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 8), frameon=False)
        fig.suptitle(f"Fig. 5 - Tracking error of the compared methods ({_fault_note(first)})")
        return fig


def fig5_comparison(runs: Sequence[RunSeries], path: Path, *, joint_names: Sequence[str] | None = None) -> Path:
    """Fig. 5: tracking of every method compared.

    |q_i - q_d,i| per joint on a log scale for every run, and a bar chart of the post-fault
    RMSE(q) per method beside the paper's Table 3 value where it has one (on a 2-joint arm
    only). The paper's two joints are stacked beside the bars; an arm of more joints has its
    panels in rows of up to :data:`PANEL_COLUMNS` (3), the bars in a column at the right
    (7 joints: 3 rows x 3 columns). Panels are titled with ``joint_names`` (one per joint)
    when given, else 'Joint i'. Returns ``path``.
    """
    return _save(draw_fig5(runs, joint_names=joint_names), path)


def _fig4_names(runs: Sequence[RunSeries], every: bool) -> list[tuple[RunSeries, str]]:
    """The runs with an alpha_hat and their Fig. 4 files.

    The first is :data:`FIG4_NAME`; with ``every``, each further one is
    ``fig4_alpha_hat_<controller>.png`` (``_2``, ``_3``, ... when a controller repeats).
    """
    estimating = [r for r in runs if r.alpha_hat is not None]
    out: list[tuple[RunSeries, str]] = []
    used: set[str] = set()
    for k, run in enumerate(estimating if every else estimating[:1]):
        stem = FIG4_NAME.removesuffix(".png")
        if k:
            stem += "_" + (re.sub(r"[^A-Za-z0-9_.-]+", "_", run.controller).strip("._") or "run")
        name, i = f"{stem}.png", 1
        while name in used:
            i += 1
            name = f"{stem}_{i}.png"
        used.add(name)
        out.append((run, name))
    return out


def check_out_dir(out_dir: Path | str) -> Path:
    """``out_dir`` as a Path; :class:`PlotError` if it exists and is not a directory."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise PlotError(f"out_dir: {out} exists and is not a directory")
    return out


def write_figures(runs: Sequence[RunSeries], out_dir: Path, *, joint_names: Sequence[str] | None = None,
                  every_estimate: bool = False) -> list[Path]:
    """Write Figs. 3-5 into ``out_dir`` (created if needed) as PNGs at about 150 dpi.

    ``fig3_tracking.png`` and ``fig5_comparison.png`` show every run;
    ``fig4_alpha_hat.png`` shows the first run with an alpha_hat (skipped, not an error,
    when no run estimates it, e.g. a ctc-only run); with ``every_estimate``, every further
    run with one gets its own, ``fig4_alpha_hat_<controller>.png``. ``joint_names`` (one per
    joint of the runs) title the panels. Returns the paths written: Fig. 3, the Fig. 4s, Fig. 5.
    """
    checked = _check_runs(runs)
    _joint_labels(joint_names, checked[0].joints, "Joint")  # refused before anything is drawn
    out = check_out_dir(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [fig3_tracking(checked, out / FIG3_NAME, joint_names=joint_names)]
    for run, name in _fig4_names(checked, every_estimate):
        written.append(fig4_alpha(run, out / name, joint_names=joint_names))
    written.append(fig5_comparison(checked, out / FIG5_NAME, joint_names=joint_names))
    return written
