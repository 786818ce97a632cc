"""Tables 2 and 3 from a recorded run: align the bag's series on the control steps."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.errors import BagError
from ..core.metrics import report
from .bag import BagData


def bag_report(data: BagData, controller: str, fault_time: float) -> dict[str, Any]:
    """DESIGN.md section 6 metrics of one run.

    Samples are the control steps (/ftc_controller/reference stamps); the plant state with the
    same stamp is the measured q. alpha_hat is one message per step, in step order. The true
    alpha at a step is the last /fault_injector/actuator_effectiveness value recorded at or
    before it ([1, 1] before the first).
    """
    ref, js = data.reference, data.joint_states
    if ref.t_ns.size == 0:
        raise BagError(f"{data.path}: no message on /ftc_controller/reference")
    index = {int(t): i for i, t in enumerate(js.t_ns)}
    missing = [int(t) for t in ref.t_ns if int(t) not in index]
    if missing:
        raise BagError(f"{data.path}: {len(missing)} control steps have no /joint_states with the same stamp "
                       f"(first at {missing[0] * 1e-9:.3f} s)")
    rows = np.array([index[int(t)] for t in ref.t_ns])
    if data.alpha_hat.values.shape[0] != ref.t_ns.size:
        raise BagError(f"{data.path}: {data.alpha_hat.values.shape[0]} alpha_hat messages for "
                       f"{ref.t_ns.size} control steps; the bag lost messages")
    eff = data.actuator_effectiveness
    alpha = np.ones((ref.t_ns.size, 2))
    for t_ns, value in zip(eff.t_ns, eff.values, strict=True):
        alpha[ref.t_ns >= t_ns] = value
    return report(
        controller, ref.t, js.q[rows], ref.q_d, js.qdot[rows], ref.qdot_d,
        data.alpha_hat.values, alpha, fault_time, None,
    )
