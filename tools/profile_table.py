"""The results per fault profile: every controller on config/faults/<profile>.yaml, on the pure core.

Run: .venv/bin/python tools/profile_table.py [--figures DIR]   (deterministic; 30 simulations,
about 10 s). Prints the README's table: RMSE(q) and Peak(q) after the fault, pooled over both
joints, per profile and controller; a run that stops is marked with the time it did: the state
diverged, or the law asked for more than the plant's max_command (1000 N m), which it refuses.
With ``--figures DIR`` it also writes Fig. 4 (alpha_hat against the true alpha) of ``ftc`` for
the ramp and the intermittent profile, as DIR/fig4_ramp.png and DIR/fig4_intermittent.png.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ftc_arm_ros.core.config import default_config_path, load_scenario
from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.faults import PROFILES
from ftc_arm_ros.core.params import CONTROLLER_NAMES
from ftc_arm_ros.core.simulation import result_report, simulate

FIG4_PROFILES = ("ramp", "intermittent")


def cell(profile: str, controller: str) -> str:
    """``RMSE / peak`` of one run after the fault, or where it diverged."""
    scenario = load_scenario(default_config_path(f"faults/{profile}.yaml"))
    try:
        report = result_report(simulate(scenario, controller), scenario.fault.fault_time)
    except SimulationError as exc:
        what = "u > max_command at" if exc.unsafe else "diverged at"
        return f"{what} {exc.at:.2f} s" if exc.at is not None else what.rsplit(" ", 1)[0]
    return f"{report['rmse_q']:.2g} / {report['peak_q']:.2g}"


def table() -> str:
    """The markdown table: one row per profile, one column per controller."""
    lines = ["| profile | " + " | ".join(f"`{c}`" for c in CONTROLLER_NAMES) + " |",
             "|---|" + "---|" * len(CONTROLLER_NAMES)]
    for profile in PROFILES:
        lines.append(f"| {profile} | " + " | ".join(cell(profile, c) for c in CONTROLLER_NAMES) + " |")
    return "\n".join(lines)


def figures(out: Path) -> list[Path]:
    """Fig. 4 of ``ftc`` for the profiles whose alpha moves in time."""
    from ftc_arm_ros.analysis.plots import fig4_alpha
    from ftc_arm_ros.analysis.runs import series_from_trace

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for profile in FIG4_PROFILES:
        scenario = load_scenario(default_config_path(f"faults/{profile}.yaml"))
        run = series_from_trace(simulate(scenario, "ftc").trace, "ftc", scenario.fault.fault_time,
                                label=f"Proposed FTC, {profile} fault")
        written.append(fig4_alpha(run, out / f"fig4_{profile}.png"))
    return written


def main(argv: list[str] | None = None) -> int:
    """Print the table; write the figures when asked."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", type=Path, metavar="DIR", help="also write Fig. 4 for ramp and intermittent")
    args = parser.parse_args(argv)
    print(table())
    if args.figures is not None:
        for path in figures(args.figures):
            print(path, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
