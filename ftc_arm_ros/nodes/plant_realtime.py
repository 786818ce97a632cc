"""arm_plant's realtime driver: a steady timer steps the arm with the latest command.

A steady timer steps every dt / real_time_factor wall seconds with the latest valid command,
counting steps without a fresh command (missing) and late ticks (more than 1.5 periods after
the previous one, which includes a tick the timer skipped). The watchdog: once no valid
command came for ``command_timeout`` wall seconds, the plant applies ``watchdog_action``
(hold the last command, zero, or gravity compensation G(q)) and says so; the next valid
command releases it.

Latency (state published to the first command after it) is kept over the latest
:data:`LATENCY_WINDOW` answers, so the percentiles on /diagnostics describe the recent run
and cost the same every second however long the run is.
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np

from ..core.types import Pair
from .plant_driver import DrivenPlant
from .plant_status import PlantStatus
from .stamps import steady_clock

LATENCY_WINDOW = 10_000
"""Answers the latency percentiles are taken over (10 s at 1 kHz)."""
LATE_FACTOR = 1.5
"""A tick more than this many periods after the previous one is late."""


class RealtimeDriver:
    """Steps ``plant`` on a steady timer; watchdog and timing figures."""

    def __init__(self, plant: DrivenPlant) -> None:
        self.plant = plant
        rtf = plant.config.real_time_factor or 1.0
        self.period = plant.config.dt / rtf
        self.latencies: deque[float] = deque(maxlen=LATENCY_WINDOW)
        self.missing_commands = 0
        self.late_steps = 0
        self.watchdog_active = False
        self.watchdog_trips = 0
        self.watchdog_steps = 0
        self._latest: Pair | None = None
        self._fresh = False
        self._last_command_wall = time.monotonic()
        self._last_tick: float | None = None
        self._timer = plant.create_timer(self.period, self._tick, clock=steady_clock())

    def on_command(self, u: Pair, now: float) -> None:
        """A valid command: the latest one, applied from the next tick."""
        if self.plant.waiting:  # the answer to the latest state
            self.latencies.append(now - self.plant.state_wall)
            self.plant.waiting = False
        self._latest = u
        self._fresh = True
        self._last_command_wall = now

    def _tick(self) -> None:
        plant = self.plant
        if not plant.started or self._latest is None or not plant.context.ok() or plant.command_guard.alarm:
            return
        now = time.monotonic()
        if self._last_tick is not None and now - self._last_tick > LATE_FACTOR * self.period:
            self.late_steps += 1
        self._last_tick = now
        if not self._fresh:
            self.missing_commands += 1
        self._fresh = False
        if plant.step(self._command(now)):
            plant.publish_state()

    def _command(self, now: float) -> Pair:
        """The command to apply: the latest, or the safe action once commands stopped coming."""
        plant = self.plant
        assert self._latest is not None
        silent = now - self._last_command_wall
        if silent <= plant.config.command_timeout:
            if self.watchdog_active:
                self.watchdog_active = False
                plant.get_logger().warning(f"commands resumed at t = {plant.t:.3f} s; watchdog released")
            return self._latest
        if not self.watchdog_active:
            self.watchdog_active = True
            self.watchdog_trips += 1
            plant.get_logger().error(
                f"no valid command for {silent:.3f} s (command_timeout {plant.config.command_timeout:g} s) "
                f"at t = {plant.t:.3f} s: applying '{plant.config.watchdog_action}' until commands resume")
        self.watchdog_steps += 1
        action = plant.config.watchdog_action
        if action == "zero":
            return (0.0, 0.0)
        if action == "gravity":
            n = plant.model.n
            return tuple(plant.model.gravity(np.array([plant.x[:n]]))[0].tolist())
        return self._latest

    def timing(self, steps: int) -> PlantStatus | None:
        """The timing figures, once a command has answered a state (None before)."""
        if not self.latencies:
            return None
        p50, p99 = np.percentile(np.fromiter(self.latencies, dtype=float), [50, 99])
        return PlantStatus(steps=steps, late_steps_pct=100.0 * self.late_steps / max(steps, 1),
                           latency_p50_ms=float(1e3 * p50), latency_p99_ms=float(1e3 * p99),
                           missing_commands=self.missing_commands, watchdog_trips=self.watchdog_trips)

    def command_status(self) -> tuple[str, str] | None:
        """The "commands" status level and message while the watchdog acts (None: fine)."""
        if self.watchdog_active:
            return ("ERROR", f"watchdog: no command, applying '{self.plant.config.watchdog_action}'")
        return None

    def summary(self) -> str:
        """What the closing log line adds for this mode."""
        return (f"; missing commands {self.missing_commands}, late steps {self.late_steps}, "
                f"watchdog trips {self.watchdog_trips} ({self.watchdog_steps} steps)")
