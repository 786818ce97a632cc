"""Benchmarks behind ``ftc_arm bench``: wall-time figures measured side by side in one run."""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Sequence
from typing import Any, TextIO

from .core.config import Scenario
from .core.simulation import simulate


def offline(
    scenario: Scenario,
    controllers: Sequence[str] = ("ctc", "ftc"),
    repeat: int = 7,
    progress: TextIO | None = sys.stderr,
) -> dict[str, Any]:
    """Median wall time of the whole scenario per controller, runs interleaved.

    Interleaving (ctc, ftc, ctc, ftc, ...) exposes both to the same machine load, so the
    ratio stays meaningful on a noisy shared host even when absolute times drift.
    """
    times: dict[str, list[float]] = {c: [] for c in controllers}
    simulate(scenario, controllers[0])  # warm caches and imports before timing
    started = time.perf_counter()
    for i in range(repeat):
        for c in controllers:
            times[c].append(simulate(scenario, c).exec_time_s)
        if progress is not None:
            print(f"\r  offline bench: round {i + 1}/{repeat} ({time.perf_counter() - started:.1f} s)",
                  end="", file=progress, flush=True)
    if progress is not None:
        print(file=progress)
    steps = scenario.steps + 1
    rows = {}
    for c, ts in times.items():
        med = statistics.median(ts)
        rows[c] = {"median_s": med, "min_s": min(ts), "max_s": max(ts), "steps_per_s": steps / med, "runs": len(ts)}
    result: dict[str, Any] = {"duration_s": scenario.duration, "steps": steps, "controllers": rows}
    if "ctc" in rows:
        base = rows["ctc"]["median_s"]
        result["ratio_to_ctc"] = {c: r["median_s"] / base for c, r in rows.items()}
    return result


def format_offline(result: dict[str, Any]) -> str:
    """Human-readable lines of :func:`offline`'s result."""
    lines = [
        f"offline core, {result['duration_s']:g} s scenario ({result['steps']} steps), "
        f"median of {next(iter(result['controllers'].values()))['runs']} interleaved runs",
        f"{'controller':<12}{'median (s)':>12}{'min (s)':>10}{'max (s)':>10}{'steps/s':>12}{'ratio/ctc':>11}",
    ]
    ratios = result.get("ratio_to_ctc", {})
    for c, r in result["controllers"].items():
        ratio = f"{ratios[c]:.3f}" if c in ratios else "-"
        lines.append(
            f"{c:<12}{r['median_s']:>12.4f}{r['min_s']:>10.4f}{r['max_s']:>10.4f}{r['steps_per_s']:>12.0f}{ratio:>11}"
        )
    return "\n".join(lines)
