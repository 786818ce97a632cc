"""arm_plant's lockstep driver: one step per command, and what to do when the controller goes quiet.

Publish /joint_states for step k, wait for the command, apply it over [t_k, t_k+1], repeat.
Sim time moves only when the controller answers, so results do not depend on machine load.

Controller loss and restart: a controller silent for ``lockstep_timeout`` is reported (log
and /diagnostics WARN: one whose trajectory ended is silent too; ERROR once no command
publisher is left). When a new command publisher appears while the plant waits, the state it
waits on is sent again (a new controller missed it: it reads volatile) and the run continues;
a controller that had answered it answers it again with the same command.
"""

from __future__ import annotations

import time

from rclpy.topic_endpoint_info import TopicEndpointInfo

from ..core.types import Pair
from .plant_driver import DrivenPlant

RESEND_AFTER_S = 0.25
"""The state is resent to a new controller only after this long without an answer, so a live
controller (answering in milliseconds) never gets a state twice and answers it twice."""


class LockstepDriver:
    """Steps ``plant`` on each command that answers the state it waits on."""

    def __init__(self, plant: DrivenPlant) -> None:
        self.plant = plant
        self.controller_lost = False
        self.controller_silent = False
        self.resent_states = 0
        self.stalled: str | None = None
        """Why sim time cannot move on (None: it can)."""
        self._first_seen: dict[bytes, float] = {}
        """Wall time each command publisher and /joint_states subscriber was first seen."""

    def started(self, pubs: set[bytes], subs: set[bytes]) -> None:
        """The first state goes out: the endpoints there now are not new ones later."""
        now = time.monotonic()
        for gid in pubs | subs:
            self._first_seen.setdefault(gid, now)

    def on_command(self, u: Pair, now: float) -> None:
        """A valid command: the answer to the waited-on state moves the arm one step."""
        plant = self.plant
        if self.controller_silent:
            self.controller_silent = False
            plant.get_logger().warning(
                f"commands resumed at t = {plant.t:.3f} s after {now - plant.state_wall:.1f} s")
        if plant.started and plant.waiting and plant.context.ok():
            plant.waiting = False
            if plant.step(u):
                self.stalled = None
                plant.publish_state()
            else:  # refused: the state stands, and a fresh command for it is what could move it on
                plant.waiting = True
                self.stall(f"the step from t = {plant.t:.3f} s diverged (a runaway arm)")

    def stall(self, reason: str) -> None:
        """The waited-on state's answer could not be applied: say so once, at ERROR, until a step is taken."""
        if self.stalled is None:
            self.plant.get_logger().error(f"sim time cannot move on: {reason}; the controller must answer again")
        self.stalled = reason

    def check(self, command_publishers: list[TopicEndpointInfo], guard_cleared: bool) -> None:
        """Report a silent or vanished controller; resend the waited-on state to a new one.

        A controller started after the state went out has missed it, so once one is both
        publishing commands and reading /joint_states (endpoints first seen after that state
        was published), the plant publishes the state again, same stamp. DDS keeps a killed
        process's endpoints until its lease ends, so the check is on new endpoints, not counts.
        """
        plant = self.plant
        if guard_cleared and plant.waiting:  # the held answer is gone: ask again
            plant.publish_state()
        now = time.monotonic()
        pubs, subs = plant.endpoints(command_publishers)
        for gid in pubs | subs:
            self._first_seen.setdefault(gid, now)
        if not pubs and not self.controller_lost:
            self.controller_lost = True
            plant.get_logger().error(f"no command publisher at t = {plant.t:.3f} s: waiting for a controller")
        elif pubs:
            self.controller_lost = False
        if not plant.waiting:
            return
        silent_for = now - plant.state_wall
        timeout = plant.config.lockstep_timeout
        if silent_for > timeout and not self.controller_silent:
            self.controller_silent = True
            plant.get_logger().warning(
                f"no command for {silent_for:.1f} s at t = {plant.t:.3f} s (lockstep_timeout {timeout:g} s): "
                "the controller is silent or gone (or its trajectory ended); sim time waits "
                f"({len(pubs)} command publisher(s) known; a killed one stays known until its DDS lease ends)")
        fresh = [g for g in pubs if self._first_seen[g] > plant.state_wall]
        if silent_for > RESEND_AFTER_S and fresh and any(self._first_seen[g] > plant.state_wall for g in subs):
            self.resent_states += 1
            plant.get_logger().warning(f"a controller is back; resending the state at t = {plant.t:.3f} s")
            plant.publish_state()

    def command_status(self) -> tuple[str, str] | None:
        """The "commands" status level and message when something is wrong (None: fine)."""
        if self.stalled is not None:
            return ("ERROR", f"stalled: {self.stalled}")
        if self.controller_lost:
            return ("ERROR", "no controller: waiting for a command publisher")
        if self.controller_silent:  # WARN: a controller whose trajectory ended is silent too
            return ("WARN", f"controller silent: no command for {time.monotonic() - self.plant.state_wall:.1f} s")
        return None

    def summary(self) -> str:
        """What the closing log line adds for this mode."""
        return f"; states resent to a restarted controller: {self.resent_states}" if self.resent_states else ""
