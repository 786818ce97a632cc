"""Tables 2 and 3 from a recorded run: align the bag's series on the control steps."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.errors import BagError
from ..core.metrics import report
from .bag import BagData, FloatArray, IntArray, Series


def true_alpha(step_ns: IntArray, schedule: Series, effectiveness: Series) -> FloatArray:
    """The effectiveness the plant applied at each control step (rows follow ``step_ns``).

    This replays arm_plant's rule rather than trusting one topic, because the fault
    injector's own copy on /fault_injector/actuator_effectiveness is published when its /clock
    passes t_f and can reach the bag a few steps late. At each step t, in order:

    1. schedule events recorded before t replace the pending one (t_f < 0: none);
    2. the pending event takes effect, and is used up, if its t_f (rounded to the ns, as
       stamps are) is <= t;
    3. schedule events recorded at t itself replace the pending one, which takes effect at
       once if its t_f <= t;
    4. the latest actuator_effectiveness value recorded at or before t (not applied yet)
       overrides alpha, as the plant lets it override the schedule.

    Steps 2 before 3: a schedule message recorded in the very step its predecessor fires
    (the injector's "none pending" after a service call) reached the plant after that step
    had begun. A message's time is its sim time (bag time, or derived: see analysis.bag);
    alpha is [1, 1] until something sets it.
    """
    out = np.ones((step_ns.size, 2))
    sched_t, sched = schedule.t_ns, schedule.values
    eff_t, eff = effectiveness.t_ns, effectiveness.values
    si = ei = 0
    alpha: FloatArray = np.ones(2)
    pending: tuple[int, FloatArray] | None = None

    def take(upto: int, inclusive: bool) -> None:
        nonlocal si, pending
        start = si
        while si < sched_t.size and (sched_t[si] <= upto if inclusive else sched_t[si] < upto):
            si += 1
        if si > start:
            row = sched[si - 1]
            pending = None if row[0] < 0 else (round(float(row[0]) * 1e9), row[1:3])

    for k, t in enumerate(step_ns):
        for inclusive in (False, True):
            take(int(t), inclusive)
            if pending is not None and t >= pending[0]:
                alpha, pending = pending[1], None
        if ei < eff_t.size and eff_t[ei] <= t:
            while ei < eff_t.size and eff_t[ei] <= t:
                ei += 1
            alpha = eff[ei - 1]
        out[k] = alpha
    return out


def bag_report(data: BagData, controller: str, fault_time: float) -> dict[str, Any]:
    """DESIGN.md section 6 metrics of one run.

    Samples are the control steps (/ftc_controller/reference stamps); the plant state with the
    same stamp is the measured q. alpha_hat is one message per step, in step order. The true
    alpha per step is :func:`true_alpha` of the bag's schedule and actuator_effectiveness.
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
    for name, series, width in (("/fault_injector/schedule", data.schedule, 3),
                                ("/fault_injector/actuator_effectiveness", data.actuator_effectiveness, 2)):
        if series.t_ns.size and series.values.shape[1] != width:
            raise BagError(f"{data.path}: topic {name} has {series.values.shape[1]} values per message, "
                           f"expected {width}")
    alpha = true_alpha(ref.t_ns, data.schedule, data.actuator_effectiveness)
    return report(
        controller, ref.t, js.q[rows], ref.q_d, js.qdot[rows], ref.qdot_d,
        data.alpha_hat.values, alpha, fault_time, None,
    )
