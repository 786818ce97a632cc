"""The plant's "commands" status on /diagnostics as an interface: its keys, its figures, its reader.

arm_plant publishes the status (:meth:`ArmPlant.diagnostics <ftc_arm_ros.nodes.arm_plant.ArmPlant.diagnostics>`
from :meth:`~ftc_arm_ros.nodes.arm_plant.ArmPlant.plant_status`); a process that only sees
/diagnostics (``ftc_arm run``'s watcher, ``ftc_arm bench --realtime``) gets the same figures
back with :func:`parse`. Each key is named once, here; this is the only place that turns a
status value back into a number.

Keys of the status (all values are strings, as KeyValue carries them):

- ``steps``, ``late_steps_pct``, ``latency_p50_ms``, ``latency_p99_ms``: realtime sync only,
  once a command has answered a state: steps taken, the share of them that started late, and
  the command latency (state published to the first command after it) percentiles;
- ``missing_commands``: steps taken without a fresh command;
- ``watchdog_trips``: times the command watchdog zeroed the torque;
- ``refused_steps``: steps the plant refused because the integration broke down (a runaway
  arm): the run cannot reach its end;
- ``stalled`` (lockstep, at ERROR): why sim time cannot move on: the answer to the waited-on
  state was refused (beyond ``max_command``) or its step diverged. ``ftc_arm run`` stops on it.

The status carries more keys for people (sim time, sync, resent states, ...); they are not
part of this interface.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

PLANT_NODE = "arm_plant"
"""The plant's node name, which starts its status names."""
COMMANDS_STATUS = "commands"
"""The status's name after the node's: ``arm_plant: commands``."""
STEPS = "steps"
LATE_STEPS_PCT = "late_steps_pct"
LATENCY_P50_MS = "latency_p50_ms"
LATENCY_P99_MS = "latency_p99_ms"
MISSING_COMMANDS = "missing_commands"
WATCHDOG_TRIPS = "watchdog_trips"
REFUSED_STEPS = "refused_steps"
STALLED_KEY = "stalled"
"""Lockstep: why sim time cannot move on (a refused command or step); the bring-up ends the run on it."""


@dataclass(frozen=True)
class PlantStatus:
    """The figures of the plant's "commands" status; a timing figure not reported is 0 or NaN."""

    steps: int = 0
    late_steps_pct: float = math.nan
    latency_p50_ms: float = math.nan
    latency_p99_ms: float = math.nan
    missing_commands: int = 0
    watchdog_trips: int = 0
    refused_steps: int = 0

    @property
    def diverged(self) -> bool:
        """The plant refused steps because the integration broke down (a runaway arm)."""
        return self.refused_steps > 0


def status_name(node: str = PLANT_NODE) -> str:
    """The full name of the plant's "commands" status (``arm_plant: commands``)."""
    return f"{node}: {COMMANDS_STATUS}"


def parse(values: Mapping[str, str]) -> PlantStatus:
    """The figures out of the status's key-values; a key not there keeps its default."""
    return PlantStatus(
        steps=int(values.get(STEPS, "0")),
        late_steps_pct=float(values.get(LATE_STEPS_PCT, "nan")),
        latency_p50_ms=float(values.get(LATENCY_P50_MS, "nan")),
        latency_p99_ms=float(values.get(LATENCY_P99_MS, "nan")),
        missing_commands=int(values.get(MISSING_COMMANDS, "0")),
        watchdog_trips=int(values.get(WATCHDOG_TRIPS, "0")),
        refused_steps=int(values.get(REFUSED_STEPS, "0")),
    )
