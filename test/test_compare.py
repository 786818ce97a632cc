"""ftc_arm compare: its statistics against independent truths, the budget flag, the torque-limit rule, a small run.

The Wilson interval is checked against published values and against the roots of its defining
quadratic (solved by numpy, not by the closed form the module uses); the bootstrap against the
sample median and its shrinking with n; the paired ratio on synthetic data whose answer is known;
the end-to-end run against results.csv read back with the csv module.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from ftc_arm_ros.cli import main
from ftc_arm_ros.core.batch import BatchResult, simulate_batch
from ftc_arm_ros.core.config import Scenario
from ftc_arm_ros.core.lawplugin import EffectiveGains
from ftc_arm_ros.sweep import Campaign, CampaignError, SweepError, campaign_from_mapping, load_campaign
from ftc_arm_ros.sweep.compare import (
    COMPARE_JSON,
    COMPARE_MD,
    COMPARE_PNG,
    BudgetFlag,
    CompareError,
    bootstrap_median,
    budget_flags,
    check_torque_limit,
    flag_summary,
    law_gains,
    paired,
    run_compare,
    stream,
    wilson,
    z_score,
)

from .conftest import PAPER_YAML

pytestmark = pytest.mark.unit

SHORT: dict[str, list[Any]] = {"trajectory_generator.duration": [1.0], "fault_injector.fault_time": [0.5]}
"""A run of 1 s with the fault at 0.5 s: milliseconds of batch engine."""
LIMIT = [[60.0, 30.0]]


def campaign(grid: dict[str, Any] | None = None, **extra: Any) -> Campaign:
    body: dict[str, Any] = {"base": str(PAPER_YAML), "controllers": ["ftc", "ctc"],
                            "grid": {**SHORT, **(grid if grid is not None else {"arm_plant.torque_limit": LIMIT})},
                            **extra}
    return campaign_from_mapping(body)


# --- Wilson --------------------------------------------------------------------------------------


def wilson_by_roots(k: int, n: int, z: float) -> tuple[float, float]:
    """The Wilson bounds as the roots of (k/n - p)^2 = z^2 p (1 - p) / n, a quadratic in p."""
    ph = k / n
    roots = np.roots([1 + z * z / n, -(2 * ph + z * z / n), ph * ph])
    lo, hi = sorted(float(np.real(r)) for r in roots)
    return max(lo, 0.0), min(hi, 1.0)


def test_wilson_matches_published_values() -> None:
    # 0/10 and 10/10 at 95 %: [0, z^2 / (n + z^2)] = [0, 0.2775] and its mirror; 5/10: [0.2366, 0.7634]
    for k, lo, hi in ((0, 0.0, 0.2775), (10, 0.7225, 1.0), (5, 0.2366, 0.7634)):
        got = wilson(k, 10)
        assert got.value == k / 10 and got.n == 10
        assert got.low == pytest.approx(lo, abs=5e-5) and got.high == pytest.approx(hi, abs=5e-5)
    assert wilson(0, 10).low == 0.0 and wilson(10, 10).high == 1.0  # exactly, not 1e-17 off
    none = wilson(0, 0)
    assert (none.value, none.low, none.high, none.n) == (None, 0.0, 1.0, 0)


@pytest.mark.parametrize(("confidence", "z"), [(0.90, 1.6448536269514722), (0.95, 1.959963984540054),
                                               (0.99, 2.5758293035489004)])
def test_wilson_equals_the_roots_of_its_quadratic(confidence: float, z: float) -> None:
    assert z_score(confidence) == pytest.approx(z, rel=1e-12)  # the normal quantiles of every table
    for n in (1, 7, 30, 1000):
        for k in sorted({0, 1, n // 3, n // 2, n - 1, n}):
            got = wilson(k, n, confidence)
            lo, hi = wilson_by_roots(k, n, z)
            assert got.low == pytest.approx(lo, abs=1e-9) and got.high == pytest.approx(hi, abs=1e-9), (k, n)
            mirror = wilson(n - k, n, confidence)  # k failures are n - k successes
            assert got.low == pytest.approx(1 - (mirror.high or 0.0), abs=1e-12)


def test_wilson_refuses_impossible_counts() -> None:
    for k, n in ((3, 2), (-1, 5), (0, -1)):
        with pytest.raises(ValueError, match="successes"):
            wilson(k, n)
    with pytest.raises(ValueError, match="confidence"):
        wilson(1, 2, 1.0)


# --- bootstrap -----------------------------------------------------------------------------------


def test_the_bootstrap_interval_holds_the_median_shrinks_with_n_and_is_reproducible() -> None:
    draws = np.random.default_rng(7).lognormal(mean=-7.0, sigma=1.0, size=4000)
    widths = []
    for n in (20, 200, 2000):
        sample = draws[:n]
        got = bootstrap_median(sample, 0.95, 1000, stream(0, f"test:{n}"))
        assert got.value == float(np.median(sample)) and got.n == n
        assert got.low is not None and got.high is not None
        assert got.low <= got.value <= got.high
        widths.append(got.high - got.low)
        again = bootstrap_median(sample, 0.95, 1000, stream(0, f"test:{n}"))
        assert (again.low, again.high) == (got.low, got.high)  # a fixed seed: the same interval
    assert widths[0] > 2 * widths[1] > 4 * widths[2]  # ~ 1/sqrt(n): about 3.2x per step
    # a wider confidence gives a wider interval on the same draws
    narrow = bootstrap_median(draws[:200], 0.5, 1000, stream(0, "w"))
    wide = bootstrap_median(draws[:200], 0.99, 1000, stream(0, "w"))
    assert wide.low is not None and wide.high is not None and narrow.low is not None and narrow.high is not None
    assert wide.low <= narrow.low and wide.high >= narrow.high


def test_diverged_runs_count_as_inf_in_the_median() -> None:
    finite = np.linspace(1.0, 2.0, 14)
    some = np.concatenate([finite, [math.inf] * 6])  # 30 % diverged: the median moves up, stays finite
    got = bootstrap_median(some, 0.95, 2000, stream(0, "a"))
    assert got.value == float(np.median(some)) and got.value is not None
    assert float(np.median(finite)) < got.value < math.inf
    assert got.high == math.inf  # resamples with half of them diverged exist: the bound says so
    most = np.concatenate([finite[:4], [math.inf] * 6])  # 60 % diverged: the median is inf
    got = bootstrap_median(most, 0.95, 2000, stream(0, "b"))
    assert got.value == math.inf and got.high == math.inf
    assert got.to_json()["value"] == "inf"
    empty = bootstrap_median([], 0.95, 100)
    assert (empty.value, empty.low, empty.high, empty.n) == (None, None, None, 0)
    with pytest.raises(ValueError, match="NaN"):
        bootstrap_median([1.0, math.nan])


# --- paired ---------------------------------------------------------------------------------------


def test_the_paired_ratio_is_exact_when_the_law_is_a_multiple_of_the_reference() -> None:
    reference = np.geomspace(1e-4, 1e-1, 40)  # the points differ 1000x; the law is 0.9x at each
    got = paired(0.9 * reference, reference, 0.95, 1000, stream(0, "p"))
    assert got.points == 40 and got.both_diverged == 0
    assert got.ratio.value == pytest.approx(0.9) and got.ratio.low == pytest.approx(0.9)
    assert got.ratio.high == pytest.approx(0.9)  # every resample of pairs: 0.9
    assert got.wins == 40 and got.win_rate.value == 1.0
    assert got.win_rate.low == pytest.approx(wilson_by_roots(40, 40, 1.959963984540054)[0], abs=1e-9)
    # unpaired, the two medians' intervals overlap: the pairing is what resolves 10 %
    a = bootstrap_median(0.9 * reference, 0.95, 1000, stream(0, "a"))
    b = bootstrap_median(reference, 0.95, 1000, stream(0, "b"))
    assert a.high is not None and b.low is not None and a.high > b.low


def test_the_paired_ratio_and_win_rate_on_mixed_points() -> None:
    reference = np.array([1.0, 2.0, 4.0, 8.0, 1.0, 1.0, 1.0, 1.0, 5.0, math.inf, math.inf, 3.0, math.nan])
    law = np.array([0.5, 1.0, 2.0, 4.0, 3.0, 3.0, 3.0, math.inf, 5.0, 2.0, math.inf, math.nan, 1.0])
    # points 0-3 ratio 0.5 (wins); 4-6 ratio 3 (losses); 7 the law diverged (inf, a loss); 8 a tie (1, no win);
    # 9 only the reference diverged (0, a win); 10 both diverged (left out); 11, 12 a run missing (left out)
    got = paired(law, reference, 0.95, 500, stream(0, "m"))
    assert got.points == 10 and got.both_diverged == 1
    assert got.wins == 5 and got.win_rate.value == 0.5
    ratios = [0.5, 0.5, 0.5, 0.5, 3.0, 3.0, 3.0, math.inf, 1.0, 0.0]
    assert got.ratio.value == float(np.median(ratios)) == 0.75
    assert got.ratio.low is not None and got.ratio.high is not None
    assert got.ratio.low <= 0.75 <= got.ratio.high
    zero = paired([0.0, 1.0], [0.0, 2.0], 0.95, 100)  # 0 / 0: the same, a ratio of 1
    assert zero.ratio.value == pytest.approx(0.75) and zero.wins == 1
    with pytest.raises(ValueError, match="one each per point"):
        paired([1.0], [1.0, 2.0])


# --- the equal feedback budget --------------------------------------------------------------------


FTC = EffectiveGains((40.0, 40.0), (10.43, 8.2133), (0.0, 0.0))


def test_the_budget_flags_what_exceeds_the_reference_by_more_than_the_tolerance() -> None:
    rls = EffectiveGains((10040.0, 1040.0), (10.43, 8.2133), (50000.0, 5000.0))
    flags = budget_flags(rls, FTC)
    assert [f.text() for f in flags] == [
        "stiffness x251 on joint 1", "stiffness x26 on joint 2",
        "integral 5e+04 on joint 1 where the reference has 0", "integral 5000 on joint 2 where the reference has 0"]
    assert flags[0].factor == pytest.approx(251.0) and flags[2].factor == math.inf
    assert flag_summary(flags) == ("stiffness x251 on joint 1, x26 on joint 2; "
                                   "integral 5e+04 on joint 1, 5000 on joint 2 where the reference has 0")
    smc = EffectiveGains((0.0, 40.0043), (19.44, 2.7068), (0.0, 0.0))  # ftsmc_fc on config/paper.yaml
    assert [f.text() for f in budget_flags(smc, FTC)] == ["damping x1.86 on joint 1"]
    assert budget_flags(FTC, FTC) == ()
    # the tolerance: 9 % over passes at 10 %, 11 % does not; at 0 any excess is flagged
    assert budget_flags(EffectiveGains((43.6, 40.0), FTC.damping, (0.0, 0.0)), FTC) == ()
    over = budget_flags(EffectiveGains((44.4, 40.0), FTC.damping, (0.0, 0.0)), FTC)
    assert over == (BudgetFlag("stiffness", 1, 44.4, 40.0),) and over[0].text() == "stiffness x1.11 on joint 1"
    assert len(budget_flags(EffectiveGains((40.001, 40.0), FTC.damping, (0.0, 0.0)), FTC, tolerance=0.0)) == 1
    # less feedback than the reference is never a flag, a zero against a zero neither
    assert budget_flags(EffectiveGains((0.0, 0.0), (0.0, 0.0), (0.0, 0.0)), FTC) == ()


def test_the_gains_are_the_laws_declared_ones_on_the_paper_base() -> None:
    gains = law_gains(campaign_from_mapping({"base": str(PAPER_YAML), "controllers": ["ftc", "ftc_rls", "pid_fc"],
                                             "grid": {"arm_plant.torque_limit": LIMIT}}))
    assert gains["ftc"].stiffness == (40.0, 40.0) and gains["ftc"].integral == (0.0, 0.0)
    assert gains["ftc_rls"].stiffness == (10040.0, 1040.0) and gains["ftc_rls"].integral == (50000.0, 5000.0)
    assert gains["pid_fc"].integral == (429.2, 3849.8)
    # a single-valued grid entry is a setting of every run: the budget follows it
    tuned = law_gains(campaign({"arm_plant.torque_limit": LIMIT, "ftc_controller.lambda": [[10.0, 10.0]]}))
    assert tuned["ftc"].stiffness == (80.0, 80.0)  # Ks Lambda = 8 x 10


# --- the torque limit rule ------------------------------------------------------------------------


TORQUE_REFUSALS: list[tuple[str, dict[str, Any], dict[str, Any], list[str]]] = [
    ("no limit", {}, {}, ["arm_plant.torque_limit is [0.0, 0.0], no limit on joint 1, 2",
                          "grid: arm_plant.torque_limit: [[60.0, 30.0]]"]),
    ("one joint without", {"arm_plant.torque_limit": [[60.0, 0.0]]}, {},
     ["arm_plant.torque_limit is [60.0, 0.0], no limit on joint 2"]),
    ("varied by the grid", {"arm_plant.torque_limit": [[60.0, 30.0], [50.0, 25.0]]}, {},
     ["arm_plant.torque_limit is varied by the campaign's grid (2 values)", "give it one value"]),
    ("drawn at random", {}, {"arm_plant.torque_limit": {"uniform": [[50.0, 25.0], [70.0, 35.0]]}},
     ["arm_plant.torque_limit is varied by the campaign's random (uniform)"]),
    ("the controller's varied", {"arm_plant.torque_limit": LIMIT,
                                 "ftc_controller.torque_limit": [[60.0, 30.0], [0.0, 0.0]]}, {},
     ["ftc_controller.torque_limit is varied by the campaign's grid (2 values)"]),
    ("the controller's another", {"arm_plant.torque_limit": LIMIT, "ftc_controller.torque_limit": [[50.0, 30.0]]},
     {}, ["ftc_controller.torque_limit is [50.0, 30.0] and arm_plant.torque_limit [60.0, 30.0]",
          "set ftc_controller.torque_limit to [60.0, 30.0] (or to all 0)"]),
]


@pytest.mark.parametrize(("case", "grid", "random", "words"), TORQUE_REFUSALS, ids=[r[0] for r in TORQUE_REFUSALS])
def test_a_comparison_without_one_torque_limit_is_refused_before_any_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str, grid: dict[str, Any], random: dict[str, Any],
        words: list[str]) -> None:
    extra = {"random": {"samples": 2, **random}} if random else {}
    with pytest.raises(CompareError) as err:
        check_torque_limit(campaign(grid, **extra))
    assert isinstance(err.value, SweepError)
    for w in words:
        assert w in str(err.value), str(err.value)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"base": str(PAPER_YAML), "controllers": ["ftc", "ctc"],
                                    "grid": {**SHORT, **grid}, **extra}))
    assert main(["compare", str(path), "--out", str(tmp_path / "out")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ftc_arm compare: error: ") and words[0] in lines[0]
    assert not (tmp_path / "out").exists()  # refused before the sweep made its folder


def test_one_limit_for_every_law_is_accepted() -> None:
    assert check_torque_limit(campaign()) == (60.0, 30.0)  # the controller's all 0: only the plant clips
    same = campaign({"arm_plant.torque_limit": LIMIT, "ftc_controller.torque_limit": LIMIT})
    assert check_torque_limit(same) == (60.0, 30.0)


# --- the compare: block ---------------------------------------------------------------------------


COMPARE_REFUSALS: list[tuple[object, str]] = [
    ({"reference": "pid_fc"}, "compare: reference: 'pid_fc' is not one of the campaign's controllers (ftc, ctc)"),
    ({"refrence": "ctc"}, "compare: unknown key 'refrence'; compare has reference, confidence, tolerance"),
    ({"confidence": 95}, "compare: confidence: expected a number between 0 and 1, e.g. 0.95 (got 95)"),
    ({"confidence": True}, "compare: confidence: expected a number between 0 and 1"),
    ({"tolerance": -0.1}, "compare: tolerance: expected a number >= 0, e.g. 0.1 for 10 % (got -0.1)"),
    ({"bootstrap": 10}, "compare: bootstrap: expected an integer >= 100 (resamples), e.g. 2000 (got 10)"),
    ({"bootstrap": 2000.0}, "compare: bootstrap: expected an integer >= 100"),
    ({"seed": -1}, "compare: seed: expected an integer >= 0 (got -1)"),
    ([1, 2], "compare: expected a mapping with keys reference, confidence, tolerance, bootstrap, seed"),
]


@pytest.mark.parametrize(("block", "message"), COMPARE_REFUSALS, ids=[m.split("(")[0] for _, m in COMPARE_REFUSALS])
def test_a_bad_compare_block_is_refused_naming_the_key(block: object, message: str) -> None:
    with pytest.raises(CampaignError) as err:
        campaign(compare=block)
    assert message in str(err.value), str(err.value)


def test_the_compare_block_leaves_the_fingerprint_and_defaults_to_the_first_law() -> None:
    plain = campaign()
    assert plain.compare is None
    told = campaign(compare={"reference": "ctc", "confidence": 0.9, "tolerance": 0, "bootstrap": 500, "seed": 3})
    assert told.fingerprint == plain.fingerprint  # resuming ignores how the results are read
    assert told.compare is not None and told.compare.to_json() == {
        "reference": "ctc", "confidence": 0.9, "tolerance": 0.0, "bootstrap": 500, "seed": 3}
    assert "compare" not in told.resolved()
    defaults = campaign(compare={})
    assert defaults.compare is not None and defaults.compare.reference == "ftc"
    assert (defaults.compare.confidence, defaults.compare.tolerance, defaults.compare.bootstrap,
            defaults.compare.seed) == (0.95, 0.1, 2000, 0)


# --- end to end -----------------------------------------------------------------------------------


def one_ctc_run_diverges(scenarios: Sequence[Scenario], controller: str) -> list[BatchResult]:
    """The batch engine, but ctc's first run of each batch (point 0) is reported diverged."""
    results = simulate_batch(scenarios, controller)
    if controller == "ctc":
        results[0] = BatchResult(controller=controller, report=None, diverged=True, stopped_at_s=0.3,
                                 reason="diverged (the test's engine)")
    return results


def fmt(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.3g}"


def table_row(md: str, law: str) -> list[str]:
    for line in md.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0].strip("*") == law:
            return cells
    raise AssertionError(f"no row of {law} in\n{md}")


def test_a_small_comparison_agrees_with_its_results_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    body = {"base": str(PAPER_YAML), "controllers": ["ftc", "ctc"],
            "grid": {**SHORT, "arm_plant.torque_limit": LIMIT, "ftc_controller.torque_limit": LIMIT},
            "random": {"samples": 5, "seed": 4, "arm_plant.link_masses": {"uniform": [[0.8, 0.64], [1.2, 0.96]]},
                       "arm_plant.position_noise_std": {"uniform": [[0.0, 0.0], [2.0e-4, 2.0e-4]]}},
            "compare": {"bootstrap": 400, "seed": 1}}
    out, path = tmp_path / "out", write(tmp_path, body)
    result = run_compare(load_campaign(path), out, engine=one_ctc_run_diverges, progress=None)
    for name in ("results.csv", "summary.json", "campaign.json", COMPARE_JSON, COMPARE_MD, COMPARE_PNG):
        assert (out / name).is_file(), name
    assert (out / COMPARE_PNG).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    with (out / "results.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 10
    rmse: dict[str, dict[str, float]] = {"ftc": {}, "ctc": {}}
    peak: dict[str, list[float]] = {"ftc": [], "ctc": []}
    for row in rows:
        point = row["run_id"].split("-")[0]
        diverged = row["diverged"] == "true"
        rmse[row["controller"]][point] = math.inf if diverged else float(row["rmse_q"])
        peak[row["controller"]].append(math.inf if diverged else float(row["peak_q"]))
    assert rmse["ctc"]["r000000"] == math.inf and sum(math.isinf(v) for v in rmse["ftc"].values()) == 0

    data = json.loads((out / COMPARE_JSON).read_text())
    md = (out / COMPARE_MD).read_text()
    assert data["reference"] == "ftc" and data["complete"] and data["torque_limit"] == [60.0, 30.0]
    assert data["bootstrap"]["resamples"] == 400 and data["bootstrap"]["seed"] == 1
    for law in ("ftc", "ctc"):
        values = list(rmse[law].values())
        entry = data["laws"][law]
        diverged = sum(math.isinf(v) for v in values)
        assert (entry["runs"], entry["diverged"], entry["refused"]) == (5, diverged, 0)
        assert entry["rmse_q"]["value"] == (float(np.median(values)))
        assert entry["peak_q"]["value"] == float(np.median(peak[law]))
        cells = table_row(md, law)
        assert cells[1] == "5"
        assert cells[2].startswith(f"{100 * diverged / 5:.1f} [")
        assert cells[3].startswith(fmt(float(np.median(values))) + " [")
        assert cells[4].startswith(fmt(float(np.median(peak[law]))) + " [")
        low, high = float(entry["rmse_q"]["low"]), float(entry["rmse_q"]["high"])  # "inf" reads as inf
        assert low <= entry["rmse_q"]["value"] <= high
    # the paired figures of ctc against ftc, by hand from the rows
    ratios = [rmse["ctc"][p] / rmse["ftc"][p] for p in rmse["ftc"]]
    wins = sum(rmse["ctc"][p] < rmse["ftc"][p] for p in rmse["ftc"])
    pair = data["laws"]["ctc"]["paired"]
    assert pair["points"] == 5 and pair["wins"] == wins and pair["ratio"]["value"] == float(np.median(ratios))
    ctc = table_row(md, "ctc")
    assert ctc[5].startswith(fmt(float(np.median(ratios))) + " [")
    assert ctc[6].startswith(f"{100 * wins / 5:.1f} [")
    assert ctc[2] == "20.0 [3.6, 62.4]"  # 1 of 5, Wilson at 95 %
    assert data["laws"]["ftc"]["paired"] is None and table_row(md, "ftc")[-1] == "reference"
    assert ctc[-1] == "within" and data["laws"]["ctc"]["gains"]["stiffness"] == [40.0, 40.0]

    # the command: the same table, and a rerun resumes (nothing runs again) to the same compare.json
    before = (out / COMPARE_JSON).read_text()
    assert main(["compare", "--out", str(out), str(path)]) == 0
    printed = capsys.readouterr()
    assert result.comparison.table() in printed.out
    assert "ftc_arm compare: 10 runs (0 now)" in printed.err
    assert (out / COMPARE_JSON).read_text() == before


def write(tmp_path: Path, body: dict[str, Any]) -> Path:
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump(body, sort_keys=False))
    return path


def test_the_figure_draws_infinite_medians_and_bounds(tmp_path: Path) -> None:
    from ftc_arm_ros.sweep.compare_plots import write_compare_figure

    def law(value: object, high: object, flagged: bool) -> dict[str, Any]:
        return {"rmse_q": {"value": value, "low": 1e-4, "high": high, "n": 10}, "flagged": flagged,
                "diverged_rate": {"value": 0.6, "low": 0.31, "high": 0.83, "n": 10}}

    report = {"reference": "ftc", "confidence": 0.95, "points": 10, "torque_limit": [60.0, 30.0],
              "laws": {"ftc": law(2e-4, 3e-4, False), "ctc": law("inf", "inf", False), "x": law(1e-3, "inf", True),
                       "y": {**law(None, None, False), "diverged_rate": {"value": None, "low": 0.0, "high": 1.0,
                                                                          "n": 0}}}}
    path = write_compare_figure(report, tmp_path / "f" / COMPARE_PNG)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_command_shows_progress_under_its_own_name(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    body = {"base": str(PAPER_YAML), "controllers": ["ftc", "ctc"], "grid": {**SHORT, "arm_plant.torque_limit": LIMIT},
            "compare": {"reference": "ctc", "bootstrap": 100}}
    assert main(["compare", str(write(tmp_path, body)), "--out", str(tmp_path / "out"), "--no-plots"]) == 0
    printed = capsys.readouterr()
    assert "ftc_arm compare: 2/2 runs (100.0 %)" in printed.err and "ftc_arm sweep" not in printed.err
    assert "reference ctc, torque limit 60/30 N m" in printed.err
    assert "| **ctc** |" in printed.out and not (tmp_path / "out" / COMPARE_PNG).exists()
    assert json.loads((tmp_path / "out" / COMPARE_JSON).read_text())["reference"] == "ctc"


def test_the_statistics_module_imports_no_matplotlib() -> None:
    import ast

    import ftc_arm_ros.sweep.compare as module

    tree = ast.parse(Path(module.__file__ or "").read_text())
    top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    names = [a.name for n in top for a in n.names] + [n.module or "" for n in top if isinstance(n, ast.ImportFrom)]
    assert not [n for n in names if "matplotlib" in n or "compare_plots" in n]
