"""Figures of a sweep: heat maps over a two-parameter grid and per-controller distributions.

The only module of :mod:`ftc_arm_ros.sweep` that imports matplotlib; like
:mod:`ftc_arm_ros.analysis.plots` it draws on explicit Agg canvases (no pyplot, no global backend).

- ``heatmap_<metric>_<controller>.png`` (and ``heatmap_<metric>.png``, the controllers side by
  side), when the grid has exactly two parameters with more than one value: each cell is the
  median over the cell's completed runs (its random samples); every controller of a metric uses
  the same colour scale (logarithmic when it spans 30x or more). A list value (e.g. alpha_fault
  [0.5, 0.7]) is an axis label, in the grid's order; a cell without a completed run is grey,
  marked with its diverged count.
- ``distribution_<metric>.png`` for rmse_q, peak_q, alpha_settling_s and detection_delay_s (one
  panel per joint of the campaign's arm, titled with its number and URDF name: a row of them up
  to three joints, a grid of three columns beyond): a box plot per controller of the completed
  runs that have the value (a detector's metric: of those that had a detector; no
  detection_delay_s figure when no run had one, e.g. a URDF arm's campaign).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Colormap, LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.typing import RcKeyType

from ..analysis.plots import joint_grid
from ..core.config import scenario_from_mapping
from ..core.errors import ConfigError
from .campaign import Campaign, grid_axes
from .results import (
    DETECTION_METRICS,
    LIST_METRICS,
    STATUS_COMPLETED,
    STATUS_DIVERGED,
    ControllerColumns,
    key_columns,
)

DPI = 130
HEATMAP_METRICS = ("rmse_q", "peak_q", "ss_mae_q")
DISTRIBUTION_METRICS = ("rmse_q", "peak_q", "alpha_settling_s", "detection_delay_s")
"""The metrics with a distribution figure: a panel for a scalar, one per joint for a per-joint list."""
LABELS = {
    "rmse_q": "RMSE(q) after t_f, rad",
    "peak_q": "Peak |e_q| after t_f, rad",
    "ss_mae_q": "SS MAE(q), rad",
}
JOINT_LABELS = {
    "alpha_settling_s": "alpha_hat_{j} settling time after t_f, s",
    "detection_delay_s": "actuator {j} fault detected after its onset, s",
}
"""The axis labels of a per-joint metric's panels, ``{j}`` the joint's number (from 1)."""
ANNOTATE_CELLS = 144
"""Cells up to which each heat-map cell shows its value."""
_RC: dict[RcKeyType, Any] = {"font.size": 9, "axes.titlesize": 10, "axes.titleweight": "bold",
                       "figure.facecolor": "white", "savefig.facecolor": "white"}

FloatArray = np.ndarray[Any, np.dtype[np.float64]]


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def label(value: Any) -> str:
    """A grid value as an axis label: numbers with %g, a list as [a, b]."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(label(v) for v in value) + "]"
    return str(value)


def column_label(key: str, j: int | None = None) -> str:
    """The axis label of a metric (``j``: the joint's number, from 1, of a per-joint one)."""
    if j is None:
        return LABELS.get(key, key)
    return JOINT_LABELS[key].format(j=j) if key in JOINT_LABELS else f"{key}_{j}"


def joint_names(campaign: Campaign) -> tuple[str, ...] | None:
    """The base arm's joint names (its URDF's, or the paper arm's), None if it no longer loads (a URDF moved)."""
    try:
        names = scenario_from_mapping(campaign.base, "base", ros_typed=True).joint_names
    except ConfigError:
        return None
    return tuple(names) if len(names) == campaign.joints else None


def _detected(campaign: Campaign, data: Mapping[str, ControllerColumns]) -> bool:
    """Some completed run had a fault detector (a URDF arm's runs have none)."""
    return any(bool(data[c].judged().any()) for c in campaign.controllers if c in data)


def write_figures(campaign: Campaign, data: Mapping[str, ControllerColumns], out: Path) -> list[Path]:
    """Every figure the campaign's shape allows, into ``out``; returns their paths."""
    written: list[Path] = []
    names = joint_names(campaign)
    detected = _detected(campaign, data)
    with matplotlib.rc_context(_RC):
        if len(grid_axes(campaign)) == 2:
            for metric in HEATMAP_METRICS:
                written.extend(_heatmaps(campaign, data, metric, out))
        for key in DISTRIBUTION_METRICS:
            if key in DETECTION_METRICS and not detected:
                continue
            written.append(_distribution(campaign, data, key, names, out))
    return written


def _cells(campaign: Campaign, cols: ControllerColumns, metric: str) -> tuple[FloatArray, np.ndarray[Any, Any]]:
    """Per cell of the two varied grid parameters: the median of the metric and the diverged count."""
    (p1, v1), (p2, v2) = grid_axes(campaign)
    names = [p for p, _ in campaign.grid]
    sizes = [len(v) for _, v in campaign.grid]
    strides = [int(np.prod(sizes[k + 1:])) for k in range(len(sizes))]
    grid = np.frombuffer(cols.points, dtype=np.int64) // campaign.samples
    k1, k2 = names.index(p1), names.index(p2)
    cell = (grid // strides[k1]) % sizes[k1] * len(v2) + (grid // strides[k2]) % sizes[k2]
    status = np.frombuffer(cols.status, dtype=np.int8)
    values = np.frombuffer(cols.metrics[metric], dtype=np.float64)
    ok = (status == STATUS_COMPLETED) & ~np.isnan(values)
    n = len(v1) * len(v2)
    medians = np.full(n, np.nan)
    order = np.argsort(cell[ok], kind="stable")
    kept_cells, kept_values = cell[ok][order], values[ok][order]
    bounds = np.searchsorted(kept_cells, np.arange(n + 1))
    for c in range(n):
        if bounds[c + 1] > bounds[c]:
            medians[c] = float(np.median(kept_values[bounds[c]:bounds[c + 1]]))
    diverged = np.bincount(cell[status == STATUS_DIVERGED], minlength=n)
    return medians.reshape(len(v1), len(v2)), diverged.reshape(len(v1), len(v2))


def _colormap() -> Colormap:
    return matplotlib.colormaps["viridis"].with_extremes(bad="0.82")


LOG_SCALE_RATIO = 30.0
"""A heat map's colours are logarithmic when its largest value is this many times its smallest (> 0)."""


def _norm(vmin: float, vmax: float) -> Normalize:
    if vmin > 0 and vmax / vmin >= LOG_SCALE_RATIO:
        return LogNorm(vmin=vmin, vmax=vmax)
    return Normalize(vmin=vmin, vmax=vmax)


def _draw_heatmap(ax: Axes, campaign: Campaign, medians: FloatArray, diverged: np.ndarray[Any, Any],
                  norm: Normalize, title: str) -> Any:
    (p1, v1), (p2, v2) = grid_axes(campaign)
    image = ax.imshow(np.ma.masked_invalid(medians), origin="lower", aspect="auto", cmap=_colormap(),
                      norm=norm, interpolation="nearest")
    ax.set_xticks(range(len(v2)), [label(v) for v in v2], rotation=30 if len(v2) > 6 else 0)
    ax.set_yticks(range(len(v1)), [label(v) for v in v1])
    ax.set_xlabel(p2)
    ax.set_ylabel(p1)
    ax.set_title(title)
    if medians.size <= ANNOTATE_CELLS:
        for i in range(medians.shape[0]):
            for j in range(medians.shape[1]):
                m, d = medians[i, j], int(diverged[i, j])
                text = (f"{m:.3g}" if np.isfinite(m) else "") + (f"\n{d} div." if d else "")
                if text:
                    colour = "white" if np.isfinite(m) and float(norm(m)) < 0.5 else "black"
                    ax.text(j, i, text, ha="center", va="center", fontsize=7, color=colour)
    return image


def _heatmaps(campaign: Campaign, data: Mapping[str, ControllerColumns], metric: str, out: Path) -> list[Path]:
    cells = {c: _cells(campaign, data[c], metric) for c in campaign.controllers if c in data}
    finite = [m[np.isfinite(m)] for m, _ in cells.values()]
    every = np.concatenate(finite) if finite else np.array([])
    vmin, vmax = (float(every.min()), float(every.max())) if every.size else (0.0, 1.0)
    if vmax <= vmin:
        vmax = vmin + (abs(vmin) * 1e-6 or 1e-12)
    norm = _norm(vmin, vmax)
    note = f" (median of {campaign.samples} samples)" if campaign.samples > 1 else ""
    written = []
    for controller, (medians, diverged) in cells.items():
        fig = _figure(6.0, 4.6)
        ax = fig.add_subplot()
        image = _draw_heatmap(ax, campaign, medians, diverged, norm, f"{controller}: {metric}{note}")
        fig.colorbar(image, ax=ax, label=LABELS.get(metric, metric))
        written.append(_save(fig, out / f"heatmap_{metric}_{controller}.png"))
    if len(cells) > 1:
        fig = _figure(4.8 * len(cells) + 1.0, 4.6)
        axes = fig.subplots(1, len(cells), squeeze=False)[0]
        image = None
        for ax, (controller, (medians, diverged)) in zip(axes, cells.items(), strict=True):
            image = _draw_heatmap(ax, campaign, medians, diverged, norm, controller)
        fig.colorbar(image, ax=list(axes), label=LABELS.get(metric, metric))
        fig.suptitle(f"{metric}{note}, one colour scale")
        written.append(_save(fig, out / f"heatmap_{metric}.png"))
    return written


def _distribution(campaign: Campaign, data: Mapping[str, ControllerColumns], key: str,
                  names: Sequence[str] | None, out: Path) -> Path:
    controllers = [c for c in campaign.controllers if c in data]
    joints = campaign.joints
    columns = key_columns(key, joints)
    per_joint = key in LIST_METRICS
    rows, width = joint_grid(len(columns))
    fig = _figure(max(4.0, 1.2 * len(controllers) + 2.0) * width, 4.0 * rows)
    grid = fig.subplots(rows, width, squeeze=False)
    axes = [ax for row in grid for ax in row]
    for ax in axes[len(columns):]:
        ax.remove()
    for j, (ax, column) in enumerate(zip(axes, columns, strict=False), start=1):
        series, ticks = [], []
        for controller in controllers:
            cols = data[controller]
            values = cols.statistic_values(column, joints)
            have = values[~np.isnan(values)]
            status = np.frombuffer(cols.status, dtype=np.int8)
            failed = int(np.count_nonzero(status == STATUS_DIVERGED))
            extra = [f"n={have.size}"]
            if values.size - have.size:
                extra.append(f"{values.size - have.size} none")
            if failed:
                extra.append(f"{failed} div.")
            series.append(have if have.size else np.array([np.nan]))
            ticks.append(f"{controller}\n" + ", ".join(extra))
        ax.boxplot(series, tick_labels=ticks, whis=(5.0, 95.0), showfliers=True)
        positive = [s[np.isfinite(s)] for s in series]
        flat = np.concatenate(positive) if positive else np.array([])
        flat = flat[flat > 0]
        if flat.size and flat.max() / flat.min() > 100:
            ax.set_yscale("log")
        ax.set_ylabel(column_label(key, j if per_joint else None))
        if per_joint:
            ax.set_title(f"joint {j}: {names[j - 1]}" if names is not None else f"joint {j}")
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(f"{key} per controller (whiskers: 5th-95th percentile)")
    return _save(fig, out / f"distribution_{key}.png")
