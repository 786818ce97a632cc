"""What arm_plant's two drivers (lockstep, realtime) may use of the plant: the whole interface between them.

The drivers decide when the arm steps; the plant node owns the arm, its publishers and its
state. Declaring the part the drivers touch here, and nothing of the node itself, keeps the
drivers off :mod:`.arm_plant` (which builds them) and says what a new driver may rely on.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import rclpy
from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.timer import Timer
from rclpy.topic_endpoint_info import TopicEndpointInfo

from ..core.arms import Arm
from ..core.config import PlantConfig
from ..core.types import Pair
from .streams import StreamGuard


class DrivenPlant(Protocol):
    """The plant as its driver sees it (:class:`~ftc_arm_ros.nodes.arm_plant.ArmPlant` is one)."""

    config: PlantConfig
    model: Arm
    command_guard: StreamGuard
    started: bool
    """The first state has gone out (the start gates have opened)."""
    waiting: bool
    """A state is out and its command has not come yet; the driver clears it when one answers."""
    state_wall: float
    """Steady time the latest state went out."""

    @property
    def context(self) -> rclpy.Context:
        """The node's context: a driver acts only while it is up."""

    @property
    def t(self) -> float:
        """Sim time of the current state."""

    @property
    def x(self) -> tuple[float, ...]:
        """The current true state (q1, q2, qdot1, qdot2)."""

    def step(self, u: Pair) -> bool:
        """Apply ``u`` over one step; False if the step was refused (the state stands)."""

    def publish_state(self) -> None:
        """Send the current state (and clock) out; sets ``waiting`` and ``state_wall``."""

    def endpoints(self, pubs: list[TopicEndpointInfo] | None = None) -> tuple[set[bytes], set[bytes]]:
        """GIDs of the command publishers and of the joint_states subscribers now."""

    def get_logger(self) -> RcutilsLogger:
        """The node's logger."""

    def create_timer(self, timer_period_sec: float, callback: Callable[..., Any],
                     callback_group: CallbackGroup | None = None, clock: Clock | None = None,
                     autostart: bool = True) -> Timer:
        """A timer of the node (rclpy's signature)."""
