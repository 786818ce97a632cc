"""Tables 2 and 3 from a recorded run: the bag's run record (analysis.runs) through the metrics."""

from __future__ import annotations

from typing import Any

from ..core.metrics import report
from .bag import BagData
from .runs import series_from_bag


def bag_report(data: BagData, controller: str, fault_time: float) -> dict[str, Any]:
    """The metrics of one run (the keys of docs/analysis.md).

    Samples are the control steps (/ftc_controller/reference stamps); q and qdot are the plant
    state with the same stamp, the true one (/arm_plant/ground_truth) when the bag has it, else
    /joint_states. alpha_hat is one message per step, in step order. The true alpha per step
    is :func:`analysis.runs.true_alpha` of the bag's schedule and actuator_effectiveness.
    """
    run = series_from_bag(data, controller, fault_time, estimates=True)
    assert run.alpha_hat is not None and run.alpha_true is not None  # estimates=True
    return report(controller, run.t, run.q, run.q_d, run.qdot, run.qdot_d,
                  run.alpha_hat, run.alpha_true, fault_time, None)
