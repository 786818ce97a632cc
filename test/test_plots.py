"""Figures 3-5 from run records, and the records from a core Trace and from a bag."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest

from ftc_arm_ros.analysis.bag import NO_SCHEDULES, BagData, JointStates, ReferenceSeries, Series, read_bag
from ftc_arm_ros.analysis.errors import BagError, PlotError
from ftc_arm_ros.analysis.runs import RunSeries, default_label, series_from_bag, series_from_trace, true_alpha
from ftc_arm_ros.core.config import Scenario
from ftc_arm_ros.core.simulation import Trace, simulate

from .conftest import PAPER_YAML, REPO, scenario_with

pytestmark = pytest.mark.graph

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def traces(paper: Scenario) -> dict[str, Trace]:
    return {c: simulate(paper, c).trace for c in ("ftc", "ctc")}


@pytest.fixture(scope="module")
def runs(paper: Scenario, traces: dict[str, Trace]) -> list[RunSeries]:
    return [series_from_trace(traces[c], c, paper.fault.fault_time) for c in ("ftc", "ctc")]


def _assert_png(path: Path, min_width: int = 1000) -> None:
    """A valid, non-empty PNG at about 150 dpi with something drawn on it."""
    import matplotlib.image

    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    assert len(data) > 20_000, f"{path} is suspiciously small ({len(data)} bytes)"
    img = matplotlib.image.imread(str(path))
    height, width = img.shape[:2]
    assert width >= min_width and height >= 500
    rgb = img[..., :3]
    assert float(np.std(rgb)) > 0.05, f"{path} looks blank"
    drawn = np.mean(np.any(rgb < 0.9, axis=-1))
    assert 0.01 < drawn < 0.6, f"{path}: {drawn:.1%} of the pixels are not white"
    # more than lines in black and grey: the runs' colours are there
    saturation = np.max(rgb, axis=-1) - np.min(rgb, axis=-1)
    assert np.mean(saturation > 0.3) > 0.002, f"{path} has (almost) no coloured pixels"


def _variant(base: RunSeries, controller: str, scale: float) -> RunSeries:
    """A run of another method: the base run's error scaled (for figure layout only)."""
    return dataclasses.replace(base, label=default_label(controller), controller=controller, alpha_hat=None,
                               q=base.q_d + scale * base.e_q)


# --- figures ---------------------------------------------------------------------------


def test_write_figures_writes_the_three_pngs(tmp_path: Path, runs: list[RunSeries]) -> None:
    from ftc_arm_ros.analysis.plots import write_figures

    out = tmp_path / "figs"
    paths = write_figures(runs, out)
    assert [p.name for p in paths] == ["fig3_tracking.png", "fig4_alpha_hat.png", "fig5_comparison.png"]
    for p in paths:
        assert p.parent == out
        _assert_png(p)


def test_figure_functions_return_their_path(tmp_path: Path, runs: list[RunSeries]) -> None:
    from ftc_arm_ros.analysis.plots import fig3_tracking, fig4_alpha, fig5_comparison

    assert fig3_tracking(runs, tmp_path / "a" / "f3.png") == tmp_path / "a" / "f3.png"
    assert fig4_alpha(runs[0], tmp_path / "f4.png", band=0.05) == tmp_path / "f4.png"
    assert fig5_comparison(runs[:1], tmp_path / "f5.png") == tmp_path / "f5.png"
    for name in ("a/f3.png", "f4.png", "f5.png"):
        _assert_png(tmp_path / name)


def test_fig5_and_fig3_take_five_methods_with_distinct_styles(tmp_path: Path, runs: list[RunSeries]) -> None:
    from ftc_arm_ros.analysis.plots import _styles, fig3_tracking, fig5_comparison

    five = [*runs, _variant(runs[0], "pid_fc", 3.0), _variant(runs[0], "mrac_pid", 5.0),
            _variant(runs[0], "ftsmc_fc", 0.2)]
    styles = _styles(five)
    assert len({s[0] for s in styles}) == 5 and len({str(s[1]) for s in styles}) == 5
    _assert_png(fig5_comparison(five, tmp_path / "f5.png"))
    _assert_png(fig3_tracking(five, tmp_path / "f3.png"))


def test_repeated_controllers_still_get_distinct_colours(runs: list[RunSeries]) -> None:
    from ftc_arm_ros.analysis.plots import _styles

    many = [dataclasses.replace(runs[0], label=f"ftc {i}") for i in range(4)] + [
        dataclasses.replace(runs[1], label="unknown", controller="lqr")]
    assert len({s[0] for s in _styles(many)}) == 5


def test_ctc_only_run_skips_fig4(tmp_path: Path, runs: list[RunSeries]) -> None:
    from ftc_arm_ros.analysis.plots import write_figures

    paths = write_figures(runs[1:], tmp_path)
    assert [p.name for p in paths] == ["fig3_tracking.png", "fig5_comparison.png"]
    assert not (tmp_path / "fig4_alpha_hat.png").exists()


def test_run_without_fault_plots_too(tmp_path: Path) -> None:
    from ftc_arm_ros.analysis.plots import write_figures

    sc = scenario_with(fault_injector__fault_time=-1.0, trajectory_generator__duration=3.0)
    runs = [series_from_trace(simulate(sc, c).trace, c, sc.fault.fault_time) for c in ("ftc", "ctc")]
    assert not runs[0].has_fault
    for p in write_figures(runs, tmp_path):
        _assert_png(p)


# --- errors ----------------------------------------------------------------------------


def test_empty_runs_are_refused_naming_the_argument(tmp_path: Path) -> None:
    from ftc_arm_ros.analysis.plots import fig3_tracking, fig5_comparison, write_figures

    for call in (lambda: fig3_tracking([], tmp_path / "x.png"), lambda: fig5_comparison([], tmp_path / "x.png"),
                 lambda: write_figures([], tmp_path)):
        with pytest.raises(PlotError, match=r"^runs: no run given"):
            call()
    assert issubclass(PlotError, ValueError)
    assert not list(tmp_path.iterdir())


def test_bad_runs_arguments(tmp_path: Path, runs: list[RunSeries]) -> None:
    from ftc_arm_ros.analysis.plots import fig3_tracking, fig5_comparison, write_figures

    with pytest.raises(PlotError, match=r"runs: .*single RunSeries"):
        fig3_tracking(runs[0], tmp_path / "x.png")  # type: ignore[arg-type]
    with pytest.raises(PlotError, match=r"runs\[1\]: expected a RunSeries, got dict"):
        fig5_comparison([runs[0], {}], tmp_path / "x.png")  # type: ignore[list-item]
    with pytest.raises(PlotError, match=r"runs: labels must be distinct.*'FTC \(proposed\)'"):
        fig3_tracking([runs[0], runs[0]], tmp_path / "x.png")
    moved = dataclasses.replace(runs[1], fault_time=5.0)
    with pytest.raises(PlotError, match=r"runs: .*different fault_time"):
        fig5_comparison([runs[0], moved], tmp_path / "x.png")
    (tmp_path / "file").write_text("")
    with pytest.raises(PlotError, match=r"out_dir: .* not a directory"):
        write_figures(runs, tmp_path / "file")


def test_fig4_needs_an_estimate_and_a_positive_band(tmp_path: Path, runs: list[RunSeries]) -> None:
    from ftc_arm_ros.analysis.plots import fig4_alpha

    with pytest.raises(PlotError, match=r"^run: 'no FTC \(CTC\)' \(controller 'ctc'\) has no alpha_hat"):
        fig4_alpha(runs[1], tmp_path / "x.png")
    for band in (0.0, -0.1, float("nan"), "wide"):
        with pytest.raises(PlotError, match=r"^band: expected a positive number"):
            fig4_alpha(runs[0], tmp_path / "x.png", band=band)  # type: ignore[arg-type]
    with pytest.raises(PlotError, match=r"^run: expected a RunSeries"):
        fig4_alpha(runs, tmp_path / "x.png")  # type: ignore[arg-type]
    assert not (tmp_path / "x.png").exists()


def test_run_series_checks_its_arrays(runs: list[RunSeries]) -> None:
    base = runs[0]
    with pytest.raises(PlotError, match=r"RunSeries\.qdot: has 10 samples, t has 10001"):
        dataclasses.replace(base, qdot=base.qdot[:10])
    with pytest.raises(PlotError, match=r"RunSeries\.alpha_hat: has 5 samples"):
        dataclasses.replace(base, alpha_hat=base.alpha_hat[:5] if base.alpha_hat is not None else None)
    with pytest.raises(PlotError, match=r"RunSeries\.u: expected shape \(N, 2\), got \(10001,\)"):
        dataclasses.replace(base, u=base.u[:, 0])
    with pytest.raises(PlotError, match=r"RunSeries\.t: .*strictly increasing"):
        dataclasses.replace(base, t=base.t[::-1])
    with pytest.raises(PlotError, match=r"RunSeries\.t: expected a 1-D array of at least 2"):
        one = np.zeros((1, 2))
        RunSeries("x", "ftc", np.zeros(1), q=one, qdot=one, q_d=one, qdot_d=one, u=one)
    with pytest.raises(PlotError, match=r"RunSeries\.label"):
        dataclasses.replace(base, label="")
    with pytest.raises(PlotError, match=r"RunSeries\.fault_time"):
        dataclasses.replace(base, fault_time=float("inf"))


# --- run records -----------------------------------------------------------------------


def test_series_from_trace(paper: Scenario, runs: list[RunSeries], traces: dict[str, Trace]) -> None:
    ftc, ctc = runs
    tr = traces["ftc"]
    assert (ftc.label, ftc.controller, ftc.fault_time) == ("FTC (proposed)", "ftc", 4.0)
    assert ctc.label == "no FTC (CTC)" and ctc.alpha_hat is None
    np.testing.assert_array_equal(ftc.q_d, tr.q_ref)
    np.testing.assert_array_equal(ftc.u, tr.u)
    assert ftc.alpha_hat is not None and ftc.alpha_true is not None
    np.testing.assert_array_equal(ftc.alpha_hat, tr.alpha_hat)
    np.testing.assert_array_equal(ftc.alpha_true[-1], paper.fault.alpha_fault)
    assert not ftc.q.flags.writeable
    np.testing.assert_array_equal(ftc.e_q, tr.q - tr.q_ref)
    assert series_from_trace(tr, "ctc", 4.0, estimates=True, label="mine").alpha_hat is not None


def _bag_from_trace(tr: Trace, fault_time: float, alpha_fault: tuple[float, ...]) -> BagData:
    """What a graph run records, built by hand: a /joint_states sample per step plus extra
    ones (another stamp), reference and alpha_hat per step, alpha published twice."""
    ns = np.round(tr.t * 1e9).astype(np.int64)
    extra = ns[:-1] + 500_000  # a plant sample between steps, not a control step
    js_ns = np.concatenate([ns, extra])
    order = np.argsort(js_ns, kind="stable")
    pad = np.full((extra.size, 2), 9.0)
    js = JointStates(js_ns[order], js_ns[order] / 1e9, np.vstack([tr.q, pad])[order],
                     np.vstack([tr.qdot, pad])[order], np.vstack([tr.tau, pad])[order], ("joint1", "joint2"))
    ref = ReferenceSeries(ns, ns / 1e9, tr.q_ref, tr.qdot_ref, tr.u, ("joint1", "joint2"))
    fault_ns = round(fault_time * 1e9)
    eff = Series(np.array([0, fault_ns]), np.array([0.0, fault_time]), np.array([[1.0, 1.0], alpha_fault]))
    empty = Series(np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 0)))
    return BagData(Path("/nowhere/bag"), MappingProxyType({}), js, ref, Series(ns, ns / 1e9, tr.alpha_hat), eff,
                   empty, schedules=NO_SCHEDULES, derived_times=False)


def test_series_from_bag_agrees_with_the_trace(paper: Scenario, traces: dict[str, Trace]) -> None:
    tr = traces["ftc"]
    tf = paper.fault.fault_time
    from_bag = series_from_bag(_bag_from_trace(tr, tf, paper.fault.alpha_fault), "ftc", tf)
    from_trace = series_from_trace(tr, "ftc", tf)
    assert (from_bag.label, from_bag.controller, from_bag.fault_time) == (
        from_trace.label, from_trace.controller, from_trace.fault_time)
    for name in ("t", "q", "qdot", "q_d", "qdot_d", "u", "alpha_hat", "alpha_true", "q_measured", "qdot_measured"):
        np.testing.assert_allclose(getattr(from_bag, name), getattr(from_trace, name), rtol=0, atol=1e-12,
                                   err_msg=name)


def test_series_from_bag_refuses_misaligned_bags(paper: Scenario, traces: dict[str, Trace]) -> None:
    data = _bag_from_trace(traces["ftc"], 4.0, (0.5, 0.7))
    js = data.joint_states
    keep = js.t_ns != data.reference.t_ns[7]
    holed = dataclasses.replace(data, joint_states=JointStates(js.t_ns[keep], js.t[keep], js.q[keep],
                                                               js.qdot[keep], js.effort[keep], js.names))
    with pytest.raises(BagError, match=r"/nowhere/bag: 1 control steps have no /joint_states.*0\.007 s"):
        series_from_bag(holed, "ftc", 4.0)
    ah = data.alpha_hat
    short = dataclasses.replace(data, alpha_hat=Series(ah.t_ns[:-3], ah.t[:-3], ah.values[:-3]))
    with pytest.raises(BagError, match=r"/nowhere/bag: 9998 alpha_hat messages for 10001 answered control steps"):
        series_from_bag(short, "ftc", 4.0)
    assert series_from_bag(short, "ctc", 4.0).alpha_hat is None  # not needed, not checked


def test_true_alpha_without_a_schedule_is_the_last_value_at_or_before_each_step() -> None:
    steps = np.array([0, 10, 20, 30, 40])
    eff = Series(np.array([10, 30]), np.array([1e-8, 3e-8]), np.array([[0.9, 0.8], [0.5, 0.7]]))
    none = Series(np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 0)))
    np.testing.assert_array_equal(
        true_alpha(steps, NO_SCHEDULES, eff), [[1, 1], [0.9, 0.8], [0.9, 0.8], [0.5, 0.7], [0.5, 0.7]])
    np.testing.assert_array_equal(true_alpha(steps, NO_SCHEDULES, none), np.ones((5, 2)))


def test_series_from_a_recorded_run_agrees_with_the_core(tmp_path: Path) -> None:
    from ftc_arm_ros.graph import Progress, run_composed

    duration = 4.5
    run_composed(PAPER_YAML, ["ftc_controller:controller:=ftc", f"trajectory_generator:duration:={duration}"],
                 Progress(duration=duration, out=None), tmp_path / "bag")
    sc = scenario_with(trajectory_generator__duration=duration)
    tf = sc.fault.fault_time
    ours = series_from_bag(read_bag(tmp_path / "bag"), "ftc", tf)
    core = series_from_trace(simulate(sc, "ftc").trace, "ftc", tf)
    np.testing.assert_allclose(ours.t, core.t, rtol=0, atol=1e-12)
    for name in ("q", "qdot", "q_d", "qdot_d"):
        np.testing.assert_allclose(getattr(ours, name), getattr(core, name), rtol=0, atol=1e-9, err_msg=name)
    np.testing.assert_allclose(ours.u, core.u, rtol=0, atol=1e-6)
    assert ours.alpha_hat is not None and core.alpha_hat is not None
    np.testing.assert_allclose(ours.alpha_hat, core.alpha_hat, rtol=0, atol=1e-9)
    assert ours.alpha_true is not None and core.alpha_true is not None
    # the timeline was sent ahead of its fault: the bag's replay is the plant's, step for step
    np.testing.assert_array_equal(ours.alpha_true, core.alpha_true)


# --- matplotlib stays out of the rest of the package -----------------------------------


def test_runs_and_cli_import_without_matplotlib() -> None:
    code = ("import sys; import ftc_arm_ros.analysis.runs, ftc_arm_ros.analysis.report, ftc_arm_ros.cli; "
            "loaded = sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib'); "
            "print(loaded); sys.exit(1 if loaded else 0)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    check = ("import sys, ftc_arm_ros.analysis.plots as p; "
             "print(p.__file__); assert 'matplotlib' in sys.modules; assert 'matplotlib.pyplot' not in sys.modules")
    proc = subprocess.run([sys.executable, "-c", check], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.strip().startswith(str(REPO))
