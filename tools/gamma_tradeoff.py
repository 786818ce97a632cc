"""The gamma trade-off plot from the results of config/campaigns/gamma.yaml.

Run: .venv/bin/ftc_arm sweep config/campaigns/gamma.yaml --out runs/campaigns/gamma
     .venv/bin/python tools/gamma_tradeoff.py runs/campaigns/gamma docs/gamma_tradeoff.png
Four panels against the adaptation gain gamma (both joints equal): alpha_hat's settling time
per actuator with the paper's Table 2 values, alpha_hat's MAE over 8-10 s, RMSE(q) and
Peak(q) after the fault. It also prints the table behind it.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

PAPER_SETTLING = (0.084, 0.238)
PAPER_MAE = (0.0080, 0.0395)


def main(argv: list[str]) -> int:
    """Read DIR/results.csv, write the figure to OUT, print the table."""
    if len(argv) != 2:
        print("usage: gamma_tradeoff.py SWEEP_DIR OUT.png", file=sys.stderr)
        return 2
    folder, out = Path(argv[0]), Path(argv[1])
    with (folder / "results.csv").open(newline="") as f:
        rows = sorted(csv.DictReader(f), key=lambda r: float(r["ftc_controller.gamma_1"]))
    gamma = [float(r["ftc_controller.gamma_1"]) for r in rows]

    def col(name: str) -> list[float]:
        return [float(r[name]) if r[name] else float("nan") for r in rows]

    print("| gamma | settling 1 (s) | settling 2 (s) | MAE 1 | MAE 2 | RMSE(q) | Peak(q) |")
    print("|---|---|---|---|---|---|---|")
    for r, g in zip(rows, gamma, strict=True):
        print(f"| {g:g} | {float(r['alpha_settling_s_1']):.3f} | {float(r['alpha_settling_s_2']):.3f} | "
              f"{float(r['alpha_mae_1']):.4f} | {float(r['alpha_mae_2']):.4f} | {float(r['rmse_q']):.2g} | "
              f"{float(r['peak_q']):.2g} |")
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True)
    panels = [
        (axes[0, 0], ("alpha_settling_s_1", "alpha_settling_s_2"), "alpha_hat settling (s)", PAPER_SETTLING),
        (axes[0, 1], ("alpha_mae_1", "alpha_mae_2"), "alpha_hat MAE, 8-10 s", PAPER_MAE),
        (axes[1, 0], ("rmse_q",), "RMSE(q) after the fault (rad)", None),
        (axes[1, 1], ("peak_q",), "Peak(q) after the fault (rad)", None),
    ]
    for ax, names, label, paper in panels:
        for j, name in enumerate(names):
            line, = ax.plot(gamma, col(name), marker="o", label=f"actuator {j + 1}" if len(names) > 1 else "ftc")
            if paper is not None:
                ax.axhline(paper[j], color=line.get_color(), linestyle="--", linewidth=1,
                           label=f"paper, actuator {j + 1}")
        ax.axvline(50.0, color="grey", linestyle=":", linewidth=1, label="shipped gamma = 50")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("gamma")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("The adaptation gain's trade-off, paper scenario (config/campaigns/gamma.yaml)")
    fig.savefig(out, dpi=120)
    print(out, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
