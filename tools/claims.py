"""The figures behind four claims of the docs (calibration, comparison methods, Figs. 3/4, design), on the pure core.

Run: .venv/bin/python tools/claims.py   (deterministic: no randomness, the paper scenario's
disturbance is a fixed sinusoid; about 15 simulations). Writes runs/claims/ctc_offset.png and
runs/claims/paper_smc_retuned.yaml (config/paper.yaml with the retuned smc_* values, for
``ftc_arm sim --config runs/claims/paper_smc_retuned.yaml --controller ftsmc_fc --json``).

1. The no-FTC (ctc) error after the fault: offset + A sin(w t + phi) fitted to q over
   t >= 6 s, against the reference and against the static gravity-deficit prediction.
2. FTSMC-FC's linear feedback against the equal budget of tools/tune_comparison.py, for the
   config gains and for the retuned gains.
3. Joint-2 velocity transient after the fault (ftc vs ctc) and alpha_hat_1's undershoot,
   with runs that fault one joint only.
4. The Lyapunov residual 1/2 s' Mdot s of the FTC law along the paper run.
5. The start the shipped gamma needs: from rest (qdot(0) = 0 instead of qdot_d(0)) ftc stops in
   its first steps, the largest gamma that runs from rest, and the other laws from rest.
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ftc_arm_ros.core.arm import ArmParams
from ftc_arm_ros.core.arms import AnalyticArm, analytic_arm
from ftc_arm_ros.core.config import Scenario, load_scenario
from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.gains import FtsmcGains
from ftc_arm_ros.core.params import CONTROLLER_NAMES
from ftc_arm_ros.core.simulation import SimulationResult, Trace, early_stop_hint, result_report, simulate

sys.path.insert(0, str(Path(__file__).resolve().parent))
from tune_comparison import budget, linear_feedback, with_controller, within

FloatArray = NDArray[np.float64]

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "paper.yaml"
OUT = ROOT / "runs" / "claims"
FIT_FROM = 6.0
"""s; the fit window of claim 1 (t >= 6 s, two seconds after the fault)."""
SLACK = 1e-9
RETUNED_SMC = FtsmcGains(lam=(21.46, 40.0), k1=(0.0, 23.4375), k2=(20.0, 20.0), power=0.3, boundary=0.002)
"""The best FTSMC point of ``tools/tune_comparison.py --method ftsmc_fc`` within the budget
(its Lambda_s,1 = 21.4609 rounded down; K1,2 = 40 / (M22 * 40) = 23.4375 exactly)."""


def after(tr: Trace, t0: float) -> NDArray[np.bool_]:
    """Mask of the samples at t >= t0 (1e-9 s slack, as the metrics use)."""
    return np.asarray(tr.t >= t0 - SLACK)


def sine_fit(t: FloatArray, y: FloatArray, w: float) -> tuple[float, float, float, float, float]:
    """Least squares y ~ c + a sin(w t) + b cos(w t): (offset, amplitude, phase rad, residual RMS, cond)."""
    x = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (a, b, c), *_ = np.linalg.lstsq(x, y, rcond=None)
    resid = y - x @ np.array([a, b, c])
    return float(c), float(math.hypot(a, b)), float(math.atan2(b, a)), float(np.sqrt(np.mean(resid**2))), \
        float(np.linalg.cond(x))


def rows_of(params: ArmParams, rows: int) -> AnalyticArm:
    """The arm once per row of a time series: the core's arm takes one state per lane."""
    return analytic_arm([params] * rows)


def claim1(sc: Scenario, ctc: SimulationResult) -> None:
    """Ctc after the fault: offset, amplitude and phase, and the gravity-deficit prediction."""
    print("== 1. no-FTC (ctc) error after the fault ==")
    tr = ctc.trace
    m = after(tr, FIT_FROM)
    t = tr.t[m]
    w = sc.trajectory.frequency
    amp, ph = sc.trajectory.amplitude, sc.trajectory.phase
    print(f"reference q_d,i = {amp[0]} sin({w[0]} t + {ph[0]}) rad: trajectory_generator 'frequency' is in rad/s "
          f"(core/trajectory.py), so the fit uses w = {w[0]} rad/s, not 2 pi f")
    print(f"fit window t >= {FIT_FROM} s ({t[-1] - t[0]:.1f} s = {(t[-1] - t[0]) * w[0] / (2 * math.pi):.2f} periods)")
    alpha = sc.fault.alpha_fault
    ks, lam = sc.controller.gains.ks, sc.controller.gains.lam
    params = sc.plant.arm
    # static balance: the arm gets alpha (tau_nom - Ks Lambda e), it needs tau_nom, so
    # Ks Lambda e = -(1/alpha - 1) tau_nom
    q_ref, qdot_ref = tr.q_ref[m], tr.qdot_ref[m]
    qdd_ref = np.column_stack([-amp[i] * w[i] ** 2 * np.sin(w[i] * t + ph[i]) for i in range(2)])
    arm = rows_of(params, len(q_ref))
    tau_nom = arm.inverse_dynamics(q_ref, qdot_ref, qdd_ref)  # M qdd + C qd + G: what the arm needs on that motion
    grav_ref, grav_act = arm.gravity(q_ref), arm.gravity(tr.q[m])
    e = tr.q[m] - q_ref
    for i in range(2):
        off, a, phi, res, cond = sine_fit(t, tr.q[m, i], w[i])
        e_off, e_a, e_phi, _, _ = sine_fit(t, e[:, i], w[i])
        k = ks[i] * lam[i]
        gain = 1.0 / alpha[i] - 1.0
        pred = -gain * tau_nom[:, i] / k
        print(f"joint {i + 1}: q fit offset {off:+.4f} rad, amplitude {a:.4f} (ref {amp[i]}; ratio {a / amp[i]:.4f}), "
              f"phase {math.degrees(phi - ph[i]):+.2f} deg vs ref (lag {-(phi - ph[i]) / w[i] * 1e3:.1f} ms), "
              f"residual RMS {res:.2e} rad, cond {cond:.1f}")
        print(f"  error e = q - q_d: mean {e[:, i].mean():+.4f}, RMS {np.sqrt(np.mean(e[:, i] ** 2)):.4f}, "
              f"std about the mean {e[:, i].std():.4f} rad; fit of e: offset {e_off:+.4f}, first harmonic "
              f"{e_a:.4f} rad at {math.degrees(e_phi):+.1f} deg")
        print(f"  prediction (Ks Lambda = {k:g} N m/rad, alpha = {alpha[i]}): "
              f"-(1/alpha - 1) <tau_nom(q_d)> / (Ks Lambda) = {pred.mean():+.4f} rad; "
              f"with G(q_d) only {-gain * grav_ref[:, i].mean() / k:+.4f}; with G(q) of the run "
              f"{-gain * grav_act[:, i].mean() / k:+.4f}; the first-order -(1 - alpha) <G(q_d)> / (Ks Lambda) = "
              f"{-(1 - alpha[i]) * grav_ref[:, i].mean() / k:+.4f}; "
              f"at q = 0: {-gain * rows_of(params, 1).gravity(np.zeros((1, 2)))[0, i] / k:+.4f}")
        print(f"  RMS of e - prediction(t) {np.sqrt(np.mean((e[:, i] - pred) ** 2)):.4f} rad")
    plot_offset(tr, sc, grav_act, m)


def plot_offset(tr: Trace, sc: Scenario, grav: FloatArray, fit_mask: NDArray[np.bool_]) -> None:
    """runs/claims/ctc_offset.png: ctc's q - q_d after the fault, the fitted and the predicted offset."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    OUT.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(7.0, 4.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, sharex=True)
    m = after(tr, sc.fault.fault_time)
    t = tr.t[fit_mask]
    w = sc.trajectory.frequency
    k = [sc.controller.gains.ks[i] * sc.controller.gains.lam[i] for i in range(2)]
    for i, ax in enumerate(axes):
        gain = 1.0 / sc.fault.alpha_fault[i] - 1.0
        off, *_ = sine_fit(t, tr.q[fit_mask, i] - tr.q_ref[fit_mask, i], w[i])
        ax.plot(tr.t[m], tr.q[m, i] - tr.q_ref[m, i], color="C0", label="ctc: q - q_d")
        ax.plot(t, -gain * grav[:, i] / k[i], color="C1", ls="--",
                label="gravity deficit -(1/alpha - 1) G_i(q) / (Ks Lambda)")
        ax.axhline(off, color="C3", ls=":", label=f"fitted offset (t >= {FIT_FROM:g} s): {off:+.3f} rad")
        ax.set_ylabel(f"joint {i + 1} error (rad)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title("No FTC after the fault at 4 s: a gravity offset, not a phase lag")
    fig.tight_layout()
    path = OUT / "ctc_offset.png"
    fig.savefig(path, dpi=150)
    print(f"  figure: {path.relative_to(ROOT)}")


def row(res: SimulationResult, sc: Scenario) -> str:
    """The Table 3 figures of one run (as ``ftc_arm sim --json`` computes them)."""
    r = result_report(res, sc.fault.fault_time)
    return (f"RMSE(q) {r['rmse_q']:.4g}, RMSE(qdot) {r['rmse_qdot']:.4g}, Peak(q) {r['peak_q']:.4g}, "
            f"SS MAE(q) {r['ss_mae_q']:.4g}")


def smc_yaml(g: FtsmcGains) -> str:
    """config/paper.yaml with the smc_* lines replaced by ``g``."""
    text = CONFIG.read_text()
    values = {"smc_lambda": f"[{g.lam[0]}, {g.lam[1]}]", "smc_k1": f"[{g.k1[0]}, {g.k1[1]}]",
              "smc_k2": f"[{g.k2[0]}, {g.k2[1]}]", "smc_power": f"{g.power}", "smc_boundary": f"{g.boundary}"}
    for key, value in values.items():
        text, n = re.subn(rf"^(\s*{key}:\s*)\S.*$", rf"\g<1>{value}", text, flags=re.MULTILINE)
        assert n == 1, key
    return text


def claim2(sc: Scenario) -> None:
    """FTSMC's linear stiffness and damping against the equal feedback budget."""
    print("== 2. FTSMC-FC and the equal feedback budget ==")
    limits = budget(sc)
    stiff, damp, m_diag = limits
    print(f"budget (tools/tune_comparison.py): stiffness <= Ks Lambda = {stiff[0]:g}, {stiff[1]:g} N m/rad; "
          f"damping <= Ks + Lambda M_ii(0) = {damp[0]:.3f}, {damp[1]:.3f} N m s/rad; "
          f"M11(0) = {m_diag[0]:.4f}, M22 = {m_diag[1]:.4f} kg m^2")
    print(f"  cap on the surface slope alone: Lambda_s <= damping / M_ii = {damp[0] / m_diag[0]:.3f}, "
          f"{damp[1] / m_diag[1]:.3f} 1/s")
    for label, g in (("config/paper.yaml", sc.controller.ftsmc), ("retuned", RETUNED_SMC)):
        k, c, _ = linear_feedback(g, m_diag)
        phi, rho, k2 = g.boundary, g.power, g.k2
        # terminal term inside the layer: K2 |s|^rho s / phi, slope (1 + rho) K2 phi^(rho - 1) at |s| = phi
        term = [(1.0 + rho) * k2[i] * phi ** (rho - 1.0) * m_diag[i] for i in range(2)]
        print(f"{label}: {g}")
        print(f"  linear stiffness M_ii K1 Lambda_s = {k[0]:.2f}, {k[1]:.2f} N m/rad; damping M_ii (Lambda_s + K1) = "
              f"{c[0]:.2f}, {c[1]:.2f} N m s/rad: {'within' if within(g, limits) else 'OUTSIDE'} the budget "
              f"(stiffness / budget {k[0] / stiff[0]:.5f}, {k[1] / stiff[1]:.5f}; "
              f"damping / budget {c[0] / damp[0]:.5f}, {c[1] / damp[1]:.5f})")
        print("  outside the budget by the rule: terminal term's slope at the layer edge "
              f"M_ii (1 + rho) K2 phi^(rho-1) = {term[0]:.0f}, {term[1]:.0f} N m s/rad (on sigma)")
        res = simulate(with_controller(sc, ftsmc=g), "ftsmc_fc")
        print(f"  Table 3 row: {row(res, sc)}; peak |u| {np.abs(res.trace.u).max():.1f} N m")
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "paper_smc_retuned.yaml"
    path.write_text(smc_yaml(RETUNED_SMC))
    print(f"  retuned config: {path.relative_to(ROOT)} "
          f"(ftc_arm sim --config {path.relative_to(ROOT)} --controller ftsmc_fc --json)")
    for name in ("ftc", "pid_fc", "mrac_pid"):
        print(f"  for reference, {name}: {row(simulate(sc, name), sc)}")


def transient(res: SimulationResult, t0: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Per joint after t0: peak |qdot - qdot_d|, its time, min alpha_hat, its time."""
    tr = res.trace
    m = after(tr, t0)
    ev = np.abs(tr.qdot - tr.qdot_ref)[m]
    ah = tr.alpha_hat[m]
    return ev.max(0), tr.t[m][ev.argmax(0)], ah.min(0), tr.t[m][ah.argmin(0)]


def claim3(sc: Scenario, runs: dict[str, SimulationResult]) -> None:
    """Joint-2 velocity transient after the fault and alpha_hat_1's undershoot."""
    print("== 3. velocity transient after the fault ==")
    tf = sc.fault.fault_time
    for name in ("ftc", "ctc"):
        pk, tpk, amin, tmin = transient(runs[name], tf)
        pre = np.abs(runs[name].trace.qdot - runs[name].trace.qdot_ref)[~after(runs[name].trace, tf)].max(0)
        print(f"{name}: peak |qdot - qdot_d| after {tf:g} s: joint 1 {pk[0]:.4f} rad/s at {tpk[0]:.3f} s, "
              f"joint 2 {pk[1]:.4f} rad/s at {tpk[1]:.3f} s (before the fault {pre[0]:.4f}, {pre[1]:.4f}); "
              f"min alpha_hat {amin[0]:.4f} at {tmin[0]:.3f} s, {amin[1]:.4f} at {tmin[1]:.3f} s")
    tr = runs["ftc"].trace
    m = after(tr, tf)
    back = tr.t[m][np.argmax((tr.t[m] > tf + 0.001) & (np.abs(tr.alpha_hat[m, 0] - 0.5) < 0.02 * 0.5)
                             & (tr.t[m] > tr.t[m][tr.alpha_hat[m, 0].argmin()]))]
    print(f"  ftc alpha_hat_1 back within 2 % of {sc.fault.alpha_fault[0]} at {back:.3f} s")
    rls = simulate(sc, "ftc_rls").trace
    below = (rls.alpha - rls.alpha_hat)[after(rls, tf)].max(0)  # the README's "at most ... below the true alpha"
    print(f"  ftc_rls alpha_hat at most {below[0]:.5f} / {below[1]:.5f} below the true alpha after {tf:g} s")
    print("  one joint faulted at a time (peak joint-2 |qdot - qdot_d|, min alpha_hat_1, alpha_hat_2):")
    for af in ((sc.fault.alpha_fault[0], 1.0), (1.0, sc.fault.alpha_fault[1])):
        one = dataclasses.replace(sc, fault=dataclasses.replace(sc.fault, alpha_fault=af))
        cells = []
        for name in ("ftc", "ctc"):
            pk, _, amin, _ = transient(simulate(one, name), tf)
            cells.append(f"{name} {pk[1]:.4f} rad/s" + (f" (alpha_hat {amin[0]:.3f}, {amin[1]:.3f})"
                                                      if name == "ftc" else ""))
        print(f"    alpha_fault = {af}: " + "; ".join(cells))
    print("  ftc with other gamma_1 (joint-2 peak, joint-1 peak, min alpha_hat_1):")
    for g1 in (5.0, 20.0, 100.0):
        ad = dataclasses.replace(sc.controller.adaptation, gamma=(g1, sc.controller.adaptation.gamma[1]))
        pk, _, amin, _ = transient(simulate(with_controller(sc, adaptation=ad), "ftc"), tf)
        print(f"    gamma = ({g1:g}, {ad.gamma[1]:g}): {pk[1]:.4f}, {pk[0]:.4f} rad/s, {amin[0]:.3f}")


def claim4(sc: Scenario, ftc: SimulationResult) -> None:
    """The residual 1/2 s' Mdot s of the implemented law, against the dissipation s' Ks s."""
    print("== 4. Lyapunov residual of the FTC law ==")
    tr = ftc.trace
    params = sc.controller.arm
    lam, ks = np.array(sc.controller.gains.lam), np.array(sc.controller.gains.ks)
    s = (tr.qdot - tr.qdot_ref) + lam * (tr.q - tr.q_ref)
    h = 1e-6
    dq = np.array([0.0, h])
    resid = np.empty(len(tr.t))
    for k in range(len(tr.t)):
        q = tr.q[k]
        one = rows_of(params, 1)
        dm = (one.mass_matrix((q + dq)[None]) - one.mass_matrix((q - dq)[None]))[0] / (2 * h)  # M depends on q2 only
        resid[k] = 0.5 * s[k] @ (dm * tr.qdot[k, 1]) @ s[k]
    diss = (ks * s * s).sum(1)
    nz = diss > 1e-14
    b = sc.controller.arm.m2 * sc.controller.arm.l1 * sc.controller.arm.l2
    norm_dm = (1.0 + math.sqrt(2.0)) / 2.0 * b  # ||dM/dq2|| <= b (1 + sqrt 2)/2: eigenvalues of b [[1, 1/2], [1/2, 0]]
    qd2_max = 2.0 * ks.min() / norm_dm
    print(f"along the ftc run: max |1/2 s' Mdot s| / (s' Ks s) = {np.max(np.abs(resid[nz]) / diss[nz]):.4f}; "
          f"max |1/2 s' Mdot s| = {np.abs(resid).max():.2e} W")
    print(f"  sufficient condition 1/2 ||Mdot|| < min Ks holds while |qdot2| < 2 min Ks / (b (1 + sqrt 2)/2) = "
          f"{qd2_max:.1f} rad/s (b = m2 l1 l2 = {b:.3f}); "
          f"max |qdot2| in the run {np.abs(tr.qdot[:, 1]).max():.3f} rad/s")


def stop_time(sc: Scenario, name: str) -> float | None:
    """When the run of law ``name`` stopped (SimulationError), or None if it ran to the end."""
    try:
        simulate(sc, name)
    except SimulationError as exc:
        return exc.at if exc.at is not None else math.nan
    return None


def claim5(sc: Scenario) -> None:
    """From rest instead of qdot_d(0): where ftc stops, the largest gamma that runs, the other laws."""
    print("== 5. the start the shipped gamma needs ==")
    rest = dataclasses.replace(sc, plant=dataclasses.replace(sc.plant, initial_state=(*sc.plant.initial_state[:2],
                                                                                       0.0, 0.0)))
    gamma = sc.controller.adaptation.gamma
    at = stop_time(rest, "ftc")
    print(f"ftc from rest, gamma = {list(gamma)}: " + ("runs to the end" if at is None else f"stops at t = {at:g} s"))
    if at is not None:
        print(f"  ftc_arm sim says: ... {early_stop_hint(rest, 'ftc', at)}")

    def with_gamma(g: float) -> Scenario:
        ad = dataclasses.replace(rest.controller.adaptation, gamma=(g, g))
        return with_controller(rest, adaptation=ad)

    runs, stops = 1, int(max(gamma))  # bisect on whole gains: 1 runs from rest, the shipped one stops
    if stop_time(with_gamma(runs), "ftc") is None and stop_time(with_gamma(stops), "ftc") is not None:
        while stops - runs > 1:
            mid = (runs + stops) // 2
            runs, stops = (mid, stops) if stop_time(with_gamma(mid), "ftc") is None else (runs, mid)
        print(f"  from rest: gamma = {runs} (both joints) runs, {stops} stops at t = "
              f"{stop_time(with_gamma(stops), 'ftc'):g} s")
    for name in CONTROLLER_NAMES:
        if name != "ftc":
            t = stop_time(rest, name)
            print(f"  {name} from rest: " + ("runs to the end" if t is None else f"stops at t = {t:g} s"))


def main() -> int:
    """Compute and print every claim's figures."""
    sc = load_scenario(CONFIG)
    print(f"scenario {CONFIG.relative_to(ROOT)}: fault alpha = {sc.fault.alpha_fault} at {sc.fault.fault_time} s, "
          f"Lambda = {sc.controller.gains.lam}, Ks = {sc.controller.gains.ks}, "
          f"gamma = {sc.controller.adaptation.gamma}, "
          f"coriolis {sc.controller.arm.coriolis}")
    runs = {name: simulate(sc, name) for name in ("ftc", "ctc")}
    claim1(sc, runs["ctc"])
    claim2(sc)
    claim3(sc, runs)
    claim4(sc, runs["ftc"])
    claim5(sc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
