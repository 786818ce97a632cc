"""What one step of the nodes' core path costs: the law's command and the plant's step of one run.

Run: .venv/bin/python tools/node_step.py [SOURCE_TREE ...]   (default: this checkout). Each tree
runs in its own process, so a worktree of an older commit (``git worktree add /tmp/before
02f0c94``) is measured with its own code beside this one. A step is ``law.command`` then
``plant.step`` on the paper scenario, as ``ftc_controller`` and ``arm_plant`` call them at B = 1,
from t = 3.9 s on (across the fault at 4 s), the law told the fault as the controller is:

- warm: steps back to back, everything in cache;
- cold: 8 MB of other memory written between two steps, a stand-in for the other processes of a
  graph that run on the core between two wake-ups of a node.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

STEPS = 2000

_MEASURE = r"""
import sys, time
import numpy as np
from pathlib import Path
from ftc_arm_ros.core.config import load_scenario
from ftc_arm_ros.core.simulation import make_controller, make_plant
sc = load_scenario(Path(sys.argv[1]) / "config" / "paper.yaml")
law, plant = make_controller(sc.controller), make_plant(sc)
law.know_fault(sc.fault)  # as the controller is told by the schedule
plant.k = 3800  # across the fault at 4 s: the plant's timeline is in play
ref = sc.trajectory.sample(0.0)
other = np.ones(1 << 20)  # 8 MB
def step(k):
    plant.step(tuple(law.command(k * 0.001, plant.x, ref)))
for k in range(3800, 3900):
    step(k)
out = []
for cold in (False, True):
    total = 0.0
    for k in range(plant.k, plant.k + int(sys.argv[2])):
        if cold:
            other += 1.0
        t = time.perf_counter()
        step(k)
        total += time.perf_counter() - t
    out.append(total / int(sys.argv[2]) * 1e6)
print(f"{out[0]:.1f} {out[1]:.1f}")
"""


def measure(tree: Path) -> tuple[float, float]:
    """(warm, cold) microseconds per step of the core in ``tree``, in a fresh process.

    Run from ``tree``: ``python -c`` puts the working directory first on sys.path, ahead of PYTHONPATH.
    """
    done = subprocess.run([sys.executable, "-c", _MEASURE, str(tree), str(STEPS)], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(tree)}, cwd=tree, check=True)
    warm, cold = (float(v) for v in done.stdout.split())
    return warm, cold


def main(argv: list[str]) -> int:
    """One line per source tree, each measured in its own process."""
    trees = [Path(a).resolve() for a in argv] or [Path(__file__).resolve().parents[1]]
    print(f"{'source tree':<40}{'warm (us/step)':>16}{'cold (us/step)':>16}")
    for tree in trees:
        warm, cold = measure(tree)
        print(f"{tree!s:<40}{warm:>16.1f}{cold:>16.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
