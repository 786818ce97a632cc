"""A law that fails mid-run in the graph: the run stops with the law's reason, the bag closed and marked.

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
