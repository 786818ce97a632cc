"""``ftc_arm sweep`` stopped from outside: SIGTERM keeps the rows and says how to resume, as Ctrl-C does.

The real command in a process (and session) of its own; the signal goes once results.csv holds
rows, and the process group is killed if anything is left.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from ftc_arm_ros.graph import executable

from .conftest import PAPER_YAML

pytestmark = pytest.mark.crash

WAIT_S = 120.0
"""A bound for a busy machine; nothing is asserted about how fast things happen."""
RUNS = 50_000
"""Far more runs than pass before the signal: 50 batches of 1000 (a batch takes seconds here)."""


def _rows(results: Path) -> int:
    """Complete data rows in results.csv (0 before it exists)."""
    return max(results.read_bytes().count(b"\n") - 1, 0) if results.exists() else 0


def test_sigterm_keeps_the_rows_and_says_how_to_resume(tmp_path: Path) -> None:
    base = tmp_path / "base.yaml"
    base.write_text(PAPER_YAML.read_text().replace("duration: 10.0", "duration: 0.5")
                    .replace("fault_time: 4.0", "fault_time: 0.2"))
    campaign = tmp_path / "campaign.yaml"
    campaign.write_text(yaml.safe_dump({
        "base": "base.yaml", "controllers": ["ftc"], "grid": {"fault_injector.fault_time": [0.2]},
        "random": {"samples": RUNS, "seed": 1, "arm_plant.noise_seed": {"integers": [0, 1000000]}}}))
    out, log = tmp_path / "out", tmp_path / "console.log"
    results = out / "results.csv"
    with log.open("wb") as handle:
        proc = subprocess.Popen([executable("ftc_arm"), "sweep", str(campaign), "--out", str(out)],
                                stdout=subprocess.DEVNULL, stderr=handle, start_new_session=True)
    try:
        deadline = time.monotonic() + WAIT_S
        while _rows(results) == 0:
            assert proc.poll() is None, f"the sweep ended before any row ({proc.returncode}):\n{log.read_text()}"
            assert time.monotonic() < deadline, f"no row within {WAIT_S:g} s:\n{log.read_text()}"
            time.sleep(0.1)
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(timeout=WAIT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    console = log.read_text()
    assert code == 128 + signal.SIGTERM, console[-3000:]
    assert "Traceback" not in console, console[-3000:]
    said = re.search(rf"ftc_arm sweep: interrupted: ([0-9,]+) of {RUNS:,} runs are done and kept in (\S+); "
                     "run the same command again to resume", console)
    assert said is not None, console[-3000:]
    assert Path(said[2]) == results
    kept = _rows(results)
    assert 0 < kept < RUNS and int(said[1].replace(",", "")) == kept
    assert results.read_bytes().endswith(b"\n")  # no batch cut in half
