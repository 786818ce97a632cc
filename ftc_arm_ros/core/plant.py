"""The simulated arm as one object: faults, disturbance, saturation, RK4 and sensor noise.

Step k (t_k = k dt) applies tau_k = sat(diag(alpha(t_k)) u_k + b(t_k) + d(t_k)) over
[t_k, t_k+1] and integrates; a stuck actuator delivers, instead of alpha_i u_i + b_i, the
output it had when it stuck. The core simulation and ``arm_plant`` both step this class, so
they agree to the last bit; ``arm_plant`` only adds the messages around it.

A step whose integration breaks down (a runaway arm) is refused: nothing changes, no
noise is used up and no saturation counted, so the step can be retried and gives what it
would have given the first time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .arm import ArmModel, State
from .faults import Disturbance, FaultState, FaultTimeline
from .stamps import to_ns
from .types import Joints, Pair


def saturate(x: float, limit: float) -> float:
    """Clip x to [-limit, limit]; a limit of 0 means no limit."""
    if limit <= 0.0:
        return x
    return -limit if x < -limit else limit if x > limit else x


class Actuation(NamedTuple):
    """What the actuators did over one step (a NamedTuple: one is made per step, cheaply)."""

    alpha: Joints
    """The effectiveness applied (0 where stuck)."""
    output: Pair
    """The actuators' own output, alpha_i u_i + b_i (or the held value of a stuck one)."""
    tau: Pair
    """The torque applied: output + d, saturated."""
    saturated: tuple[bool, bool]
    """Which joints ran into ``torque_limit``."""


@dataclass(frozen=True)
class SensorNoiseParams:
    """Seeded Gaussian noise on the measured joint positions (rad) and velocities (rad/s)."""

    position_std: Joints = (0.0, 0.0)
    velocity_std: Joints = (0.0, 0.0)
    seed: int = 0

    @property
    def noisy(self) -> bool:
        """True when any standard deviation is above 0."""
        return any(s > 0.0 for s in (*self.position_std, *self.velocity_std))


class SensorNoise:
    """What a controller measures of the state: the truth plus one draw of four per step.

    The draw for step k is made once, however often step k is measured (a plant resends a
    state), so the core and a plant that resends see the same numbers.
    """

    def __init__(self, params: SensorNoiseParams) -> None:
        self._params = params
        self._noisy = params.noisy
        self._rng = np.random.default_rng(params.seed)
        self._k: int | None = None
        self._draw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    @property
    def params(self) -> SensorNoiseParams:
        """The standard deviations and seed; a new value keeps the stream and changes the scale."""
        return self._params

    @params.setter
    def params(self, value: SensorNoiseParams) -> None:
        self._params, self._noisy = value, value.noisy

    def measure(self, k: int, x: State) -> State:
        """The measured state of step ``k`` whose true state is ``x``."""
        if not self._noisy:
            return x
        p = self._params
        if self._k != k:
            n = self._rng.standard_normal(4)
            self._k, self._draw = k, (float(n[0]), float(n[1]), float(n[2]), float(n[3]))
        n1, n2, n3, n4 = self._draw
        return (x[0] + p.position_std[0] * n1, x[1] + p.position_std[1] * n2,
                x[2] + p.velocity_std[0] * n3, x[3] + p.velocity_std[1] * n4)

    def snapshot(self) -> dict[str, Any]:
        """The generator's position and the latest draw (JSON-able), for a resumed plant."""
        return {"generator": dict(self._rng.bit_generator.state), "k": self._k, "draw": list(self._draw)}

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from a :meth:`snapshot`."""
        self._rng.bit_generator.state = dict(state["generator"])
        self._k = None if state["k"] is None else int(state["k"])
        d = [float(v) for v in state["draw"]]
        self._draw = (d[0], d[1], d[2], d[3])


class Plant:
    """The arm and its actuators, stepped one control period at a time.

    ``faults`` holds the timeline in force and what arrived to change it
    (:class:`~ftc_arm_ros.core.faults.FaultState`): a step first takes what arrived.
    """

    def __init__(self, model: ArmModel, dt: float, torque_limit: Joints, disturbance: Disturbance,
                 faults: FaultTimeline, initial: tuple[float, ...], max_command: float = math.inf) -> None:
        self.model = model
        self.max_command = max_command
        self.dt = dt
        self.torque_limit = torque_limit
        self.disturbance = disturbance
        self.faults = FaultState(faults)
        self.k = 0
        q1, q2, v1, v2 = initial  # the paper's arm: (q1, q2, qdot1, qdot2)
        self.x: State = (q1, q2, v1, v2)
        self.tau: Pair = (0.0, 0.0)
        """The torque applied over the step that ended at :attr:`x` (zero at k = 0)."""
        self.output: Pair = (0.0, 0.0)
        """The actuators' output over that step: what a stuck actuator keeps delivering."""

    @property
    def t(self) -> float:
        """Sim time of the current state, k dt."""
        return self.k * self.dt

    @property
    def t_ns(self) -> int:
        """Sim time of the current state in whole nanoseconds, as its stamp says."""
        return to_ns(self.k * self.dt)

    def unsafe(self, u: Pair) -> str | None:
        """Why the plant refuses command ``u`` (beyond ``max_command``), or None if it takes it."""
        if abs(u[0]) > self.max_command or abs(u[1]) > self.max_command:
            return f"command {list(u)} beyond max_command {self.max_command:g} N m"
        return None

    def actuation(self, u: Pair) -> Actuation:
        """What command ``u`` would do over the next step (draws its noise, uses nothing up)."""
        faults = self.faults
        faults.take()
        t = self.k * self.dt
        alpha, bias, stuck = faults.applied(round(t * 1e9))  # the stamp's nanoseconds (core.stamps.to_ns)
        d = self.disturbance.at(t)
        if stuck is None:
            out1 = alpha[0] * u[0] + bias[0]
            out2 = alpha[1] * u[1] + bias[1]
        else:
            out1 = self.output[0] if stuck[0] else alpha[0] * u[0] + bias[0]
            out2 = self.output[1] if stuck[1] else alpha[1] * u[1] + bias[1]
        lim1, lim2 = self.torque_limit
        tau1 = saturate(out1 + d[0], lim1) if lim1 > 0.0 else out1 + d[0]
        tau2 = saturate(out2 + d[1], lim2) if lim2 > 0.0 else out2 + d[1]
        sat = (lim1 > 0.0 and abs(tau1) >= lim1, lim2 > 0.0 and abs(tau2) >= lim2)
        return Actuation(alpha, (out1, out2), (tau1, tau2), sat)

    def step(self, u: Pair) -> Actuation | None:
        """Apply ``u`` over one step and integrate; None (and nothing changed) if the state diverged."""
        a = self.actuation(u)
        try:
            x = self.model.rk4_step(self.x, a.tau[0], a.tau[1], self.dt)
        except (ValueError, OverflowError, ZeroDivisionError):
            return None
        if not math.isfinite(x[0] + x[1] + x[2] + x[3]):  # one test for all four (a NaN or inf spreads)
            return None
        self.x, self.tau, self.output = x, a.tau, a.output
        self.k += 1
        if self.disturbance.noisy:
            self.disturbance.commit()
        return a
