"""Grid search of the comparison methods' gains on the paper scenario (README, "Comparison methods").

The rule, the same for every method: equal feedback budget. Without sensor noise every law
tracks better the stiffer it is, until the 1-ms sampled loop goes unstable, so an unbounded
search only measures the grid's edge. Each method therefore gets at most the linear feedback
the proposed FTC uses, per joint i, with its Lambda and Ks from config/paper.yaml:

- stiffness (N m/rad):   d u / d e     <= Ks_i Lambda_i
- damping (N m s/rad):   d u / d edot  <= Ks_i + Lambda_i M_ii(q = 0)
- a PID integral within the Routh limit of the healthy joint, Ki_i < Kp_i Kd_i / M_ii

(for the FTC, u = M (qddot_d - Lambda edot) + C qdot + G - Ks (edot + Lambda e), scaled by
1/alpha_hat). What each method does beyond that budget is its own structure: PID's integral,
MRAC's adaptive gain, FTSMC's terminal power term, the FC division by the known alpha.
Within the budget each method's free parameters are searched on a grid, every point run on
the pure core (fault and disturbance on), and the point with the lowest post-fault RMSE(q)
kept among those that do not diverge, peak |u| <= U_MAX and chatter (total variation of u)
<= TV_MAX. Run: python tools/tune_comparison.py
"""

from __future__ import annotations

import dataclasses
import itertools
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ftc_arm_ros.core.arm import ArmModel
from ftc_arm_ros.core.comparison import FtsmcGains, MracGains, PidGains, total_variation_rate
from ftc_arm_ros.core.config import Scenario, load_scenario
from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.simulation import result_report, simulate

U_MAX = 30.0
"""N m; the proposed FTC peaks at 23 N m."""
TV_MAX = 50.0
"""N m/s of total variation of u (both joints); the proposed FTC's is 5 N m/s."""
CONFIG = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"


def score(scenario: Scenario, name: str) -> dict[str, float] | None:
    """Post-fault RMSE(q), peak |u| and chatter of one run, or None if it breaks a limit."""
    try:
        res = simulate(scenario, name)
    except SimulationError:
        return None
    u = res.trace.u
    figures = {"rmse_q": result_report(res, scenario.fault.fault_time)["rmse_q"],
               "peak_u": float(np.abs(u).max()), "tv": total_variation_rate(u, scenario.duration)}
    ok = np.isfinite(figures["rmse_q"]) and figures["peak_u"] <= U_MAX and figures["tv"] <= TV_MAX
    return figures if ok else None


def with_controller(scenario: Scenario, **changes: Any) -> Scenario:
    """The scenario with some controller gains replaced."""
    return dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller, **changes))


def main() -> int:
    """Search every method's grid and print the best point of each."""
    base = load_scenario(CONFIG)
    lam, ks = base.controller.gains.lam, base.controller.gains.ks
    m11, _, m22, *_ = ArmModel(base.controller.arm).terms(0.0, 0.0, 0.0, 0.0)
    m_diag = (m11, m22)
    stiff = (ks[0] * lam[0], ks[1] * lam[1])
    damp = (round(ks[0] + lam[0] * m_diag[0], 3), round(ks[1] + lam[1] * m_diag[1], 3))
    print(f"budget per joint: stiffness <= {stiff} N m/rad, damping <= {damp[0]:.2f}, {damp[1]:.2f} N m s/rad; "
          f"limits |u| <= {U_MAX} N m, TV <= {TV_MAX} N m/s")
    best: dict[str, tuple[dict[str, float], str]] = {}
    tried = dict.fromkeys(("pid_fc", "mrac_pid", "ftsmc_fc"), 0)

    def consider(name: str, scenario: Scenario, label: str) -> None:
        tried[name] += 1
        got = score(scenario, name)
        if got is not None and (name not in best or got["rmse_q"] < best[name][0]["rmse_q"]):
            best[name] = (got, label)

    # PID: Kp and Kd at the budget; Ki a fraction of the healthy joint's Routh limit
    # Ki < Kp Kd / M_ii (third-order loop M s^3 + Kd s^2 + Kp s + Ki).
    routh = tuple(stiff[i] * damp[i] / m_diag[i] for i in range(2))
    pids = {}
    for frac in (0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9):
        pid = PidGains(kp=stiff, ki=(round(frac * routh[0], 1), round(frac * routh[1], 1)), kd=damp)
        pids[f"{pid}"] = pid
        consider("pid_fc", with_controller(base, pid=pid), f"{pid}")
    # MRAC-PID adapts around that same PID (the two share the pid_* parameters).
    pid = pids[best["pid_fc"][1]]
    for gamma, w in itertools.product((0.1, 1.0, 10.0, 30.0, 100.0, 300.0, 1000.0), (2.0, 5.0, 20.0, 80.0)):
        mrac = MracGains(lam=lam, gamma=(gamma, gamma), theta_max=10.0, model_frequency=w)
        consider("mrac_pid", with_controller(base, pid=pid, mrac=mrac), f"{mrac}")
    # FTSMC: slope and linear reaching gain within the budget, the terminal term free.
    # stiffness M_ii k1 lambda_s, damping M_ii (lambda_s + k1): largest k1 both allow.
    for lam_s, k2, rho, phi in itertools.product((2.0, 5.0, 10.0, 20.0, 40.0), (0.0, 5.0, 20.0, 50.0, 100.0, 200.0),
                                                 (0.2, 0.3, 0.5, 0.7), (0.002, 0.005, 0.02)):
        k1 = tuple(max(0.0, min(stiff[i] / (m_diag[i] * lam_s), damp[i] / m_diag[i] - lam_s)) for i in range(2))
        g = FtsmcGains(lam=(lam_s, lam_s), k1=(k1[0], k1[1]), k2=(k2, k2), power=rho, boundary=phi)
        consider("ftsmc_fc", with_controller(base, ftsmc=g), f"{g}")
    for name, (figures, label) in best.items():
        print(f"{name} ({tried[name]} points): RMSE(q) {figures['rmse_q']:.3g}, peak |u| {figures['peak_u']:.1f} N m, "
              f"TV {figures['tv']:.1f} N m/s\n  {label}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
