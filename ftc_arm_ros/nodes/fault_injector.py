"""fault_injector: the fault schedule and the run-time fault services.

Who owns what: this node owns the schedule (``fault_time``, ``alpha_fault``) and tells the
plant ahead of time with a time-tagged event on /fault_injector/schedule (latched), which
the plant applies at exactly the first step with t >= fault_time whatever the delivery delay.
It publishes the true alpha on /fault_injector/actuator_effectiveness (latched) when it
changes: ``alpha_fault`` when it sees its /clock cross fault_time, and whatever the services
set; the plant applies a value from that topic at the next step it starts after receipt.
Nothing goes out on that topic at start-up: the plant starts healthy (alpha = [1, 1]) by
itself, and a restarted injector must not overwrite a fault that is active.

Restart: with ``checkpoint`` set, the active fault, the schedule's state and the run-time
values of ``alpha_fault`` and ``fault_time`` are written at every change; an injector
restarted on its predecessor's open checkpoint announces the same schedule and alpha again
(which the plant recognises as already applied) and answers the services as if it had never
gone. Without a checkpoint, a restarted injector knows its parameters only: it does not fire
a scheduled fault whose time passed before it saw /clock (the plant applied it already), and
the current alpha is unknown to it until a service sets one.
"""

from __future__ import annotations

import math
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from .. import topics
from ..core import checkpoint
from ..core.config import fault_from
from ..core.errors import CheckpointError, ConfigError
from ..core.params import FAULT_PARAMS, ParamValue
from ..core.stamps import from_stamp
from ..core.types import Pair
from .checkpoints import open_checkpoint
from .lifecycle import closing_logger, run_node
from .parameters import SchemaParameters
from .qos import CLOCK_QOS, LATCHED_QOS


class FaultInjector(Node):
    """Schedules, injects and clears actuator effectiveness faults."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("fault_injector", **kwargs)
        self.sim_time = 0.0
        self._last_clock: float | None = None
        """Sim time of the previous /clock seen (None: none yet), to see fault_time being crossed."""
        self.params = SchemaParameters(self, FAULT_PARAMS, check=self._check)
        self.params.on_change = self._on_params
        self.alpha: Pair | None = None
        """The alpha last announced (None: nothing announced by this node: [1, 1] from a fresh start)."""
        self.active = False
        self._schedule: list[float] = []
        self._alpha_pub = self.create_publisher(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS, LATCHED_QOS)
        self._schedule_pub = self.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS)
        self.create_subscription(ClockMsg, topics.CLOCK, self._on_clock, CLOCK_QOS)
        self.create_service(Trigger, topics.INJECT_SERVICE, self._inject)
        self.create_service(Trigger, topics.CLEAR_SERVICE, self._clear)
        self._schedule_pending = self.fault_time >= 0.0
        self.resumed = False
        self._restoring = False
        """True while the checkpoint's parameter values are set: nothing is announced meanwhile."""
        self._checkpoint: checkpoint.CheckpointWriter | None = None
        self._checkpoint = open_checkpoint(self, self.params.values, "fault_injector", "", self._restore)
        if self.resumed:
            if self.alpha is not None:
                self._publish_alpha(self.alpha)
            self._schedule_pub.publish(Float64MultiArray(data=self._schedule))
            self._save()
        else:
            self._publish_schedule()

    @property
    def fault_time(self) -> float:
        """Scheduled fault time (< 0: none)."""
        return fault_from(self.params.values).fault_time

    @property
    def alpha_fault(self) -> Pair:
        """Effectiveness the fault sets."""
        return fault_from(self.params.values).alpha_fault

    def _restore(self, snap: checkpoint.Snapshot) -> str:
        state = snap.state
        restored = [Parameter("alpha_fault", value=[float(a) for a in state["alpha_fault"]]),
                    Parameter("fault_time", value=float(state["fault_time"]))]
        alpha = state["alpha"]
        schedule = [float(v) for v in state["schedule"]]
        active, pending, last_clock = bool(state["active"]), bool(state["schedule_pending"]), state["last_clock"]
        self._restoring = True
        try:
            results = self.set_parameters(restored)
        finally:
            self._restoring = False
        for param, result in zip(restored, results, strict=True):
            if not result.successful:
                raise CheckpointError(
                    f"{self.params.values['checkpoint']}: checkpointed {param.name} refused: {result.reason}")
        self.alpha = None if alpha is None else (float(alpha[0]), float(alpha[1]))
        self._schedule, self.active, self._schedule_pending = schedule, active, pending
        self._last_clock = None if last_clock is None else float(last_clock)
        self.sim_time = self._last_clock or 0.0
        self.resumed = True
        return (f": alpha {'unknown' if alpha is None else list(alpha)}, "
                f"fault {'active' if active else 'not active'}, schedule {schedule} "
                f"({'pending' if pending else 'done'})")

    def _save(self) -> None:
        if self._checkpoint is not None:
            self._checkpoint.save(self._state)

    def _state(self) -> dict[str, Any]:
        return {"alpha": None if self.alpha is None else list(self.alpha), "active": self.active,
                "schedule": self._schedule, "schedule_pending": self._schedule_pending,
                "alpha_fault": list(self.alpha_fault), "fault_time": self.fault_time,
                "last_clock": self._last_clock}

    def _check(self, proposed: dict[str, ParamValue]) -> None:
        new_time = fault_from(proposed).fault_time
        current = self.fault_time if hasattr(self, "params") else new_time
        if new_time != current and 0.0 <= new_time < self.sim_time:
            raise ConfigError(
                f"fault_injector.fault_time: {new_time:g} s is already past (sim time {self.sim_time:.3f} s); "
                "use the inject service for a fault now, or a later time"
            )

    def _publish_alpha(self, alpha: Pair) -> None:
        self.alpha = alpha
        self._alpha_pub.publish(Float64MultiArray(data=[alpha[0], alpha[1]]))

    def _publish_schedule(self) -> None:
        t = self.fault_time if self._schedule_pending else -1.0
        a = self.alpha_fault
        self._schedule = [t, a[0], a[1]]
        self._schedule_pub.publish(Float64MultiArray(data=self._schedule))

    def _on_params(self, changed: set[str]) -> None:
        if self._restoring:  # the checkpoint's values: the restored schedule goes out after them
            return
        if "fault_time" in changed:
            self._schedule_pending = self.fault_time >= self.sim_time
        self._publish_schedule()
        if "alpha_fault" in changed and self.active:
            self._publish_alpha(self.alpha_fault)
            self.get_logger().info(f"active fault changed to alpha = {list(self.alpha_fault)}")
        self._save()

    def _on_clock(self, msg: ClockMsg) -> None:
        now = from_stamp(msg.clock)
        if not math.isfinite(now):
            return
        previous = self._last_clock
        if previous is None:  # the first /clock: the start of a run, or a restart mid-run
            previous = -math.inf if now == 0.0 else now
        self.sim_time = now
        self._last_clock = now
        if self._schedule_pending and now >= self.fault_time:
            self._schedule_pending = False
            if previous < self.fault_time:
                self.active = True
                self._publish_alpha(self.alpha_fault)
                self.get_logger().info(f"scheduled fault alpha = {list(self.alpha_fault)} at t = {now:.3f} s")
            else:
                self.get_logger().warning(
                    f"started at t = {now:.3f} s, after the scheduled fault time {self.fault_time:g} s: the "
                    "plant applied that event itself; the current alpha is unknown here until inject or clear")
            self._save()

    def _inject(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        return self._set_alpha(response, "inject", self.alpha_fault, active=True)

    def _clear(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        return self._set_alpha(response, "clear", (1.0, 1.0), active=False)

    def _set_alpha(self, response: Trigger.Response, verb: str, alpha: Pair, active: bool) -> Trigger.Response:
        """Publish ``alpha`` now (the plant applies it from its next step), or say why not."""
        if self._alpha_pub.get_subscription_count() == 0:
            response.success = False
            response.message = (f"cannot {verb}: no subscriber on {self._alpha_pub.topic_name}: "
                                "is arm_plant running on this domain?")
            return response
        self._expire_schedule()
        was = "unknown" if self.alpha is None and self.resumed else str(list(self.alpha or (1.0, 1.0)))
        self.active = active
        self._publish_alpha(alpha)
        self._save()
        response.success = True
        change = f"alpha = {list(alpha)} from the next step" if active else \
            f"alpha restored from {was} to {list(alpha)}"
        response.message = f"{change} (sim time {self.sim_time:.3f} s)"
        return response

    def _expire_schedule(self) -> None:
        """A service call overrides a schedule whose time has come but not yet been seen here."""
        if self._schedule_pending and self.sim_time >= self.fault_time:
            self._schedule_pending = False
            self._publish_schedule()

    def close(self) -> None:
        """Close the checkpoint: the next start is a fresh run."""
        if self._checkpoint is not None:
            self._checkpoint.close(self._state)
            closing_logger(self).info("checkpoint closed")


def main(args: list[str] | None = None) -> int:
    """Console script ``fault_injector``."""
    return run_node(FaultInjector, args)


if __name__ == "__main__":
    raise SystemExit(main())
