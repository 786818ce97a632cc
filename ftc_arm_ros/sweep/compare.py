"""``ftc_arm compare``: control laws side by side on the same random draws, with intervals (docs/comparison.md).

A campaign already runs every point (grid combination x random sample) once per law with the
same drawn values; this module adds what makes the side-by-side fair and readable:

- **one applied-torque limit for every law** (:func:`check_torque_limit`), refused otherwise,
  since an unsaturated law can win by asking for torque no actuator has;
- **the equal feedback budget** (:func:`budget_flags`): each law's declared linear feedback
  (:func:`~ftc_arm_ros.core.registry.effective_gains`) against the reference law's, flagged
  where it exceeds it by more than a tolerance, since stiffer feedback tracks better by itself;
- **intervals**: Wilson for rates (:func:`wilson`), a seeded percentile bootstrap for medians
  (:func:`bootstrap_median`), and a paired comparison on the same points (:func:`paired`).
  A diverged run counts as +inf, so a law that fails often cannot look good by its survivors.

Pure numpy: the figure is :mod:`.compare_plots`, imported only when drawn.
"""

from __future__ import annotations

import math
import sys
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from statistics import NormalDist
from typing import Any, TextIO

import numpy as np

from ..core.config import Scenario, scenario_from_mapping
from ..core.errors import ConfigError
from ..core.lawplugin import EffectiveGains, PluginError
from ..core.registry import effective_gains
from .campaign import Campaign, CompareSpec, base_value, run_document
from .errors import SweepError
from .results import RESULTS_CSV, STATUS_COMPLETED, STATUS_DIVERGED, ControllerColumns, read_results, write_json
from .runner import Engine, SweepResult, run_sweep

FORMAT = 1
"""Version of compare.json."""
COMPARE_JSON = "compare.json"
COMPARE_MD = "compare.md"
COMPARE_PNG = "compare.png"
FIGURES = ("stiffness", "damping", "integral")
"""The :class:`EffectiveGains` figures the budget covers."""
UNITS = {"stiffness": "N m/rad", "damping": "N m s/rad", "integral": "N m/(rad s)"}
LIMIT_PATHS = ("arm_plant.torque_limit", "ftc_controller.torque_limit")
CLIPPING_LAWS = "ftc, ftc_rls, ftc_i, ctc_i, mrac_pid and any other law that reads ftc_controller.torque_limit"
"""Who clips its own command to ftc_controller.torque_limit: the package's laws that do (docs/interfaces.md), and
a plugin may (its LawPlugin does not say, so the rule holds the limit equal for every law)."""
BOOTSTRAP_CELLS = 2_000_000
"""Resampled values held at once (resamples x sample size): a large campaign is bootstrapped in chunks."""

FloatArray = np.ndarray[Any, np.dtype[np.float64]]


class CompareError(SweepError):
    """A comparison is refused before any run: the torque limit, or a law's gains cannot be had."""


# --- statistics ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Interval:
    """A point estimate and its confidence interval; ``value`` None when there is no data.

    Bounds may be ``inf`` (a median over runs of which at least half could have diverged).
    """

    value: float | None
    low: float | None
    high: float | None
    n: int
    """How many values (runs, points, trials) it is over."""

    def to_json(self) -> dict[str, Any]:
        """The interval with infinite numbers as the strings ``"inf"`` (JSON has no infinity)."""
        return {"value": _json_number(self.value), "low": _json_number(self.low), "high": _json_number(self.high),
                "n": self.n}


def _json_number(x: float | None) -> float | str | None:
    if x is None or math.isnan(x):
        return None
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return float(x)


def z_score(confidence: float) -> float:
    """The two-sided standard normal quantile of ``confidence`` (1.95996... for 0.95)."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: {confidence!r}; expected a number between 0 and 1")
    return NormalDist().inv_cdf(0.5 + confidence / 2.0)


def wilson(successes: int, trials: int, confidence: float = 0.95) -> Interval:
    """The Wilson score interval of a rate: unlike the normal one, right at 0 and n successes.

    0 of 10 at 95 % gives [0, 0.2775]; no trials give [0, 1] (the rate is unknown, ``value`` None).
    """
    if trials < 0 or not 0 <= successes <= max(trials, 0):
        raise ValueError(f"wilson: {successes} successes of {trials} trials; expected 0 <= successes <= trials")
    if trials == 0:
        return Interval(None, 0.0, 1.0, 0)
    z = z_score(confidence)
    n, p = float(trials), successes / trials
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return Interval(p, low, high, trials)


def stream(seed: int, label: str) -> np.random.Generator:
    """The bootstrap's random stream of one statistic: from the seed and its label (``law:metric``).

    Each statistic has its own, so adding a law to a campaign leaves the others' intervals as they were.
    """
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, zlib.crc32(label.encode("utf-8"))])))


def bootstrap_median(values: Sequence[float] | FloatArray, confidence: float = 0.95, resamples: int = 2000,
                     rng: np.random.Generator | None = None) -> Interval:
    """The median and its percentile-bootstrap interval (``resamples`` draws with replacement).

    ``+inf`` values (diverged runs) take part like any other: the median is inf once half the
    values are. The bounds are order statistics of the resampled medians (numpy's ``lower`` and
    ``higher`` quantiles), which interpolation between two infinities would make NaN. ``rng``:
    the stream (default: seed 0), so the interval is the same on every call.
    """
    data = np.asarray(values, dtype=np.float64)
    if np.isnan(data).any():
        raise ValueError("bootstrap_median: NaN among the values; leave the runs without a value out")
    n = int(data.size)
    if n == 0:
        return Interval(None, None, None, 0)
    if resamples < 1:
        raise ValueError(f"bootstrap_median: resamples {resamples}; expected at least 1")
    generator = rng if rng is not None else np.random.default_rng(0)
    medians = np.empty(resamples, dtype=np.float64)
    chunk = max(1, BOOTSTRAP_CELLS // n)
    for start in range(0, resamples, chunk):
        rows = min(chunk, resamples - start)
        picks = generator.integers(0, n, size=(rows, n))
        with np.errstate(invalid="ignore"):
            medians[start:start + rows] = np.median(data[picks], axis=1)
    alpha = 1.0 - confidence
    low = float(np.quantile(medians, alpha / 2.0, method="lower"))
    high = float(np.quantile(medians, 1.0 - alpha / 2.0, method="higher"))
    with np.errstate(invalid="ignore"):
        centre = float(np.median(data))
    return Interval(centre, low, high, n)


@dataclass(frozen=True)
class Paired:
    """A law against the reference on the points where both ran (the same draws)."""

    points: int
    """Points in the comparison: both ran and not both diverged."""
    both_diverged: int
    """Points left out because both diverged (nothing to compare)."""
    ratio: Interval
    """Median over points of rmse_q(law) / rmse_q(reference): inf where only the law diverged, 0 where only the
    reference did."""
    wins: int
    win_rate: Interval
    """The share of points where the law's rmse_q is below the reference's (a survivor beats a diverged run)."""

    def to_json(self) -> dict[str, Any]:
        """As compare.json writes it."""
        return {"points": self.points, "both_diverged": self.both_diverged, "ratio": self.ratio.to_json(),
                "wins": self.wins, "win_rate": self.win_rate.to_json()}


def paired(law: Sequence[float] | FloatArray, reference: Sequence[float] | FloatArray, confidence: float = 0.95,
           resamples: int = 2000, rng: np.random.Generator | None = None) -> Paired:
    """Compare two laws point by point: ``law[i]`` and ``reference[i]`` are rmse_q at the same point.

    ``inf``: the run diverged; NaN: no run there (refused, or not run yet), so the point is left out.
    The ratio's interval resamples points (pairs), keeping the common random numbers paired.
    """
    a, b = np.asarray(law, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"paired: {a.size} values of the law, {b.size} of the reference; expected one each per point")
    ran = ~np.isnan(a) & ~np.isnan(b)
    both = ran & np.isinf(a) & np.isinf(b)
    use = ran & ~both
    x, y = a[use], b[use]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = x / y  # finite / inf = 0, inf / finite = inf, x / 0 = inf
    ratio[(x == 0) & (y == 0)] = 1.0
    wins = int(np.count_nonzero(x < y))
    return Paired(int(x.size), int(np.count_nonzero(both)), bootstrap_median(ratio, confidence, resamples, rng),
                  wins, wilson(wins, int(x.size), confidence))


# --- the equal feedback budget -------------------------------------------------------------------


@dataclass(frozen=True)
class BudgetFlag:
    """A figure of a law's linear feedback above the reference's by more than the tolerance, on one joint."""

    figure: str
    """stiffness, damping or integral."""
    joint: int
    """From 1."""
    value: float
    reference: float

    @property
    def factor(self) -> float:
        """The law's value over the reference's (inf where the reference has none)."""
        return self.value / self.reference if self.reference > 0 else math.inf

    def text(self) -> str:
        """E.g. ``stiffness x251 on joint 1``, or ``integral 5e+04 on joint 1 where the reference has 0``."""
        if self.reference > 0:
            return f"{self.figure} x{self.factor:.3g} on joint {self.joint}"
        return f"{self.figure} {self.value:.4g} on joint {self.joint} where the reference has 0"

    def to_json(self) -> dict[str, Any]:
        """As compare.json writes it."""
        return {"figure": self.figure, "joint": self.joint, "value": self.value, "reference": self.reference,
                "factor": _json_number(self.factor), "text": self.text()}


def flag_summary(flags: Sequence[BudgetFlag]) -> str:
    """The flags in a table cell, by figure: ``stiffness x251 on joint 1, x26 on joint 2; integral ...``."""
    parts: list[str] = []
    for figure in FIGURES:
        mine = [f for f in flags if f.figure == figure]
        scaled = [f"x{f.factor:.3g} on joint {f.joint}" for f in mine if f.reference > 0]
        absent = [f"{f.value:.4g} on joint {f.joint}" for f in mine if not f.reference > 0]
        if scaled:
            parts.append(f"{figure} " + ", ".join(scaled))
        if absent:
            parts.append(f"{figure} " + ", ".join(absent) + " where the reference has 0")
    return "; ".join(parts)


def budget_flags(gains: EffectiveGains, reference: EffectiveGains, tolerance: float = 0.1) -> tuple[BudgetFlag, ...]:
    """Where ``gains`` exceed ``reference`` by more than ``tolerance`` (0.1: 10 %), figure by figure, joint by joint.

    A figure the reference has none of (0) is exceeded by any positive value: an integral where
    the reference has no integral is more feedback, not the same.
    """
    if tolerance < 0:
        raise ValueError(f"tolerance: {tolerance!r}; expected a number >= 0")
    flags: list[BudgetFlag] = []
    for figure in FIGURES:
        ours, theirs = getattr(gains, figure), getattr(reference, figure)
        if len(ours) != len(theirs):
            raise ValueError(f"budget_flags: {figure} has {len(ours)} joints, the reference's {len(theirs)}")
        for j, (v, r) in enumerate(zip(ours, theirs, strict=True), start=1):
            if v > r * (1.0 + tolerance) and v > 0:
                flags.append(BudgetFlag(figure, j, float(v), float(r)))
    return tuple(flags)


# --- the campaign's common settings and the torque limit rule -------------------------------------


def constant_values(campaign: Campaign) -> dict[str, Any]:
    """The grid entries with a single value: settings every run shares, as if the base file had them."""
    return {path: values[0] for path, values in campaign.grid if len(values) == 1}


def varied_paths(campaign: Campaign) -> dict[str, str]:
    """The parameters that differ between runs, and how (``grid (3 values)``, ``random (uniform)``)."""
    out = {path: f"grid ({len(values)} values)" for path, values in campaign.grid if len(values) > 1}
    if campaign.random is not None:
        out.update({path: f"random ({dist.kind})" for path, dist in campaign.random.parameters})
    return out


def common_scenario(campaign: Campaign, controller: str) -> Scenario:
    """The scenario every run of ``controller`` starts from: the base file and the single-valued grid entries."""
    document = run_document(campaign.base, constant_values(campaign), controller)
    try:
        return scenario_from_mapping(document, "the campaign's base", ros_typed=True)
    except ConfigError as exc:
        raise CompareError(f"the base with the single-valued grid entries is refused: {exc}") from None


def _show(values: Sequence[float]) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def check_torque_limit(campaign: Campaign) -> tuple[float, ...]:
    """The applied-torque limit every law runs under, or :class:`CompareError` saying what to set.

    ``arm_plant.torque_limit`` must be > 0 on every joint and the same in every run (the base
    file's, or one grid value); ``ftc_controller.torque_limit`` equal to it or all 0, so the
    laws that clip their own command clip to the limit the others meet in the plant.
    """
    varied = varied_paths(campaign)
    for path in LIMIT_PATHS:
        if path in varied:
            raise CompareError(f"{path} is varied by the campaign's {varied[path]}; a comparison runs every law "
                               "under one applied-torque limit: give it one value (in the base file, or grid: "
                               f"{path}: [[60.0, 30.0]])")
    scenario = common_scenario(campaign, campaign.controllers[0])
    plant, law = tuple(scenario.plant.torque_limit), tuple(scenario.controller.torque_limit)
    example = ", ".join(["60.0", "30.0", *(["30.0"] * max(0, len(plant) - 2))][:len(plant)])
    unset = [j for j, v in enumerate(plant, start=1) if not v > 0]
    if unset:
        shown = _show(plant) if base_value(campaign.base, LIMIT_PATHS[0]) is not None or LIMIT_PATHS[0] in \
            constant_values(campaign) else f"unset ({_show(plant)})"
        raise CompareError(f"arm_plant.torque_limit is {shown}, no limit on joint "
                           f"{', '.join(map(str, unset))}; a comparison needs an applied-torque limit > 0 on every "
                           "joint, the same for every law (an unsaturated law can win with torque no actuator "
                           f"has): set it in the base file or as one grid value, e.g. grid: "
                           f"arm_plant.torque_limit: [[{example}]]")
    if law != plant and any(v != 0 for v in law):
        raise CompareError(f"ftc_controller.torque_limit is {_show(law)} and arm_plant.torque_limit {_show(plant)}: "
                           f"the laws that clip their own command ({CLIPPING_LAWS}) would work to another limit "
                           f"than the others meet; set ftc_controller.torque_limit to {_show(plant)} (or to all 0)")
    return plant


def law_gains(campaign: Campaign) -> dict[str, EffectiveGains]:
    """Each law's declared linear feedback with the campaign's common settings, M_ii at the initial q."""
    out: dict[str, EffectiveGains] = {}
    for law in campaign.controllers:
        scenario = common_scenario(campaign, law)
        try:
            out[law] = effective_gains(law, scenario.controller, scenario.plant.initial_state[:scenario.joints])
        except PluginError as exc:
            raise CompareError(f"the equal-budget check needs each law's gains: {exc}") from None
    return out


def compare_spec(campaign: Campaign) -> CompareSpec:
    """The campaign's ``compare:`` block, or the defaults (the first controller is the reference)."""
    return campaign.compare if campaign.compare is not None else CompareSpec(reference=campaign.controllers[0])


# --- the comparison ------------------------------------------------------------------------------


@dataclass(frozen=True)
class LawComparison:
    """One law's row of the comparison."""

    law: str
    runs: int
    """Runs that ran: completed + diverged (refused ones are not the law's failures, and are left out)."""
    diverged: int
    refused: int
    diverged_rate: Interval
    rmse_q: Interval
    """Median over its runs of rmse_q (rad), a diverged run as inf."""
    peak_q: Interval
    paired: Paired | None
    """Against the reference; None for the reference itself."""
    gains: EffectiveGains
    flags: tuple[BudgetFlag, ...]

    def to_json(self) -> dict[str, Any]:
        """As compare.json writes it."""
        return {"runs": self.runs, "completed": self.runs - self.diverged, "diverged": self.diverged,
                "refused": self.refused, "diverged_rate": self.diverged_rate.to_json(),
                "rmse_q": self.rmse_q.to_json(), "peak_q": self.peak_q.to_json(),
                "paired": None if self.paired is None else self.paired.to_json(),
                "gains": {"stiffness": list(self.gains.stiffness), "damping": list(self.gains.damping),
                          "integral": list(self.gains.integral), "note": self.gains.note},
                "flagged": bool(self.flags), "flags": [f.to_json() for f in self.flags]}


@dataclass(frozen=True)
class Comparison:
    """The whole comparison: settings, the torque limit, one row per law in the campaign's order."""

    spec: CompareSpec
    torque_limit: tuple[float, ...]
    points: int
    done: int
    """Runs in results.csv (of ``points`` x laws)."""
    laws: tuple[LawComparison, ...]
    fingerprint: str
    campaign_file: str | None

    @property
    def complete(self) -> bool:
        """Every run of the campaign is in results.csv."""
        return self.done == self.points * len(self.laws)

    def law(self, name: str) -> LawComparison:
        """The row of law ``name``."""
        for row in self.laws:
            if row.law == name:
                return row
        raise KeyError(name)

    def to_json(self) -> dict[str, Any]:
        """compare.json's content."""
        return {
            "format": FORMAT, "fingerprint": self.fingerprint, "campaign_file": self.campaign_file,
            "reference": self.spec.reference, "confidence": self.spec.confidence, "tolerance": self.spec.tolerance,
            "bootstrap": {"resamples": self.spec.bootstrap, "seed": self.spec.seed,
                          "method": "percentile bootstrap of the median; bounds are the lower / higher order "
                                    "statistics of the resampled medians; each statistic has its own stream "
                                    "(seed, crc32 of '<law>:<statistic>')"},
            "rates": "Wilson score interval",
            "diverged_runs": "count as +inf in medians and ratios; a point where both laws diverged is left out "
                             "of the paired comparison; refused runs are left out everywhere",
            "torque_limit": list(self.torque_limit), "points": self.points, "done": self.done,
            "complete": self.complete,
            "laws": {row.law: row.to_json() for row in self.laws},
        }

    def table(self) -> str:
        """The markdown table (compare.md and the command's output)."""
        pct = round(100 * self.spec.confidence, 3)
        head = ["law", "runs", f"diverged % [{pct:g} % CI]", "median RMSE(q) rad [CI]", "median peak(q) rad [CI]",
                f"RMSE(q) / {self.spec.reference} [CI]", f"wins vs {self.spec.reference} % [CI]",
                f"stiffness {UNITS['stiffness']}", f"damping {UNITS['damping']}", f"integral {UNITS['integral']}",
                "budget"]
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
        for row in self.laws:
            reference = row.law == self.spec.reference
            runs = f"{row.runs}" + (f" (+{row.refused} refused)" if row.refused else "")
            if row.paired is None:
                ratio, wins = "1 (reference)", "-"
            else:
                ratio = _interval(row.paired.ratio)
                wins = _interval(row.paired.win_rate, percent=True)
            flag = "reference" if reference else (flag_summary(row.flags) or "within")
            cells = [f"**{row.law}**" if reference else row.law, runs, _interval(row.diverged_rate, percent=True),
                     _interval(row.rmse_q), _interval(row.peak_q), ratio, wins,
                     *(_joints(getattr(row.gains, f)) for f in FIGURES), flag]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def notes(self) -> list[str]:
        """The lines under the table: the protocol in numbers."""
        pct = round(100 * self.spec.confidence, 3)
        out = [f"reference: {self.spec.reference} (the others are paired against it, and its linear feedback is "
               f"the budget: flagged above it by more than {100 * self.spec.tolerance:g} %)",
               f"{self.points} points (same draws for every law); every law under the applied-torque limit "
               f"{_joints(self.torque_limit)} N m",
               f"{pct:g} % intervals: Wilson for rates, percentile bootstrap ({self.spec.bootstrap} resamples, "
               f"seed {self.spec.seed}) for medians; a diverged run counts as inf",
               "the gains are each law's declared linear feedback (its EffectiveGains) at the base settings; "
               "what they leave out:"]
        out.extend(f"  {row.law}: {row.gains.note}" for row in self.laws if row.gains.note)
        if not self.complete:
            out.append(f"INCOMPLETE: {self.done} of {self.points * len(self.laws)} runs in results.csv")
        return out


def _fmt(x: float | None, percent: bool = False) -> str:
    if x is None or math.isnan(x):
        return "-"
    if math.isinf(x):
        return "inf"
    return f"{100 * x:.1f}" if percent else f"{x:.3g}"


def _interval(interval: Interval, percent: bool = False) -> str:
    if interval.value is None:
        return "-"
    return f"{_fmt(interval.value, percent)} [{_fmt(interval.low, percent)}, {_fmt(interval.high, percent)}]"


def _joints(values: Sequence[float]) -> str:
    return "/".join(f"{v:.0f}" if abs(v) >= 1e4 else f"{v:.4g}" for v in values)


def per_point(cols: ControllerColumns | None, column: str, points: int) -> FloatArray:
    """A metric per point: the completed run's value, inf for a diverged run, NaN without a run (refused, not run)."""
    out = np.full(points, np.nan)
    if cols is None:
        return out
    at = np.frombuffer(cols.points, dtype=np.int64)
    status = np.frombuffer(cols.status, dtype=np.int8)
    values = np.frombuffer(cols.metrics[column], dtype=np.float64)
    done = status == STATUS_COMPLETED
    out[at[done]] = values[done]
    out[at[status == STATUS_DIVERGED]] = np.inf
    return out


def compare_results(campaign: Campaign, data: Mapping[str, ControllerColumns], spec: CompareSpec,
                    gains: Mapping[str, EffectiveGains], torque_limit: Sequence[float]) -> Comparison:
    """The comparison of results read back (:func:`~.results.read_results`), law by law against ``spec.reference``."""
    if spec.reference not in campaign.controllers:
        raise CompareError(f"compare: reference: {spec.reference!r} is not one of the campaign's controllers "
                           f"({', '.join(campaign.controllers)})")
    level, resamples, seed = spec.confidence, spec.bootstrap, spec.seed
    reference_rmse = per_point(data.get(spec.reference), "rmse_q", campaign.points)
    rows: list[LawComparison] = []
    for law in campaign.controllers:
        cols = data.get(law)
        rmse, peak = per_point(cols, "rmse_q", campaign.points), per_point(cols, "peak_q", campaign.points)
        status = np.frombuffer(cols.status, dtype=np.int8) if cols is not None else np.array([], dtype=np.int8)
        ran = rmse[~np.isnan(rmse)]
        diverged = int(np.count_nonzero(np.isinf(ran)))
        refused = int(status.size) - int(np.count_nonzero((status == STATUS_COMPLETED) | (status == STATUS_DIVERGED)))
        rows.append(LawComparison(
            law=law, runs=int(ran.size), diverged=diverged, refused=refused,
            diverged_rate=wilson(diverged, int(ran.size), level),
            rmse_q=bootstrap_median(ran, level, resamples, stream(seed, f"{law}:rmse_q")),
            peak_q=bootstrap_median(peak[~np.isnan(peak)], level, resamples, stream(seed, f"{law}:peak_q")),
            paired=None if law == spec.reference else paired(rmse, reference_rmse, level, resamples,
                                                             stream(seed, f"{law}:ratio")),
            gains=gains[law],
            flags=() if law == spec.reference else budget_flags(gains[law], gains[spec.reference], spec.tolerance)))
    done = sum(len(c.status) for c in data.values())
    return Comparison(spec, tuple(float(v) for v in torque_limit), campaign.points, done, tuple(rows),
                      campaign.fingerprint, str(campaign.source) if campaign.source else None)


def markdown(comparison: Comparison, command: str | None = None) -> str:
    """compare.md: a title, the command, the table and its notes."""
    lines = ["# ftc_arm compare", ""]
    if command:
        lines += ["```sh", command, "```", ""]
    lines += [comparison.table(), "", *(f"- {n}" if not n.startswith("  ") else f"  - {n.strip()}"
                                        for n in comparison.notes()), ""]
    return "\n".join(lines)


@dataclass(frozen=True)
class CompareResult:
    """What a finished comparison left: the sweep under it, the comparison and the files written."""

    out: Path
    sweep: SweepResult
    comparison: Comparison
    files: tuple[Path, ...]


def check_campaign(campaign: Campaign) -> tuple[CompareSpec, tuple[float, ...], dict[str, EffectiveGains]]:
    """Everything refused before any run: the settings, the torque limit, each law's gains."""
    spec = compare_spec(campaign)
    limit = check_torque_limit(campaign)
    return spec, limit, law_gains(campaign)


def run_compare(campaign: Campaign, out: str | Path, *, engine: Engine | None = None, backend: str = "local",
                workers: int | None = None, scheduler: str | None = None, batch_size: int | None = None,
                progress: TextIO | None = sys.stderr, plots: bool = True, command: str | None = None) -> CompareResult:
    """Check the campaign, run what is not done of it (:func:`~.runner.run_sweep`), compare, write the files.

    Into ``out``: the sweep's results.csv, summary.json, campaign.json (and figures with ``plots``),
    then compare.json, compare.md and (``plots``) compare.png. A rerun resumes the sweep and
    rewrites the comparison. ``command``: the command line compare.md shows.
    """
    spec, limit, gains = check_campaign(campaign)
    sweep = run_sweep(campaign, out, engine=engine, backend=backend, workers=workers, scheduler=scheduler,
                      batch_size=batch_size, progress=progress, plots=plots)
    folder = Path(out)
    data = read_results(folder / RESULTS_CSV, campaign.joints)
    comparison = compare_results(campaign, data, spec, gains, limit)
    write_json(folder / COMPARE_JSON, comparison.to_json())
    md = folder / COMPARE_MD
    tmp = md.with_name(md.name + ".tmp")
    tmp.write_text(markdown(comparison, command), encoding="utf-8")
    tmp.replace(md)
    files = [folder / COMPARE_JSON, md]
    if plots:
        from .compare_plots import write_compare_figure

        files.append(write_compare_figure(comparison.to_json(), folder / COMPARE_PNG))
    return CompareResult(folder, sweep, comparison, tuple(files))


__all__ = [
    "COMPARE_JSON",
    "COMPARE_MD",
    "COMPARE_PNG",
    "BudgetFlag",
    "CompareError",
    "CompareResult",
    "Comparison",
    "Interval",
    "LawComparison",
    "Paired",
    "bootstrap_median",
    "budget_flags",
    "check_campaign",
    "check_torque_limit",
    "compare_results",
    "flag_summary",
    "law_gains",
    "paired",
    "run_compare",
    "wilson",
]
