"""fault_injector: the fault timeline and the run-time fault services.

Who owns what: this node's parameters are the fault timeline (``profile``, ``fault_time``,
``alpha_fault`` and the profile's own values; :class:`ftc_arm_ros.core.faults.FaultTimeline`).
It publishes the whole timeline on /fault_injector/schedule (latched; the profile is the
layout's label) at start-up and whenever a parameter changes, ahead of time: the plant and
the fault-compensated laws evaluate it at each step, in whole nanoseconds, whatever the
delivery delay. A parameter set that does not make a timeline (a ramp of zero duration, a
duty outside (0, 1), events out of order, a stuck flag other than 0 or 1) is refused with
the reason and changes nothing.

Services: ``inject`` starts the configured profile now (sets ``fault_time`` to this node's
sim time); ``clear`` ends it (``fault_time`` = -1: healthy from the next step). Both also put
the resulting alpha on /fault_injector/actuator_effectiveness (latched), as does a step fault
when this node's /clock crosses its time, so a user sees the true alpha of a step fault
there; a profile whose alpha varies is on the schedule only. The plant takes an
effectiveness value from the next step, until the next timeline.

Restart: with ``checkpoint`` set, the run-time parameter values, the alpha announced and
whether a fault is active are written at every change; an injector restarted on its
predecessor's open checkpoint announces the same timeline and alpha again (which the plant
recognises as an announcement again) and answers the services as if it had never gone.
Without a checkpoint a restarted injector knows its parameters only: it announces the
timeline they make, which the plant takes if it differs from the one in force (a fault
cleared at run time comes back), and it announces no alpha for a fault whose time passed
before it saw /clock.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import Trigger

from .. import topics
from ..core import checkpoint
from ..core.config import fault_from
from ..core.errors import CheckpointError, ConfigError
from ..core.faults import describe
from ..core.params import FAULT_PARAMS, ParamValue
from ..core.stamps import stamp_ns
from ..core.types import Joints
from .checkpoints import open_checkpoint
from .lifecycle import closing_logger, run_node
from .parameters import SchemaParameters, ros_parameter
from .qos import CLOCK_QOS, LATCHED_QOS

PROFILE_PARAMS = ("profile", "fault_time", "alpha_fault", "ramp_duration", "period", "duty", "events", "bias",
                  "stuck_joints")
"""The parameters the timeline is made of (a checkpoint keeps their run-time values)."""


class FaultInjector(Node):
    """Schedules, injects and clears actuator faults."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("fault_injector", **kwargs)
        self.sim_time_ns = 0
        self._last_clock_ns: int | None = None
        """Sim time of the previous /clock seen (None: none yet), to see fault_time being crossed."""
        self.params = SchemaParameters(self, FAULT_PARAMS, check=self._check)
        self.params.on_change = self._on_params
        self.timeline = fault_from(self.params.values)
        self.alpha: Joints | None = None
        """The alpha last announced (None: nothing announced by this node: [1, 1] from a fresh start)."""
        self.active = False
        self._alpha_pub = self.create_publisher(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS, LATCHED_QOS)
        self._schedule_pub = self.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS)
        self.create_subscription(ClockMsg, topics.CLOCK, self._on_clock, CLOCK_QOS)
        self.create_service(Trigger, topics.INJECT_SERVICE, self._inject)
        self.create_service(Trigger, topics.CLEAR_SERVICE, self._clear)
        self.resumed = False
        self._restoring = False
        """True while the checkpoint's parameter values are set: nothing is announced meanwhile."""
        self._checkpoint: checkpoint.CheckpointWriter | None = None
        self._checkpoint = open_checkpoint(self, self.params.values, "fault_injector", self._fingerprint(),
                                           self._restore)
        if self.resumed and self.alpha is not None:
            self._publish_alpha(self.alpha)
        self._publish_schedule()
        self._save()

    @property
    def sim_time(self) -> float:
        """The sim time this node has seen on /clock, in s."""
        return self.sim_time_ns * 1e-9

    @property
    def fault_time(self) -> float:
        """Scheduled fault time (< 0: none)."""
        return self.timeline.fault_time

    @property
    def alpha_fault(self) -> Joints:
        """Effectiveness the fault sets."""
        return self.timeline.alpha_fault

    def _fingerprint(self) -> str:
        """What a resume must not change: the timeline as configured at start-up."""
        return checkpoint.fingerprint(self.timeline)

    def _restore(self, snap: checkpoint.Snapshot) -> str:
        state = snap.state
        values = state["parameters"]
        specs = {spec.name: spec for spec in FAULT_PARAMS}
        restored = [ros_parameter(specs[name], values[name]) for name in PROFILE_PARAMS if name in values]
        self._restoring = True
        try:
            results = self.set_parameters(restored)
        finally:
            self._restoring = False
        for param, result in zip(restored, results, strict=True):
            if not result.successful:
                raise CheckpointError(
                    f"{self.params.values['checkpoint']}: checkpointed {param.name} refused: {result.reason}")
        alpha, last_clock = state["alpha"], state["last_clock_ns"]
        self.timeline = fault_from(self.params.values)
        self.alpha = None if alpha is None else (float(alpha[0]), float(alpha[1]))
        self.active = bool(state["active"])
        self._last_clock_ns = None if last_clock is None else int(last_clock)
        self.sim_time_ns = self._last_clock_ns or 0
        self.resumed = True
        return (f": alpha {'unknown' if alpha is None else list(alpha)}, "
                f"fault {'active' if self.active else 'not active'}, {describe(self.timeline)}")

    def _save(self) -> None:
        if self._checkpoint is not None:
            self._checkpoint.save(self._state)

    def _state(self) -> dict[str, Any]:
        values = {name: list(v) if isinstance(v, tuple) else v
                  for name, v in self.params.values.items() if name in PROFILE_PARAMS}
        return {"alpha": None if self.alpha is None else list(self.alpha), "active": self.active,
                "parameters": values, "last_clock_ns": self._last_clock_ns}

    def _check(self, proposed: dict[str, ParamValue]) -> None:
        new = fault_from(proposed)  # the combination makes a timeline, or ConfigError says why not
        if not hasattr(self, "timeline") or self._restoring:
            return
        if new.fault_time_ns != self.timeline.fault_time_ns and 0 <= new.fault_time_ns < self.sim_time_ns:
            raise ConfigError(
                f"fault_injector.fault_time: {new.fault_time:g} s is already past (sim time {self.sim_time:.3f} s); "
                "use the inject service for a fault now, or a later time"
            )

    def _publish_alpha(self, alpha: Joints) -> None:
        self.alpha = alpha
        self._alpha_pub.publish(Float64MultiArray(data=list(alpha)))

    def _publish_schedule(self) -> None:
        label, data = self.timeline.to_message()
        msg = Float64MultiArray(data=data)
        msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
        self._schedule_pub.publish(msg)

    def _on_params(self, changed: set[str]) -> None:
        self.timeline = fault_from(self.params.values)
        if self._restoring:  # the checkpoint's values: the restored timeline goes out after them
            return
        self.active = self.timeline.active(self.sim_time_ns)
        self._publish_schedule()
        if self.active and self.timeline.profile == "step" and self.alpha != self.alpha_fault:
            self._publish_alpha(self.alpha_fault)  # the true alpha of an active step fault, for whoever watches
        self.get_logger().info(f"fault timeline now {describe(self.timeline)}")
        self._save()

    def _on_clock(self, msg: ClockMsg) -> None:
        now = stamp_ns(msg.clock)
        previous = self._last_clock_ns
        if previous is None:  # the first /clock: the start of a run, or a restart mid-run
            previous = -1 if now == 0 else now
        self.sim_time_ns = now
        self._last_clock_ns = now
        t_f = self.timeline.fault_time_ns
        if 0 <= t_f <= now and not self.active:
            self.active = True
            if previous < t_f:
                if self.timeline.profile == "step":
                    self._publish_alpha(self.alpha_fault)
                self.get_logger().info(f"scheduled fault ({describe(self.timeline)}) at t = {now * 1e-9:.3f} s")
            self._save()

    def _inject(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        return self._set_fault_time(response, "inject", self.sim_time)

    def _clear(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        return self._set_fault_time(response, "clear", -1.0)

    def _set_fault_time(self, response: Trigger.Response, verb: str, fault_time: float) -> Trigger.Response:
        """Start (now) or end (-1) the configured timeline, or say why not."""
        if self._schedule_pub.get_subscription_count() == 0 and self._alpha_pub.get_subscription_count() == 0:
            response.success = False
            response.message = (f"cannot {verb}: no subscriber on {self._schedule_pub.topic_name}: "
                                "is arm_plant running on this domain?")
            return response
        was = "unknown" if self.alpha is None and self.resumed else str(list(self.alpha or (1.0, 1.0)))
        result = self.set_parameters([Parameter("fault_time", value=fault_time)])[0]
        if not result.successful:
            response.success = False
            response.message = f"cannot {verb}: {result.reason}"
            return response
        alpha = self.timeline.alpha(self.sim_time_ns) if verb == "inject" else (1.0, 1.0)
        self.active = verb == "inject"
        if (verb == "clear" or self.timeline.profile == "step") and self.alpha != alpha:  # once (the set may have)
            self._publish_alpha(alpha)
        self._save()
        response.success = True
        if verb == "inject":
            response.message = (f"{describe(self.timeline)} from the next step (sim time {self.sim_time:.3f} s)")
        else:
            response.message = f"alpha restored from {was} to {list(alpha)}, no fault (sim time {self.sim_time:.3f} s)"
        return response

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
