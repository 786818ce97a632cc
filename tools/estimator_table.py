"""ftc against ftc_rls on the paper scenario and each fault profile, on the pure core (docs/estimator.md).

Run: .venv/bin/python tools/estimator_table.py [--figure FILE]   (deterministic; 14 simulations,
about 10 s). Prints, per scenario and law: RMSE(q) and Peak(q) after the fault, the alpha_hat
MAE over 8-10 s and settling time per actuator, and the largest fall of alpha_hat below the true
alpha after the fault. ``--figure FILE`` writes Fig. 4 (alpha_hat against the true alpha) of
ftc_rls on the paper scenario.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ftc_arm_ros.core.config import default_config_path, load_scenario
from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.faults import PROFILES
from ftc_arm_ros.core.simulation import result_report, simulate

LAWS = ("ftc", "ftc_rls")


def _pair(values: list[float | None]) -> str:
    return " / ".join("-" if v is None else f"{v:.2g}" for v in values)


def row(config: str, law: str) -> str:
    """One markdown row: the figures of one law on one scenario."""
    scenario = load_scenario(default_config_path(config))
    t_f = scenario.fault.fault_time
    try:
        result = simulate(scenario, law)
    except SimulationError as exc:
        what = "u > max_command" if exc.unsafe else "diverged"
        return f"| {config} | `{law}` | {what} at {exc.at:.2f} s | | | | |"
    rep = result_report(result, t_f)
    tr = result.trace
    after = tr.t >= t_f
    dip = float(np.max(tr.alpha[after] - tr.alpha_hat[after]))
    return (f"| {config} | `{law}` | {rep['rmse_q']:.2g} | {rep['peak_q']:.2g} | {_pair(rep['alpha_mae'])} | "
            f"{_pair(rep['alpha_settling_s'])} | {dip:.3f} |")


def table() -> str:
    """The markdown table of every scenario and law."""
    lines = ["| scenario | law | RMSE(q) | Peak(q) | alpha_hat MAE | settling (s) | largest fall below alpha |",
             "|---|---|---|---|---|---|---|"]
    for config in ("paper.yaml", *(f"faults/{p}.yaml" for p in PROFILES)):
        lines += [row(config, law) for law in LAWS]
    return "\n".join(lines)


def figure(path: Path) -> Path:
    """Fig. 4 of ftc_rls on the paper scenario."""
    from ftc_arm_ros.analysis.plots import fig4_alpha
    from ftc_arm_ros.analysis.runs import series_from_trace

    scenario = load_scenario(default_config_path("paper.yaml"))
    run = series_from_trace(simulate(scenario, "ftc_rls").trace, "ftc_rls", scenario.fault.fault_time,
                            label="FTC-RLS, paper scenario")
    path.parent.mkdir(parents=True, exist_ok=True)
    return fig4_alpha(run, path)


def main(argv: list[str] | None = None) -> int:
    """Print the table; write the figure when asked."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figure", type=Path, metavar="FILE", help="also write Fig. 4 of ftc_rls")
    args = parser.parse_args(argv)
    print(table())
    if args.figure is not None:
        print(figure(args.figure), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
