"""Grid search of the comparison methods' gains on the paper scenario (docs/comparison_methods.md).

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

FTSMC's linear part, -M (Lambda_s edot + K1 sigma) with sigma = edot + Lambda_s e, has
stiffness M_ii K1 Lambda_s and damping M_ii (Lambda_s + K1): the surface slope alone costs
M_ii Lambda_s of damping. So Lambda_s is capped per joint at damping_i / M_ii (21.5 1/s on
joint 1) and K1 is the largest both limits then allow; an earlier version only capped K1
(at 0) and let Lambda_s = 40 spend M11 Lambda_s = 19.4 N m s/rad against 10.43.
:func:`linear_feedback` gives every tuned law's stiffness and damping, and the run prints
them against the budget for the points it keeps.

Within the budget each method's free parameters are searched on a grid, every point run on
the pure core (fault and disturbance on), and the point with the lowest post-fault RMSE(q)
kept among those that do not diverge, peak |u| <= U_MAX and chatter (total variation of u)
<= TV_MAX. Run: python tools/tune_comparison.py [--method pid_fc|mrac_pid|ftsmc_fc]
(MRAC needs PID's search first; about 400 simulations in all).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ftc_arm_ros.core.arms import analytic_arm
from ftc_arm_ros.core.config import Scenario, load_scenario
from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.gains import FtsmcGains, MracGains, PidGains
from ftc_arm_ros.core.metrics import total_variation_rate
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


Budget = tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]
"""Per joint: stiffness limit, damping limit and the M_ii(q = 0) they use."""


def budget(scenario: Scenario) -> Budget:
    """Stiffness Ks_i Lambda_i and damping Ks_i + Lambda_i M_ii(0) per joint, with M_ii(0)."""
    lam, ks = scenario.controller.gains.lam, scenario.controller.gains.ks
    m = analytic_arm(scenario.controller.arm).mass_matrix(np.zeros((1, 2)))[0]
    m11, m22 = float(m[0, 0]), float(m[1, 1])
    stiff = (ks[0] * lam[0], ks[1] * lam[1])
    damp = (round(ks[0] + lam[0] * m11, 3), round(ks[1] + lam[1] * m22, 3))
    return stiff, damp, (m11, m22)


def linear_feedback(gains: PidGains | FtsmcGains, m_diag: tuple[float, ...]) -> Budget:
    """(stiffness, damping, unused zeros) per joint of a law's nominal linear feedback.

    PID: Kp and Kd (before any fault division or MRAC gain). FTSMC: the linear part of
    M (qddot_d - Lambda_s edot - K1 sigma), i.e. M_ii K1 Lambda_s and M_ii (Lambda_s + K1);
    the terminal term K2 |sigma|^rho sat(sigma/phi) is outside the budget by the rule.
    """
    if isinstance(gains, PidGains):
        return gains.kp, gains.kd, (0.0, 0.0)
    m, lam, k1 = m_diag, gains.lam, gains.k1
    return ((m[0] * k1[0] * lam[0], m[1] * k1[1] * lam[1]),
            (m[0] * (lam[0] + k1[0]), m[1] * (lam[1] + k1[1])), (0.0, 0.0))


def within(gains: PidGains | FtsmcGains, limits: Budget, slack: float = 1e-9) -> bool:
    """Whether the law's linear stiffness and damping stay within the budget on both joints."""
    stiff, damp, m_diag = limits
    k, c, _ = linear_feedback(gains, m_diag)
    return all(k[i] <= stiff[i] * (1 + slack) and c[i] <= damp[i] * (1 + slack) for i in range(2))


def ftsmc_grid(limits: Budget) -> list[FtsmcGains]:
    """FTSMC points within the budget: Lambda_s capped per joint, K1 the largest allowed."""
    stiff, damp, m_diag = limits
    points: dict[str, FtsmcGains] = {}
    for lam_s, k2, rho, phi in itertools.product((2.0, 5.0, 10.0, 20.0, 40.0), (0.0, 5.0, 20.0, 50.0, 100.0, 200.0),
                                                 (0.2, 0.3, 0.5, 0.7), (0.002, 0.005, 0.02)):
        lam = tuple(min(lam_s, damp[i] / m_diag[i]) for i in range(2))
        k1 = tuple(max(0.0, min(stiff[i] / (m_diag[i] * lam[i]), damp[i] / m_diag[i] - lam[i])) for i in range(2))
        g = FtsmcGains(lam=(lam[0], lam[1]), k1=(k1[0], k1[1]), k2=(k2, k2), power=rho, boundary=phi)
        if within(g, limits):
            points.setdefault(f"{g}", g)
    return list(points.values())


def with_controller(scenario: Scenario, **changes: Any) -> Scenario:
    """The scenario with some controller gains replaced."""
    return dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller, **changes))


def main(argv: list[str] | None = None) -> int:
    """Search the grids (all methods, or one) and print the best point of each against the budget."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", choices=("pid_fc", "mrac_pid", "ftsmc_fc"), action="append",
                        help="search only these (repeatable; mrac_pid also runs pid_fc's grid)")
    args = parser.parse_args(argv)
    methods = set(args.method or ("pid_fc", "mrac_pid", "ftsmc_fc"))
    if "mrac_pid" in methods:
        methods.add("pid_fc")
    base = load_scenario(CONFIG)
    lam = base.controller.gains.lam
    limits = budget(base)
    stiff, damp, m_diag = limits
    print(f"budget per joint: stiffness <= {stiff} N m/rad, damping <= {damp[0]:.2f}, {damp[1]:.2f} N m s/rad "
          f"(M_ii(0) = {m_diag[0]:.4f}, {m_diag[1]:.4f} kg m^2); limits |u| <= {U_MAX} N m, TV <= {TV_MAX} N m/s")
    best: dict[str, tuple[dict[str, float], str]] = {}
    chosen: dict[str, PidGains | FtsmcGains] = {}
    tried = dict.fromkeys(("pid_fc", "mrac_pid", "ftsmc_fc"), 0)

    def consider(name: str, scenario: Scenario, label: str) -> bool:
        tried[name] += 1
        got = score(scenario, name)
        if got is not None and (name not in best or got["rmse_q"] < best[name][0]["rmse_q"]):
            best[name] = (got, label)
            return True
        return False

    # PID: Kp and Kd at the budget; Ki a fraction of the healthy joint's Routh limit
    # Ki < Kp Kd / M_ii (third-order loop M s^3 + Kd s^2 + Kp s + Ki).
    routh = tuple(stiff[i] * damp[i] / m_diag[i] for i in range(2))
    pids = {}
    if "pid_fc" in methods:
        for frac in (0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9):
            pid = PidGains(kp=stiff, ki=(round(frac * routh[0], 1), round(frac * routh[1], 1)), kd=damp)
            pids[f"{pid}"] = pid
            if consider("pid_fc", with_controller(base, pid=pid), f"{pid}"):
                chosen["pid_fc"] = pid
    # MRAC-PID adapts around that same PID (the two share the pid_* parameters).
    if "mrac_pid" in methods:
        pid = pids[best["pid_fc"][1]]
        for gamma, w in itertools.product((0.1, 1.0, 10.0, 30.0, 100.0, 300.0, 1000.0), (2.0, 5.0, 20.0, 80.0)):
            mrac = MracGains(lam=lam, gamma=(gamma, gamma), theta_max=10.0, model_frequency=w)
            if consider("mrac_pid", with_controller(base, pid=pid, mrac=mrac), f"{mrac}"):
                chosen["mrac_pid"] = pid
    # FTSMC: slope and linear reaching gain within the budget, the terminal term free.
    if "ftsmc_fc" in methods:
        for g in ftsmc_grid(limits):
            if consider("ftsmc_fc", with_controller(base, ftsmc=g), f"{g}"):
                chosen["ftsmc_fc"] = g
    for name, (figures, label) in best.items():
        k, c, _ = linear_feedback(chosen[name], m_diag)
        note = " (nominal PID; theta scales it)" if name == "mrac_pid" else ""
        print(f"{name} ({tried[name]} points): RMSE(q) {figures['rmse_q']:.3g}, peak |u| {figures['peak_u']:.1f} N m, "
              f"TV {figures['tv']:.1f} N m/s\n  {label}\n"
              f"  linear stiffness {k[0]:.2f}, {k[1]:.2f} N m/rad, damping {c[0]:.2f}, {c[1]:.2f} N m s/rad{note}: "
              f"{'within' if within(chosen[name], limits) else 'OUTSIDE'} the budget")
    current = base.controller.ftsmc
    k, c, _ = linear_feedback(current, m_diag)
    print(f"config/paper.yaml smc_*: linear stiffness {k[0]:.2f}, {k[1]:.2f} N m/rad, damping {c[0]:.2f}, {c[1]:.2f} "
          f"N m s/rad: {'within' if within(current, limits) else 'OUTSIDE'} the budget")
    return 0

if __name__ == "__main__":
    sys.exit(main())
