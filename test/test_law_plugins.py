"""The law registry and its refusals: every bad plugin named in one line, the working laws untouched.

Entry points are made here (``importlib.metadata.EntryPoint``) over modules written to a temporary
folder, and loaded by :func:`ftc_arm_ros.core.registry.load` as the real scan loads an installed
package's; a run-time failure is a law that misbehaves in a run.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftc_arm_ros.cli import main
from ftc_arm_ros.core import registry as law_registry
from ftc_arm_ros.core.batch import simulate_batch
from ftc_arm_ros.core.builtin_laws import BUILTINS
from ftc_arm_ros.core.errors import ConfigError, SimulationError
from ftc_arm_ros.core.lawplugin import EffectiveGains, LawPlugin, PluginError
from ftc_arm_ros.core.laws import BatchCtc, Sample
from ftc_arm_ros.core.params import CONTROLLER_NAMES, joints_param
from ftc_arm_ros.core.registry import Registry, load
from ftc_arm_ros.core.schema import controller_params
from ftc_arm_ros.core.simulation import simulate
from ftc_arm_ros.core.types import FloatArray

from .conftest import PAPER_YAML, paper_document, params, scenario_with

pytestmark = pytest.mark.unit

GROUP = law_registry.ENTRY_POINT_GROUP


def _gains(c: Any, inertia: tuple[float, ...]) -> EffectiveGains:
    zero = (0.0,) * len(inertia)
    return EffectiveGains(zero, zero, zero)


def _build(configs: Any, model: Any) -> BatchCtc:
    return BatchCtc(configs, model)


SIGMA = joints_param("sigma", (0.1, 0.1), "a test law's own parameter", low=0.0, required=False)
GOOD = LawPlugin("good", "a law of the tests", (SIGMA,), _build, _gains)


@pytest.fixture
def plugins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Callable[[str, str], metadata.EntryPoint]:
    """Write module ``name`` with ``source`` in a folder on sys.path; give an entry point maker."""
    monkeypatch.syspath_prepend(str(tmp_path))
    made: list[str] = []

    def make(name: str, source: str) -> metadata.EntryPoint:
        module = f"{name}_{tmp_path.name}_{len(made)}"  # a new module each time: sys.modules keeps old ones
        made.append(module)
        (tmp_path / f"{module}.py").write_text(source)
        return metadata.EntryPoint(name.removeprefix("mod_"), f"{module}:LAW", GROUP)

    return make


def _module(body: str) -> str:
    return ("from ftc_arm_ros.core.lawplugin import LawPlugin, EffectiveGains\n"
            "from ftc_arm_ros.core.params import ParamSpec, joints_param\n"
            "from test.test_law_plugins import _build, _gains\n" + body)


def test_the_package_registers_its_own_laws_through_the_entry_point_group() -> None:
    eps = [ep for ep in metadata.entry_points(group=GROUP) if ep.name in CONTROLLER_NAMES]
    assert sorted(ep.name for ep in eps) == sorted(CONTROLLER_NAMES)  # setup.py declares each, by that name
    laws = load()
    assert laws.names()[:len(CONTROLLER_NAMES)] == CONTROLLER_NAMES and not laws.notes
    assert all(laws.laws[n].builtin and laws.laws[n].plugin is p for n, p in zip(CONTROLLER_NAMES, BUILTINS,
                                                                                      strict=True))


def test_without_its_metadata_the_package_takes_its_laws_from_its_source_and_says_so() -> None:
    laws = load([])
    assert laws.names() == CONTROLLER_NAMES
    assert laws.notes and "not among ftc_arm_ros's installed entry points" in laws.notes[0]


def test_a_good_plugin_is_listed_and_its_parameter_joins_the_controller_schema(plugins: Any) -> None:
    laws = load([plugins("mod_good", _module("LAW = LawPlugin('good', 'a test law', (joints_param('sigma', "
                                              "(0.1, 0.1), 'x', low=0.0, required=False),), _build, _gains)\n"))])
    assert laws.names()[-1] == "good" and not laws.broken
    assert [s.name for s in laws.params()].count("sigma") == 1
    assert "sigma" in [s.name for s in controller_params(laws)]
    assert "good" in controller_params(laws)[0].description


BAD = [
    ("not found", None, "importing no_such_module_for_ftc_arm:LAW failed: ModuleNotFoundError"),
    ("import fails", "raise RuntimeError('the plugin cannot start')", "failed: RuntimeError: the plugin cannot start"),
    ("import exits", "raise SystemExit(3)", "failed: SystemExit: 3"),
    ("no such attribute", "OTHER = 1", "AttributeError"),
    ("not a plugin", "LAW = object()", "the entry point gives a object, not an ftc_arm_ros.core.lawplugin.LawPlugin"),
    ("a name of another", "LAW = LawPlugin('other', 'x', (), _build, _gains)",
     "the plugin calls itself 'other'; the entry point and the plugin must use one name"),
    ("an empty summary", "LAW = LawPlugin('bad', ' ', (), _build, _gains)", "summary must be a non-empty string"),
    ("params not specs", "LAW = LawPlugin('bad', 'x', ({'name': 'k'},), _build, _gains)",
     "params must be a tuple of ftc_arm_ros.core.params.ParamSpec"),
    ("a parameter of the node", "LAW = LawPlugin('bad', 'x', (joints_param('torque_limit', (0.0, 0.0), 'x', "
     "required=False),), _build, _gains)", "parameter 'torque_limit' is ftc_controller's own"),
    ("a default out of its own range", "LAW = LawPlugin('bad', 'x', (joints_param('k', (-1.0, 1.0), 'x', low=0.0, "
     "required=False),), _build, _gains)", "default of k: an element is out of range"),
    ("a required parameter", "LAW = LawPlugin('bad', 'x', (joints_param('k', (1.0, 1.0), 'x'),), _build, _gains)",
     "parameter 'k' is required (required=True)"),
    ("a parameter twice", "P = joints_param('k', (1.0, 1.0), 'x', required=False)\n"
     "LAW = LawPlugin('bad', 'x', (P, P), _build, _gains)", "declares parameter 'k' twice"),
    ("a shared name, another spec", "LAW = LawPlugin('bad', 'x', (joints_param('lambda', (2.0, 2.0), 'x', "
     "required=False),), _build, _gains)", "parameter 'lambda' is declared differently by law 'ftc'"),
    ("a bad parameter name", "LAW = LawPlugin('bad', 'x', (ParamSpec('K-p', 'double', 1.0, 'x', required=False),), "
     "_build, _gains)", "parameter name 'K-p' is not a ROS parameter name"),
    ("not callable", "LAW = LawPlugin('bad', 'x', (), 'build', _gains)", "build must be callable"),
]


@pytest.mark.parametrize(("case", "body", "reason"), BAD, ids=[b[0] for b in BAD])
def test_a_bad_plugin_is_kept_aside_with_its_reason_and_the_others_still_load(plugins: Any, case: str,
                                                                              body: str | None, reason: str) -> None:
    ep = (metadata.EntryPoint("bad", "no_such_module_for_ftc_arm:LAW", GROUP) if body is None
          else plugins("mod_bad", _module(body)))
    good = plugins("mod_good", _module("LAW = LawPlugin('good', 'x', (), _build, _gains)\n"))
    laws = load([ep, good])
    assert "bad" not in laws.laws and "good" in laws.laws and set(CONTROLLER_NAMES) <= set(laws.laws)
    broken = laws.broken["bad"]
    assert reason in broken.reason and "\n" not in broken.reason
    with pytest.raises(PluginError) as refused:
        laws.get("bad")
    message = str(refused.value)
    assert message.startswith("controller: law 'bad' (an unknown distribution (") and reason in message
    assert "\n" not in message


def test_a_second_law_of_a_taken_name_is_refused_and_the_first_kept(plugins: Any) -> None:
    laws = load([plugins("mod_ftc", _module("LAW = LawPlugin('ftc', 'an impostor', (), _build, _gains)\n"))])
    assert laws.laws["ftc"].plugin is BUILTINS[0]
    assert any("the name 'ftc' is taken by ftc_arm_ros" in b.reason for b in laws.broken.values())


def test_an_unknown_law_is_refused_with_the_installed_ones_and_how_to_get_more() -> None:
    with pytest.raises(PluginError, match=r"unknown law 'lqr'; installed: ftc, ctc, .*ftc_arm laws lists them"):
        load().get("lqr")


# --- laws that misbehave in a run ----------------------------------------------------------------


def _misbehaving(name: str, command: Callable[[BatchCtc, FloatArray, FloatArray, Sample], Any],
                 build: Callable[..., Any] | None = None) -> LawPlugin:
    class Misbehaving(BatchCtc):
        def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> Any:
            return command(self, q, v, ref)

    Misbehaving.name = name
    return LawPlugin(name, "a law that misbehaves", (), build or (lambda c, m: Misbehaving(c, m)), _gains)


def _late(u: Callable[[BatchCtc, FloatArray, FloatArray, Sample], Any]) -> Callable[..., Any]:
    """ctc's command until t = 0.5 s, then ``u``."""
    def command(law: BatchCtc, q: FloatArray, v: FloatArray, ref: Sample) -> Any:
        return BatchCtc.command(law, q, v, ref) if ref.t < 0.5 else u(law, q, v, ref)
    return command


def _raise(law: BatchCtc, q: FloatArray, v: FloatArray, ref: Sample) -> Any:
    raise ZeroDivisionError("the law divided by zero")


MISBEHAVING = {
    "raises": (_late(_raise), r"raises: its command raised ZeroDivisionError: the law divided by zero at t = 0.5 s"),
    "shape": (_late(lambda law, q, v, ref: np.zeros((q.shape[0], 3))),
              r"shape: its command returned an array of shape \(\d+, 3\) and dtype float64 at t = 0.5 s; "
              r"expected a float array of shape \(\d+, 2\) \(runs, joints\)"),
    "listed": (_late(lambda law, q, v, ref: [1.0, 2.0]), r"listed: its command returned a list at t = 0.5 s"),
    "nan": (_late(lambda law, q, v, ref: np.full(q.shape, math.nan)),
            r"nan: its command is not finite at t = 0.5 s \(command \[nan, nan\]\)"),
}


@pytest.fixture
def installed(monkeypatch: pytest.MonkeyPatch) -> Callable[[LawPlugin], None]:
    """Put laws beside the installed ones in this process's registry (monkeypatch restores it)."""

    def add(plugin: LawPlugin) -> None:
        current = law_registry.registry()
        laws = dict(current.laws) | {plugin.name: law_registry.Installed(plugin, "the tests", False)}
        monkeypatch.setattr(law_registry, "_REGISTRY", Registry(laws, dict(current.broken)))

    return add


@pytest.mark.parametrize("name", sorted(MISBEHAVING))
def test_a_law_that_misbehaves_stops_its_run_with_the_reason(installed: Any, name: str) -> None:
    command, reason = MISBEHAVING[name]
    installed(_misbehaving(name, command))
    sc = scenario_with(trajectory_generator__duration=1.0, fault_injector__fault_time=0.2)
    with pytest.raises(SimulationError, match=reason) as stopped:
        simulate(sc, name)
    assert stopped.value.at == pytest.approx(0.5)
    # the batch engine stops every run of the batch alike, and the runs of other laws not at all
    results = simulate_batch([sc, sc], name)
    assert all(r.diverged and r.stopped_at_s == pytest.approx(0.5) for r in results)
    assert all(re.search(reason, r.reason) for r in results)
    assert not simulate_batch([sc], "ctc")[0].diverged


def test_a_law_whose_build_fails_or_gives_no_law_is_refused_before_any_step(installed: Any) -> None:
    def explode(configs: Any, model: Any) -> Any:
        raise KeyError("sigma")

    installed(_misbehaving("unbuilt", _raise, build=explode))
    installed(_misbehaving("hollow", _raise, build=lambda c, m: object()))
    sc = scenario_with(trajectory_generator__duration=0.1)
    with pytest.raises(PluginError, match=r"law 'unbuilt': building it failed: KeyError: 'sigma'"):
        simulate(sc, "unbuilt")
    with pytest.raises(PluginError, match=r"law 'hollow': build gave a object without name, STATE, KNOWS_FAULT"):
        simulate_batch([sc], "hollow")


def test_the_cli_refuses_a_broken_law_in_one_line_with_exit_2(installed: Any, monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    current = law_registry.registry()
    broken = law_registry.Broken("halfway", "halfway 1.0 (halfway:LAW)", "importing halfway:LAW failed: "
                                 "ImportError: no module named scipy")
    monkeypatch.setattr(law_registry, "_REGISTRY", Registry(dict(current.laws), {"halfway": broken}))
    for argv in (["sim", "--config", str(PAPER_YAML), "--controller", "halfway"],
                 ["sim", "--config", str(PAPER_YAML), "--controller", "nosuch"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("ftc_arm sim: error: ") and "Traceback" not in err
    assert main(["laws", "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert listing["broken"] == [{"name": "halfway", "source": "halfway 1.0 (halfway:LAW)",
                                  "reason": broken.reason}]
    assert [law["name"] for law in listing["laws"]] == list(current.names())


def test_a_plugin_parameter_is_checked_like_a_built_in_one(installed: Any) -> None:
    installed(GOOD)
    doc = paper_document()
    params(doc, "ftc_controller").update(controller="good", sigma=[0.2, -1.0])
    from ftc_arm_ros.core.config import scenario_from_mapping

    with pytest.raises(ConfigError, match=r"ftc_controller\.sigma: an element is out of range \(got \[0\.2, -1\.0\]\)"):
        scenario_from_mapping(doc, "test")
    params(doc, "ftc_controller")["sigma"] = [0.2, 0.3]
    sc = scenario_from_mapping(doc, "test")
    assert sc.controller.controller == "good" and sc.controller.param("sigma") == (0.2, 0.3)


def test_without_the_plugin_its_parameter_is_unknown_and_the_message_says_why() -> None:
    doc = paper_document()
    params(doc, "ftc_controller")["sigma"] = [0.2, 0.3]
    from ftc_arm_ros.core.config import scenario_from_mapping

    with pytest.raises(ConfigError, match=r"ftc_controller\.sigma: unknown parameter; .*once the package of that law "
                                          r"is installed: ftc_arm laws"):
        scenario_from_mapping(doc, "test")


def test_declared_gains_of_the_paper_laws_are_the_budget_of_docs_comparison_methods() -> None:
    # docs/comparison_methods.md: stiffness Ks Lambda = 40, damping Ks + Lambda M_ii(0) = 10.43 / 8.21
    from ftc_arm_ros.core.registry import effective_gains

    sc = scenario_with()
    m11 = 1.0 * 0.5 ** 2 / 3 + 0.8 * (0.5 ** 2 + 0.4 ** 2 / 3 + 0.5 * 0.4)  # uniform rods at q2 = 0
    m22 = 0.8 * 0.4 ** 2 / 3
    ftc = effective_gains("ftc", sc.controller, (0.0, 0.0))
    assert ftc.stiffness == pytest.approx((40.0, 40.0)) and ftc.integral == (0.0, 0.0)
    assert ftc.damping == pytest.approx((8.0 + 5.0 * m11, 8.0 + 5.0 * m22))
    rls = effective_gains("ftc_rls", sc.controller, (0.0, 0.0))
    assert rls.stiffness == pytest.approx((10040.0, 1040.0)) and rls.integral == pytest.approx((50000.0, 5000.0))
    assert effective_gains("ctc_i", sc.controller, (0.0, 0.0)) == dataclasses.replace(rls, note="")
