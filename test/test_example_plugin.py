"""The example law package examples/ftc_sigma, installed as a user installs a law: found, configured, run.

A module fixture pip-installs it into a folder of its own (never into the venv), puts the folder
on sys.path and on the PYTHONPATH of the subprocesses, and rescans the registry; afterwards the
folder leaves sys.path and the registry is rescanned without it. The commands run as a user
types them (``python -m ftc_arm_ros.cli ...`` in a fresh process, which finds the law by its
entry point alone); the law's own behaviour is examples/ftc_sigma/tests' subject.
"""

from __future__ import annotations

import csv
import importlib
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

from ftc_arm_ros.core.config import load_scenario
from ftc_arm_ros.core.registry import effective_gains, registry, reload

from .conftest import PAPER_YAML, REPO, params

EXAMPLE = REPO / "examples" / "ftc_sigma"
DURATION = 4.5  # the graph run: crosses the fault at 4 s and leaves 0.5 s after it (as test_metrics_cli)
METRICS = ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q")


@dataclass(frozen=True)
class Installed:
    target: Path
    env: dict[str, str]
    """This environment with ``target`` first on PYTHONPATH: a subprocess that finds the law."""
    how: str
    """The pip command line that installed it."""


def _pip_install(source: Path, target: Path) -> str:
    """Install the example (copied to ``source``: a build leaves build/ and egg-info beside it) into ``target``.

    Without its dependency (ftc_arm_ros is this checkout); returns the command used.
    ``--no-build-isolation`` builds it with the venv's own setuptools, offline. A setuptools older
    than 70.1 without the ``wheel`` package cannot build a wheel (``invalid command 'bdist_wheel'``);
    then pip builds it in its usual isolated environment, whose setuptools comes from the index.
    """
    shutil.copytree(EXAMPLE, source, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__", ".*_cache"))
    base = [sys.executable, "-m", "pip", "install", "--no-deps", "--no-input", "--disable-pip-version-check",
            "--target", str(target)]
    failures = []
    for extra in (["--no-build-isolation"], []):
        cmd = [*base, *extra, str(source)]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        except subprocess.TimeoutExpired:  # an isolated build waiting for an index it cannot reach
            failures.append(f"$ {' '.join(cmd)}\ntimed out after 300 s")
            continue
        if done.returncode == 0:
            return " ".join(cmd)
        failures.append(f"$ {' '.join(cmd)}\n{(done.stdout + done.stderr)[-2000:]}")
    pytest.fail("installing examples/ftc_sigma failed:\n" + "\n".join(failures))


@pytest.fixture(scope="module")
def plugin(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Installed]:
    found = reload()
    if "ftc_sigma" in found.names() or "ftc_sigma" in found.broken:
        pytest.skip("ftc_sigma is already installed in this environment (docs/your_law.md, pip install -e): these "
                    "tests install their own copy and need it absent; pip uninstall ftc_sigma to run them")
    work = tmp_path_factory.mktemp("ftc_sigma")
    target = work / "site"
    how = _pip_install(work / "src", target)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(target), *filter(None, [os.environ.get("PYTHONPATH")])])
    sys.path.insert(0, str(target))
    importlib.invalidate_caches()
    reload()
    try:
        yield Installed(target, env, how)
    finally:
        sys.path.remove(str(target))
        for name in [m for m in sys.modules if m == "ftc_sigma" or m.startswith("ftc_sigma.")]:
            del sys.modules[name]
        importlib.invalidate_caches()
        assert "ftc_sigma" not in reload().names()


def without_plugin() -> dict[str, str]:
    """This environment as it was: a subprocess that does not find the law."""
    return dict(os.environ)


def cli(*args: str, env: dict[str, str], cwd: Path = REPO) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "ftc_arm_ros.cli", *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=300)


def config_with(path: Path, **sections: dict[str, Any]) -> Path:
    """config/paper.yaml with ``node={key: value}`` set, written to ``path``."""
    doc = yaml.safe_load(PAPER_YAML.read_text())
    for node, values in sections.items():
        params(doc, node).update(values)
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.unit
def test_the_registry_has_the_law_with_its_parameter(plugin: Installed) -> None:
    found = registry().laws["ftc_sigma"]
    # pip's metadata keeps the name's "_", an egg-info (setup.py develop, colcon) gives "ftc-sigma"
    assert not found.builtin and found.source.replace("-", "_") == "ftc_sigma 0.1.0 (ftc_sigma:LAW)", plugin.how
    law = found.plugin
    assert law.estimates and law.summary and [s.name for s in law.params] == ["sigma"]
    (sigma,) = law.params
    assert sigma.kind == "double_array" and sigma.per_joint and not sigma.required and sigma.low == 0.0
    assert "sigma" in {s.name for s in registry().params()} and not registry().broken
    # it declares ftc's linear feedback (the comparison's equal-budget rule holds it to ftc's)
    scenario = load_scenario(PAPER_YAML)  # with the law installed: its controller config carries sigma
    assert scenario.controller.param("sigma") == (0.01, 0.01)
    q0 = scenario.plant.initial_state[:2]
    ours, ftc = (effective_gains(name, scenario.controller, q0) for name in ("ftc_sigma", "ftc"))
    assert (ours.stiffness, ours.damping, ours.integral) == (ftc.stiffness, ftc.damping, ftc.integral)
    assert "leak" in ours.note


@pytest.mark.unit
def test_ftc_arm_laws_json_lists_it_with_sigma(plugin: Installed) -> None:
    done = cli("laws", "--json", env=plugin.env)
    assert done.returncode == 0, done.stderr
    listing = json.loads(done.stdout)
    laws = {law["name"]: law for law in listing["laws"]}
    assert list(laws)[-1] == "ftc_sigma" and listing["broken"] == []  # the package's own first
    ours = laws["ftc_sigma"]
    assert ours["builtin"] is False and ours["estimates"] is True
    assert ours["source"].replace("-", "_") == "ftc_sigma 0.1.0 (ftc_sigma:LAW)"
    assert [(p["name"], p["type"], p["default"]) for p in ours["parameters"]] == [
        ("sigma", "double_array", [0.01, 0.01])]
    # loading the entry point is cheap: the law's implementation (and numba) only when it is built
    code = ("import sys; from ftc_arm_ros.core.registry import registry; assert 'ftc_sigma' in registry().names(); "
            "heavy = [m for m in ('numba', 'ftc_sigma.batch') if m in sys.modules]; "
            "sys.exit(f'listing the laws loaded {heavy}' if heavy else 0)")
    light = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=plugin.env, timeout=120)
    assert light.returncode == 0, light.stderr
    alone = json.loads(cli("laws", "--json", env=without_plugin()).stdout)
    assert "ftc_sigma" not in {law["name"] for law in alone["laws"]}


@pytest.mark.unit
def test_sim_runs_it_under_its_own_name(plugin: Installed) -> None:
    done = cli("sim", "--config", "config/paper.yaml", "--controller", "ftc_sigma", "--json", env=plugin.env)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["controller"] == "ftc_sigma" and report["rmse_q"] > 0
    assert len(report["alpha_mae"]) == 2  # estimates=True: judged as an estimate (Table 2)
    text = cli("sim", "--config", "config/paper.yaml", "--controller", "ftc", "ftc_sigma", env=plugin.env)
    assert text.returncode == 0, text.stderr
    table3 = text.stdout.split("Table 3 (t >= t_f)", 1)[1].split("\n\n", 1)[0].splitlines()[1:]
    assert [row.split("  ", 1)[0] for row in table3] == ["Proposed FTC (ours)", "Proposed FTC (paper)",
                                                          "ftc_sigma (ours)"]
    assert float(table3[2].split()[2]) == pytest.approx(report["rmse_q"], rel=1e-3)  # the same run, 4 digits
    gone = cli("sim", "--config", "config/paper.yaml", "--controller", "ftc_sigma", env=without_plugin())
    assert gone.returncode == 2 and gone.stdout == ""
    (line,) = gone.stderr.splitlines()
    assert "unknown law 'ftc_sigma'" in line and "ftc_arm laws" in line


@pytest.mark.unit
def test_a_config_may_set_sigma_only_where_the_law_is_installed(plugin: Installed, tmp_path: Path) -> None:
    short = {"trajectory_generator": {"duration": DURATION}}
    config = config_with(tmp_path / "sigma.yaml", ftc_controller={"sigma": [0.2, 0.2]}, **short)
    default = config_with(tmp_path / "default.yaml", **short)
    ran = [cli("sim", "--config", str(c), "--controller", "ftc_sigma", "--json", env=plugin.env)
           for c in (config, default)]
    assert all(r.returncode == 0 for r in ran), [r.stderr for r in ran]
    set_, unset = (json.loads(r.stdout) for r in ran)
    assert set_["rmse_q"] > unset["rmse_q"]  # the value reached the law: more leakage, more bias, more error
    refused = cli("sim", "--config", str(config), "--controller", "ftc", env=without_plugin())
    assert refused.returncode == 2
    (line,) = refused.stderr.splitlines()
    assert "ftc_controller.sigma: unknown parameter" in line and "ftc_arm laws" in line
    negative = config_with(tmp_path / "negative.yaml", ftc_controller={"sigma": [-1.0, 0.0]}, **short)
    bad = cli("sim", "--config", str(negative), "--controller", "ftc_sigma", env=plugin.env)
    assert bad.returncode == 2
    (line,) = bad.stderr.splitlines()
    assert "ftc_controller.sigma: an element is out of range" in line and ">= 0" in line


@pytest.mark.unit
def test_a_sweep_runs_it_beside_ftc_over_its_parameter(plugin: Installed, tmp_path: Path) -> None:
    config_with(tmp_path / "base.yaml", trajectory_generator={"duration": 1.0}, fault_injector={"fault_time": 0.5})
    campaign = tmp_path / "campaign.yaml"
    campaign.write_text(yaml.safe_dump({"base": "base.yaml", "controllers": ["ftc", "ftc_sigma"],
                                        "grid": {"ftc_controller.sigma": [[0.0, 0.0], [0.1, 0.1]]}}))
    done = cli("sweep", str(campaign), "--out", str(tmp_path / "out"), env=plugin.env)
    assert done.returncode == 0, done.stderr
    with (tmp_path / "out" / "results.csv").open(newline="") as f:
        rows = {r["run_id"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"r000000-ftc", "r000001-ftc", "r000000-ftc_sigma", "r000001-ftc_sigma"}
    assert all(r["diverged"] == "false" and r["reason"] == "" for r in rows.values())
    assert rows["r000001-ftc_sigma"]["ftc_controller.sigma_1"] == "0.1"
    metrics = [k for k in rows["r000000-ftc"] if k not in {"run_id", "controller", "exec_time_s"}
               and not k.startswith("ftc_controller.sigma")]  # every result column (exec_time_s: wall time)
    assert {"rmse_q", "alpha_mae_2", "peak_q_joint_1"} <= set(metrics)
    same = {k: rows["r000000-ftc"][k] for k in metrics}
    # sigma is ftc_sigma's alone: ftc runs the same at both values; at 0 ftc_sigma is ftc, in a batch of two too
    assert {k: rows["r000001-ftc"][k] for k in metrics} == same
    assert {k: rows["r000000-ftc_sigma"][k] for k in metrics} == same
    assert float(rows["r000001-ftc_sigma"]["rmse_q"]) > float(rows["r000000-ftc_sigma"]["rmse_q"])
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "ftc_sigma" in json.dumps(summary)


@pytest.mark.graph
def test_a_composed_run_of_it_equals_the_core(plugin: Installed, tmp_path: Path) -> None:
    """The bag of ``ftc_arm run --composed`` gives ftc_arm sim's metrics of the same file (to rounding)."""
    from ftc_arm_ros.graph import isolated_env  # loads rclpy: here, not at import (the unit tests need none)

    config = config_with(tmp_path / "short.yaml", trajectory_generator={"duration": DURATION})
    env = {**isolated_env(int(os.environ["ROS_DOMAIN_ID"])), "PYTHONPATH": plugin.env["PYTHONPATH"]}
    out = tmp_path / "run"
    done = cli("run", "--config", str(config), "--controller", "ftc_sigma", "--composed", "--out", str(out),
               env=env)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert json.loads((out / "run.json").read_text())["controller"] == "ftc_sigma"
    bag = cli("metrics", str(out / "bag"), "--json", env=plugin.env)
    assert bag.returncode == 0, bag.stderr
    core = cli("sim", "--config", str(config), "--controller", "ftc_sigma", "--json", env=plugin.env)
    assert core.returncode == 0, core.stderr
    ours, want = json.loads(bag.stdout), json.loads(core.stdout)
    assert ours["controller"] == want["controller"] == "ftc_sigma"
    assert ours["complete"] is True and ours["gaps"] == []
    for key in METRICS:
        assert ours[key] == pytest.approx(want[key], rel=1e-9), key
        assert ours[key + "_joint"] == pytest.approx(want[key + "_joint"], rel=1e-9), key
    assert ours["alpha_mae"] == pytest.approx(want["alpha_mae"], rel=1e-9)
    for got, expected in zip(ours["alpha_settling_s"], want["alpha_settling_s"], strict=True):
        assert abs(got - expected) <= 1e-3 + 1e-12  # within one step
