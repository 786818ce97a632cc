"""The core reproduces the traces recorded before its rewrite (test/golden.py) to 1e-9 relative.

The data are today's core's own output, kept as a regression reference, not as a truth: the
truths (energy, skew-symmetry, pinocchio, hand-worked metrics) are in the other tests.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.simulation import simulate
from test.golden import FIELDS, OUT, cases

NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
RTOL = 1e-9
pytestmark = pytest.mark.unit

with np.load(OUT) as _data:
    GOLDEN = {k: _data[k] for k in _data.files}
INDEX: dict[str, list[str]] = json.loads(str(GOLDEN["index"]))
CASES = cases()


def test_every_case_is_recorded() -> None:
    assert sorted(INDEX) == sorted(CASES)
    assert len(CASES) == 6 * 6 + 2


def _close(got: np.ndarray, want: np.ndarray) -> None:
    scale = np.maximum(np.abs(want), 1.0)  # relative, with an absolute floor at values near 0
    assert got.shape == want.shape
    assert np.all(np.abs(got - want) <= RTOL * scale), float(np.max(np.abs(got - want) / scale))


@pytest.mark.parametrize("name", sorted(CASES))
def test_core_reproduces_golden_trace(name: str) -> None:
    scenario, law = CASES[name]
    if "reason" in INDEX[name]:
        with pytest.raises(SimulationError) as info:
            simulate(scenario, law)
        assert info.value.at == float(GOLDEN[f"{name}:stopped_at"])
        want = str(GOLDEN[f"{name}:reason"])
        assert NUMBER.sub("#", str(info.value)) == NUMBER.sub("#", want)
        _close(np.array([float(v) for v in NUMBER.findall(str(info.value))]),
               np.array([float(v) for v in NUMBER.findall(want)]))
        return
    trace = simulate(scenario, law).trace
    rows = GOLDEN[f"{name}:rows"]
    for field in FIELDS:
        _close(np.asarray(getattr(trace, field))[rows], GOLDEN[f"{name}:{field}"])


def test_golden_file_is_small() -> None:
    assert Path(OUT).stat().st_size < 3e6
