"""Figs. 3-5 of an arm of any joint count: ``ftc_arm sim --plots`` and the figures' panels per joint.

The truths are the core's traces: each panel's curves must be the trace's column of its joint,
and each joint must have its own panels. Runs are short (2 s, the fault at 1 s).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ftc_arm_ros.analysis.errors import PlotError
from ftc_arm_ros.analysis.runs import RunSeries, series_from_trace
from ftc_arm_ros.cli import main
from ftc_arm_ros.core import load_scenario
from ftc_arm_ros.core.config import Scenario
from ftc_arm_ros.core.simulation import Trace, simulate

from .conftest import PAPER_YAML, REPO, params
from .test_plots import PNG_SIGNATURE, _assert_png

pytestmark = pytest.mark.unit

THREE_DOF = REPO / "config" / "three_dof.yaml"
PANDA = REPO / "config" / "panda.yaml"
DURATION = 2.0
FAULT_NS = 1_000_000_000
LAWS = ("ftc", "ctc")


def short(config: Path) -> Scenario:
    """The shipped scenario cut to 2 s, its fault at 1 s."""
    sc = load_scenario(config)
    return dataclasses.replace(sc, duration=DURATION, fault=dataclasses.replace(sc.fault, fault_time_ns=FAULT_NS))


def short_config(config: Path, folder: Path) -> Path:
    """The same scenario as a parameter file: 2 s, fault at 1 s, the URDF path made absolute."""
    doc: dict[str, Any] = yaml.safe_load(config.read_text())
    params(doc, "trajectory_generator")["duration"] = DURATION
    params(doc, "fault_injector")["fault_time"] = FAULT_NS * 1e-9
    plant = params(doc, "arm_plant")
    if plant.get("robot_description"):
        plant["robot_description"] = str((config.parent / plant["robot_description"]).resolve())
    out = folder / config.name
    out.write_text(yaml.safe_dump(doc))
    return out


@pytest.fixture(scope="module")
def arms() -> dict[str, tuple[Scenario, dict[str, Trace]]]:
    """Each arm's short scenario and its traces for ftc and ctc."""
    out = {}
    for name, config in (("paper", PAPER_YAML), ("three_dof", THREE_DOF), ("panda", PANDA)):
        sc = short(config)
        out[name] = (sc, {law: simulate(sc, law).trace for law in LAWS})
    return out


def series(arm: tuple[Scenario, dict[str, Trace]]) -> list[RunSeries]:
    sc, traces = arm
    return [series_from_trace(traces[law], law, sc.fault.fault_time) for law in LAWS]


def panels(fig: Figure) -> dict[str, Axes]:
    """The figure's axes by title (titles are distinct in every figure)."""
    found = {ax.get_title(): ax for ax in fig.axes}
    assert len(found) == len(fig.axes), [ax.get_title() for ax in fig.axes]
    return found


def curves(ax: Axes, samples: int) -> list[tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]]:
    """(x, y) of the panel's curves over the run (not the fault line or the zero line)."""
    lines = [(np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float))
             for line in ax.get_lines()]
    return [(x, y) for x, y in lines if x.size == samples]


def spans(ax: Axes) -> tuple[range, range]:
    """The rows and columns of the figure's grid the panel covers."""
    spec = ax.get_subplotspec()
    assert spec is not None
    return spec.rowspan, spec.colspan


def cell(ax: Axes) -> tuple[int, int]:
    """(row, column) of the panel's top left in its figure's grid."""
    rows, cols = spans(ax)
    return rows.start, cols.start


# --- ftc_arm sim --plots ----------------------------------------------------------------------


@pytest.mark.parametrize("config", [PAPER_YAML, THREE_DOF, PANDA], ids=lambda p: p.stem)
def test_sim_plots_writes_the_figures_of_every_arm(config: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    import ftc_arm_ros.cli.sim as sim

    calls: list[str] = []

    def counted(scenario: Scenario, law: str) -> Any:
        calls.append(law)
        return simulate(scenario, law)

    monkeypatch.setattr(sim, "simulate", counted)
    out = tmp_path / "figs"
    assert main(["sim", "--config", str(short_config(config, tmp_path)), "--controller", "ftc", "ctc",
                 "--plots", str(out), "--json"]) == 0
    assert calls == ["ftc", "ctc"]  # the figures come from the runs the tables have: no second run
    captured = capsys.readouterr()
    reports = json.loads(captured.out)  # stdout stays the JSON; the paths go to stderr
    assert [r["controller"] for r in reports] == ["ftc", "ctc"]
    names = ["fig3_tracking.png", "fig4_alpha_hat.png", "fig5_comparison.png"]
    assert sorted(p.name for p in out.iterdir()) == names
    assert "figures: " + ", ".join(str(out / n) for n in names) in captured.err
    for name in names:
        assert (out / name).read_bytes()[:8] == PNG_SIGNATURE
        _assert_png(out / name)


def test_sim_plots_draws_fig4_for_each_estimating_law(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import matplotlib.image

    out = tmp_path / "figs"
    assert main(["sim", "--config", str(short_config(THREE_DOF, tmp_path)), "--controller", "ftc", "ctc",
                 "ftc_rls", "--plots", str(out)]) == 0
    captured = capsys.readouterr()
    assert "Table 3 (t >= t_f)" in captured.out  # the tables are still printed
    names = ["fig3_tracking.png", "fig4_alpha_hat.png", "fig4_alpha_hat_ftc_rls.png", "fig5_comparison.png"]
    assert sorted(p.name for p in out.iterdir()) == names
    assert "figures: " + ", ".join(str(out / n) for n in names) in captured.err
    for name in names:
        _assert_png(out / name)
    ftc, rls = (matplotlib.image.imread(str(out / n)) for n in names[1:3])
    assert ftc.shape != rls.shape or not np.array_equal(ftc, rls)  # two laws, two estimates


def test_sim_plots_into_a_file_is_refused_before_any_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    import ftc_arm_ros.cli.sim as sim

    calls: list[str] = []
    monkeypatch.setattr(sim, "simulate", lambda scenario, law: calls.append(law))
    taken = tmp_path / "taken"
    taken.write_text("")
    assert main(["sim", "--config", str(PAPER_YAML), "--controller", "ftc", "--plots", str(taken)]) == 2
    err = capsys.readouterr().err
    assert f"ftc_arm sim: error: out_dir: {taken} exists and is not a directory" in err
    assert calls == []


# --- the panels per joint -------------------------------------------------------------------


def test_fig3_of_three_joints_has_a_column_per_joint(arms: dict[str, tuple[Scenario, dict[str, Trace]]]) -> None:
    from ftc_arm_ros.analysis.plots import draw_fig3

    sc, traces = arms["three_dof"]
    names = sc.joint_names
    assert len(names) == 3
    fig = draw_fig3(series(arms["three_dof"]), joint_names=names)
    assert len(fig.axes) == 3 * 3  # q, qdot, e for each joint
    by_title = panels(fig)
    samples = traces["ftc"].t.size
    for j, name in enumerate(names):
        pos, vel, err = (by_title[f"{name} {what}"] for what in ("position", "velocity", "position error"))
        assert [cell(ax) for ax in (pos, vel, err)] == [(0, j), (1, j), (2, j)]
        want_q = [traces["ftc"].q_ref[:, j], *(traces[law].q[:, j] for law in LAWS)]
        want_qdot = [traces["ftc"].qdot_ref[:, j], *(traces[law].qdot[:, j] for law in LAWS)]
        want_e = [traces[law].q[:, j] - traces[law].q_ref[:, j] for law in LAWS]
        for ax, want in ((pos, want_q), (vel, want_qdot), (err, want_e)):
            got = curves(ax, samples)
            assert len(got) == len(want)
            for (x, y), w in zip(got, want, strict=True):
                np.testing.assert_array_equal(x, traces["ftc"].t)
                np.testing.assert_array_equal(y, w)


def test_panda_figures_are_grids_of_three_columns(arms: dict[str, tuple[Scenario, dict[str, Trace]]]) -> None:
    from ftc_arm_ros.analysis.plots import draw_fig3, draw_fig4, draw_fig5

    sc, traces = arms["panda"]
    names = sc.joint_names
    assert names == tuple(f"panda_joint{j}" for j in range(1, 8))
    runs = series(arms["panda"])
    samples = traces["ftc"].t.size

    fig3 = panels(draw_fig3(runs, joint_names=names))
    assert len(fig3) == 7 * 3
    for j, name in enumerate(names):
        band, col = divmod(j, 3)
        assert cell(fig3[f"{name} position"]) == (3 * band, col)
        assert cell(fig3[f"{name} position error"]) == (3 * band + 2, col)
    np.testing.assert_array_equal(curves(fig3["panda_joint7 velocity"], samples)[2][1], traces["ctc"].qdot[:, 6])

    fig4 = panels(draw_fig4(runs[0], joint_names=names))
    assert len(fig4) == 7 * 2  # the whole run and the fault transient of each actuator
    for j, name in enumerate(names):
        top = fig4[f"{name}: estimate $\\hat\\alpha_{{{j + 1}}}$ vs true $\\alpha_{{{j + 1}}}$"]
        zoom = fig4[f"{name}: fault transient (zoom)"]
        band, col = divmod(j, 3)
        assert (cell(top), cell(zoom)) == ((2 * band, col), (2 * band + 1, col))
        (_, truth), (_, estimate) = curves(top, samples)
        np.testing.assert_array_equal(truth, traces["ftc"].alpha[:, j])
        np.testing.assert_array_equal(estimate, traces["ftc"].alpha_hat[:, j])
    assert np.all(traces["ftc"].alpha[-1] == sc.fault.alpha_fault)

    fig5 = panels(draw_fig5(runs, joint_names=names))
    assert len(fig5) == 7 + 1  # an error panel per joint and the RMSE bars
    for j, name in enumerate(names):
        ax = fig5[f"{name} position error"]
        assert cell(ax) == divmod(j, 3)
        floor = ax.get_ylim()[0]
        for (_, got), law in zip(curves(ax, samples), LAWS, strict=True):
            np.testing.assert_allclose(got, np.maximum(np.abs(traces[law].q[:, j] - traces[law].q_ref[:, j]), floor),
                                       rtol=0, atol=0)
    bars = next(ax for title, ax in fig5.items() if title.startswith("RMSE(q)"))
    assert spans(bars) == (range(3), range(3, 4))  # a column of its own, right of the joints' three
    assert len(bars.patches) == len(runs)  # the paper's Table 3 bars belong to its 2-joint arm only


def test_the_paper_figures_keep_their_layout(arms: dict[str, tuple[Scenario, dict[str, Trace]]]) -> None:
    from ftc_arm_ros.analysis.plots import draw_fig3, draw_fig4, draw_fig5

    runs = series(arms["paper"])
    fig3 = draw_fig3(runs)
    assert len(fig3.axes) == 6
    assert {cell(ax) for ax in fig3.axes} == {(r, c) for r in range(3) for c in range(2)}
    assert panels(fig3)["Joint 2 velocity"] is fig3.axes[3]
    assert tuple(fig3.get_size_inches()) == (12.0, 9.2)
    fig4 = draw_fig4(runs[0])
    assert len(fig4.axes) == 4 and "Actuator 1: fault transient (zoom)" in panels(fig4)
    no_fault = dataclasses.replace(runs[0], fault_time=-1.0)
    assert len(draw_fig4(no_fault).axes) == 2
    fig5 = draw_fig5(runs)
    assert len(fig5.axes) == 3
    assert [cell(ax) for ax in fig5.axes] == [(0, 0), (1, 0), (0, 1)]
    bars = panels(fig5)["RMSE(q) over t $\\geq$ 1 s"]
    assert len(bars.patches) == 2 * len(runs)  # ours and the paper's Table 3 value per method
    # the arm's names title the panels when given
    assert "joint1 position" in panels(draw_fig3(runs, joint_names=arms["paper"][0].joint_names))


def test_one_joint_draws_too(arms: dict[str, tuple[Scenario, dict[str, Trace]]]) -> None:
    from ftc_arm_ros.analysis.plots import draw_fig3, draw_fig4, draw_fig5

    def first_joint(run: RunSeries) -> RunSeries:
        cut = {f.name: getattr(run, f.name)[:, :1] for f in dataclasses.fields(run)
               if f.name != "t" and isinstance(getattr(run, f.name), np.ndarray)}
        return dataclasses.replace(run, **cut)

    runs = [first_joint(r) for r in series(arms["three_dof"])]
    assert runs[0].joints == 1
    assert (len(draw_fig3(runs).axes), len(draw_fig4(runs[0]).axes), len(draw_fig5(runs).axes)) == (3, 2, 2)


def test_joint_names_and_joint_counts_must_fit(arms: dict[str, tuple[Scenario, dict[str, Trace]]],
                                               tmp_path: Path) -> None:
    from ftc_arm_ros.analysis.plots import draw_fig3, draw_fig4, fig5_comparison, write_figures

    three = series(arms["three_dof"])
    with pytest.raises(PlotError, match=r"^joint_names: expected 3 non-empty names.*\['a', 'b'\]"):
        draw_fig3(three, joint_names=["a", "b"])
    with pytest.raises(PlotError, match=r"^joint_names: expected a sequence of 3 names, got str"):
        draw_fig4(three[0], joint_names="abc")
    with pytest.raises(PlotError, match=r"^runs: the runs have different numbers of joints \[2, 3\]"):
        fig5_comparison([series(arms["paper"])[0], three[1]], tmp_path / "x.png")
    with pytest.raises(PlotError, match=r"^joint_names: expected 3"):
        write_figures(three, tmp_path / "out", joint_names=["a"])
    assert not list(tmp_path.iterdir())  # refused before anything was written


def test_run_series_takes_n_columns_of_one_count(arms: dict[str, tuple[Scenario, dict[str, Trace]]]) -> None:
    run = series(arms["panda"])[0]
    assert run.joints == 7 and run.q.shape == (DURATION * 1000 + 1, 7)
    with pytest.raises(PlotError, match=r"^RunSeries\.u: expected shape \(N, 7\), got \(2001, 2\); q has 7 joints"):
        dataclasses.replace(run, u=run.u[:, :2])
    with pytest.raises(PlotError, match=r"^RunSeries\.alpha_true: expected shape \(N, 7\), got \(2001, 8\)"):
        dataclasses.replace(run, alpha_true=np.ones((run.t.size, 8)))
    with pytest.raises(PlotError, match=r"^RunSeries\.q: expected shape \(N, n\) with n >= 1 joints, got \(2001, 0\)"):
        dataclasses.replace(run, q=np.zeros((run.t.size, 0)))


def test_fig4_files_of_several_estimating_runs(arms: dict[str, tuple[Scenario, dict[str, Trace]]]) -> None:
    from ftc_arm_ros.analysis.plots import _fig4_names

    ftc, ctc = series(arms["paper"])
    rls = dataclasses.replace(ftc, controller="ftc_rls", label="rls")
    again = dataclasses.replace(ftc, label="ftc again")
    odd = dataclasses.replace(ftc, controller="my law/2", label="odd")
    runs = [ctc, ftc, rls, again, odd]
    assert [(r.label, n) for r, n in _fig4_names(runs, every=True)] == [
        (ftc.label, "fig4_alpha_hat.png"), ("rls", "fig4_alpha_hat_ftc_rls.png"),
        ("ftc again", "fig4_alpha_hat_ftc.png"), ("odd", "fig4_alpha_hat_my_law_2.png")]
    assert [n for _, n in _fig4_names(runs, every=False)] == ["fig4_alpha_hat.png"]
    assert _fig4_names([ctc], every=True) == []
