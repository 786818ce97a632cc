"""fault_injector: the fault schedule and the run-time fault services.

Who owns what: this node owns the schedule (``fault_time``, ``alpha_fault``) and tells the
plant ahead of time with a time-tagged event on /fault_injector/schedule (latched), which
the plant applies at exactly the first step with t >= fault_time whatever the delivery delay.
It publishes the true alpha on /fault_injector/actuator_effectiveness (latched): [1, 1] at
start, ``alpha_fault`` when its /clock passes fault_time, and whatever the services set;
the plant applies a value from that topic at the next step it starts after receipt.
"""

from __future__ import annotations

from typing import Any, cast

from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from .. import topics
from ..core.errors import ConfigError
from ..core.params import FAULT_PARAMS, ParamValue
from .common import LATCHED_QOS, STEP_QOS, SchemaParameters, from_stamp, run_node

Pair = tuple[float, float]


class FaultInjector(Node):
    """Schedules, injects and clears actuator effectiveness faults."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("fault_injector", **kwargs)
        self.sim_time = 0.0
        self.params = SchemaParameters(self, FAULT_PARAMS, check=self._check)
        self.params.on_change = self._on_params
        self.alpha: Pair = (1.0, 1.0)
        self.active = False
        self._alpha_pub = self.create_publisher(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS, LATCHED_QOS)
        self._schedule_pub = self.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS)
        self.create_subscription(ClockMsg, topics.CLOCK, self._on_clock, STEP_QOS)
        self.create_service(Trigger, topics.INJECT_SERVICE, self._inject)
        self.create_service(Trigger, topics.CLEAR_SERVICE, self._clear)
        self._schedule_pending = self.fault_time >= 0.0
        self._publish_alpha((1.0, 1.0))
        self._publish_schedule()

    @property
    def fault_time(self) -> float:
        """Scheduled fault time (< 0: none)."""
        return cast(float, self.params.values["fault_time"])

    @property
    def alpha_fault(self) -> Pair:
        """Effectiveness the fault sets."""
        return cast(Pair, self.params.values["alpha_fault"])

    def _check(self, proposed: dict[str, ParamValue]) -> None:
        new_time = cast(float, proposed["fault_time"])
        current = self.params.values["fault_time"] if hasattr(self, "params") else new_time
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
        self._schedule_pub.publish(Float64MultiArray(data=[t, a[0], a[1]]))

    def _on_params(self, changed: set[str]) -> None:
        if "fault_time" in changed:
            self._schedule_pending = self.fault_time >= self.sim_time
        self._publish_schedule()
        if "alpha_fault" in changed and self.active:
            self._publish_alpha(self.alpha_fault)
            self.get_logger().info(f"active fault changed to alpha = {list(self.alpha_fault)}")

    def _on_clock(self, msg: ClockMsg) -> None:
        self.sim_time = from_stamp(msg.clock)
        if self._schedule_pending and self.sim_time >= self.fault_time:
            self._schedule_pending = False
            self.active = True
            self._publish_alpha(self.alpha_fault)
            self.get_logger().info(f"scheduled fault alpha = {list(self.alpha_fault)} at t = {self.sim_time:.3f} s")

    def _inject(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        return self._set_alpha(response, "inject", self.alpha_fault, active=True)

    def _clear(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        return self._set_alpha(response, "clear", (1.0, 1.0), active=False)

    def _set_alpha(self, response: Trigger.Response, verb: str, alpha: Pair, active: bool) -> Trigger.Response:
        """Publish ``alpha`` now (the plant applies it from its next step), or say why not."""
        if self._alpha_pub.get_subscription_count() == 0:
            response.success = False
            response.message = (f"cannot {verb}: no subscriber on {topics.ACTUATOR_EFFECTIVENESS}: "
                                "is arm_plant running on this domain?")
            return response
        self._expire_schedule()
        was = self.alpha
        self.active = active
        self._publish_alpha(alpha)
        response.success = True
        change = f"alpha = {list(alpha)} from the next step" if active else \
            f"alpha restored from {list(was)} to {list(alpha)}"
        response.message = f"{change} (sim time {self.sim_time:.3f} s)"
        return response

    def _expire_schedule(self) -> None:
        """A service call overrides a schedule whose time has come but not yet been seen here."""
        if self._schedule_pending and self.sim_time >= self.fault_time:
            self._schedule_pending = False
            self._publish_schedule()


def main(args: list[str] | None = None) -> int:
    """Console script ``fault_injector``."""
    return run_node(FaultInjector, args)


if __name__ == "__main__":
    raise SystemExit(main())
