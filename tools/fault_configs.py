"""Write config/faults/<profile>.yaml: the paper scenario with each fault profile, runnable as is.

Each file is config/paper.yaml with its fault_injector section replaced (the rest, comments
included, is the paper's), so ``ftc_arm sim --config config/faults/ramp.yaml`` and
``ftc_arm run --config ...`` need nothing else. ``test/test_fault_configs.py`` fails when a
file differs from what this writes; rewrite them all with::

    python -m tools.fault_configs
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config" / "paper.yaml"
OUT = ROOT / "config" / "faults"

SECTIONS: dict[str, tuple[str, str]] = {
    "step": ("the paper's fault: alpha = [0.5, 0.7] from 4 s (eq. 6)", """\
    profile: step
    alpha_fault: [0.5, 0.7]
    fault_time: 4.0
"""),
    "ramp": ("a loss of effectiveness that drifts: alpha from 1 at 4 s down to [0.5, 0.7] at 6 s", """\
    profile: ramp
    alpha_fault: [0.5, 0.7]
    fault_time: 4.0
    ramp_duration: 2.0               # s from alpha = 1 to alpha_fault, then held
"""),
    "intermittent": ("a fault that comes and goes: alpha = [0.5, 0.7] for 0.5 s of every 1 s from 4 s", """\
    profile: intermittent
    alpha_fault: [0.5, 0.7]
    fault_time: 4.0
    period: 1.0                      # s, one faulted + healthy cycle
    duty: 0.5                        # faulted fraction of each cycle
"""),
    "sequence": ("a fault that changes: alpha [0.8, 0.9] at 4 s, [0.5, 0.7] at 5.5 s, [0.3, 0.6] at 7 s", """\
    profile: sequence
    alpha_fault: [0.5, 0.7]          # not used by a sequence
    fault_time: 4.0                  # the first event may not be before it; metrics start here
    events: [4.0, 0.8, 0.9, 5.5, 0.5, 0.7, 7.0, 0.3, 0.6]   # [t, alpha1, alpha2, ...]
"""),
    "bias": ("a torque bias: +2 N m on joint 1 and -1 N m on joint 2 from 4 s, effectiveness intact", """\
    profile: bias
    alpha_fault: [1.0, 1.0]          # alpha stays 1: only the bias
    fault_time: 4.0
    bias: [2.0, -1.0]                # N m added to each actuator's torque
"""),
    "stuck": ("a stuck actuator: joint 2 keeps the torque it had at 4 s, joint 1 stays healthy", """\
    profile: stuck
    alpha_fault: [1.0, 1.0]          # the free joint stays healthy
    fault_time: 4.0
    stuck_joints: [0, 1]             # 1 = stuck
"""),
}
"""Per profile: what the file's first line says, and its fault_injector parameters."""

_HEADER = "/**/fault_injector:\n  ros__parameters:\n"


def render(profile: str) -> str:
    """The text of config/faults/<profile>.yaml."""
    paper = PAPER.read_text()
    title, section = SECTIONS[profile]
    start = paper.index(_HEADER) + len(_HEADER)
    end = paper.index("\n\n", start) + 1
    lines = paper[:start].splitlines(keepends=True)
    first = f"# The paper scenario with {title} ({profile} profile; docs/faults.md).\n"
    written = "# Written by `python -m tools.fault_configs` from config/paper.yaml: edit that, or the tool.\n"
    return first + written + "".join(lines[1:]) + section + paper[end:]


def main() -> int:
    """Write every file; print where."""
    OUT.mkdir(parents=True, exist_ok=True)
    for profile in SECTIONS:
        (OUT / f"{profile}.yaml").write_text(render(profile))
        print(OUT / f"{profile}.yaml")
    return 0


if __name__ == "__main__":
    sys.exit(main())
