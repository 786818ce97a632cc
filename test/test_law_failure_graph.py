"""Plugin laws in the graph: one that fails mid-run stops the run with its reason (the bag closed and
marked), and one with a parameter has it declared and checked by ftc_controller.

The law is registered in this process's registry and the graph composed here, so ftc_controller
builds it as it builds an installed plugin (test_law_plugins.py checks the registry itself).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from ftc_arm_ros.analysis.bag import read_bag
from ftc_arm_ros.cli import main
from ftc_arm_ros.core import registry as law_registry
from ftc_arm_ros.core.lawplugin import EffectiveGains, LawPlugin
from ftc_arm_ros.core.laws import BatchCtc, Sample
from ftc_arm_ros.core.params import ParamSpec
from ftc_arm_ros.core.types import FloatArray

from .conftest import PAPER_YAML, params

pytestmark = pytest.mark.graph

FAILS_AT = 0.5


class Explodes(BatchCtc):
    """ctc until FAILS_AT, then an exception: a plugin's bug in the middle of a run."""

    name = "explodes"

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        if ref.t >= FAILS_AT:
            raise RuntimeError("the law's table has no entry for this state")
        return super().command(q, v, ref)


class Vanishes(BatchCtc):
    """ctc until FAILS_AT, then NaN: a law whose arithmetic broke down."""

    name = "vanishes"

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        u = super().command(q, v, ref)
        return u * np.nan if ref.t >= FAILS_AT else u


def _gains(c: Any, inertia: tuple[float, ...]) -> EffectiveGains:
    return EffectiveGains((0.0,) * len(inertia), (0.0,) * len(inertia), (0.0,) * len(inertia))


EXPLODES = LawPlugin("explodes", "ctc until it fails", (), lambda c, m: Explodes(c, m), _gains)
VANISHES = LawPlugin("vanishes", "ctc until it gives NaN", (), lambda c, m: Vanishes(c, m), _gains)
REASONS = {
    "explodes": f"explodes: its command raised RuntimeError: the law's table has no entry for this state "
                f"at t = {FAILS_AT:g} s",
    "vanishes": f"vanishes: its command is not finite at t = {FAILS_AT:g} s (command [nan, nan]",
}


@pytest.mark.parametrize("plugin", [EXPLODES, VANISHES], ids=["raises", "nan"])
def test_a_law_that_fails_mid_run_stops_the_run_with_its_reason(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                capfd: pytest.CaptureFixture[str],
                                                                plugin: LawPlugin) -> None:
    current = law_registry.registry()
    laws = dict(current.laws) | {plugin.name: law_registry.Installed(plugin, "the tests", False)}
    monkeypatch.setattr(law_registry, "_REGISTRY", law_registry.Registry(laws))
    doc = yaml.safe_load(PAPER_YAML.read_text())
    params(doc, "trajectory_generator")["duration"] = 2.0
    params(doc, "fault_injector")["fault_time"] = 0.25
    config = tmp_path / "short.yaml"
    config.write_text(yaml.safe_dump(doc))
    out = tmp_path / "run"
    code = main(["run", "--config", str(config), "--controller", plugin.name, "--composed", "--out", str(out)])
    err = capfd.readouterr().err
    assert code == 2, err[-3000:]
    reason = REASONS[plugin.name]
    assert reason in err and "Traceback" not in err, err[-3000:]
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and reason in info["reason"]
    assert info["sim_time_s"] < 2.0  # it stopped, not carried on to the end
    data = read_bag(out / "bag")  # closed: it opens as a whole bag, no recovery needed
    answered = data.reference.t
    assert answered.size > 0 and answered.max() < FAILS_AT  # every answer came before the failure


class Scaled(BatchCtc):
    """ctc times a gain of its own: a plugin law with a parameter."""

    name = "scaled"

    def __init__(self, configs: Any, model: Any) -> None:
        super().__init__(configs, model)
        self.gain = np.array([[float(c.param("scale_gain"))] for c in configs])

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        u: FloatArray = super().command(q, v, ref) * self.gain
        return u


SCALE_GAIN = ParamSpec("scale_gain", "double", 1.0, "the test law's factor on ctc's command", low=0.5, high=2.0,
                       required=False)
SCALED = LawPlugin("scaled", "ctc, scaled", (SCALE_GAIN,), lambda c, m: Scaled(c, m), _gains)


def test_the_node_declares_a_plugins_parameters_and_checks_them_like_its_own(context: Any,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    from rclpy.parameter import Parameter

    from ftc_arm_ros.nodes.ftc_controller import FtcControllerNode

    current = law_registry.registry()
    laws = dict(current.laws) | {"scaled": law_registry.Installed(SCALED, "the tests", False)}
    monkeypatch.setattr(law_registry, "_REGISTRY", law_registry.Registry(laws))
    ctrl = FtcControllerNode(context=context, parameter_overrides=[Parameter("controller", value="scaled")])  # type: ignore[no-untyped-call]
    try:
        assert ctrl.get_parameter("scale_gain").value == 1.0  # declared from the plugin's schema
        descriptor = ctrl.describe_parameter("scale_gain")
        assert "the test law's factor" in descriptor.description
        refused = ctrl.set_parameters([Parameter("scale_gain", value=3.0)])[0]  # type: ignore[no-untyped-call]
        # refused as a built-in gain is (test_gain_bounds.py): by its descriptor's range, naming it and the bound
        assert not refused.successful and "scale_gain" in refused.reason and "out of range" in refused.reason
        assert "2.0" in refused.reason and ctrl.get_parameter("scale_gain").value == 1.0
        assert ctrl.set_parameters([Parameter("scale_gain", value=1.5)])[0].successful  # type: ignore[no-untyped-call]
        assert ctrl.law.plugin is SCALED and ctrl.config.param("scale_gain") == 1.5  # rebuilt with it
        assert isinstance(ctrl.law.law, Scaled) and float(ctrl.law.law.gain[0, 0]) == 1.5
    finally:
        ctrl.destroy_node()  # type: ignore[no-untyped-call]
