"""The simulated arm as one object: faults, disturbance, saturation, RK4 and sensor noise.

Step k (t_k = k dt) applies tau_k = sat(diag(alpha(t_k)) u_k + b(t_k) + d(t_k)) over
[t_k, t_k+1] and integrates; a stuck actuator delivers, instead of alpha_i u_i + b_i, the
output it had when it stuck. ``arm_plant`` steps :class:`Plant`, one run at a time; the batch
engine steps B runs. Both take the fault timeline, the actuators (:func:`actuate`), the
integration, the disturbance and the noise (:mod:`.noise`) from the same functions, so they
agree to the last bit; ``arm_plant`` only adds the messages around it.

A step whose integration breaks down (a runaway arm) is refused: nothing changes, no
noise is used up and no saturation counted, so the step can be retried and gives what it
would have given the first time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .arms import Arm, rk4_step
from .faults import Disturbance, FaultState, FaultTimeline
from .noise import NoiseStream
from .stamps import to_ns
from .types import BoolArray, FloatArray, Joints


class Actuation(NamedTuple):
    """What the actuators did over one step (a NamedTuple: one is made per step, cheaply)."""

    alpha: Joints
    """The effectiveness applied (0 where stuck)."""
    output: tuple[float, ...]
    """The actuators' own output, alpha_i u_i + b_i (or the held value of a stuck one)."""
    tau: tuple[float, ...]
    """The torque applied: output + d, saturated."""
    saturated: tuple[bool, ...]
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
    """What a controller measures of the state: the truth plus one draw of 2n per step (:mod:`.noise`).

    The draw for step k is made once, however often step k is measured (a plant resends a
    state), so the core and a plant that resends see the same numbers.
    """

    def __init__(self, params: SensorNoiseParams) -> None:
        self._params = params
        self._noisy = params.noisy
        scale = _scale(params)
        self._stream = NoiseStream([params.seed], scale.shape[1], scale, steps=1)
        """Its scale is the standard deviations in force."""
        self._k: int | None = None
        self._draw = np.zeros(scale.shape[1])

    @property
    def params(self) -> SensorNoiseParams:
        """The standard deviations and seed; a new value keeps the stream and changes the scale."""
        return self._params

    @params.setter
    def params(self, value: SensorNoiseParams) -> None:
        scale = _scale(value)
        if scale.shape != self._stream.scale.shape:
            raise ValueError(f"SensorNoise.params: {scale.shape[1]} standard deviations for a stream of "
                             f"{self._stream.width}; expected one position and one velocity value per joint")
        self._params, self._noisy, self._stream.scale = value, value.noisy, scale

    def measure(self, k: int, x: Sequence[float]) -> tuple[float, ...]:
        """The measured state of step ``k`` whose true state is ``x`` ([q, qdot])."""
        if not self._noisy:
            return tuple(x)
        if self._k != k:
            self._k, self._draw = k, self._stream.draws(1)[0, 0].copy()
        return tuple((np.asarray(x, dtype=np.float64) + self._stream.scale[0] * self._draw).tolist())

    def snapshot(self) -> dict[str, Any]:
        """The generator's position and the latest draw (JSON-able), for a resumed plant."""
        return {"generator": self._stream.state, "k": self._k, "draw": self._draw.tolist()}

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from a :meth:`snapshot`."""
        self._stream.state = dict(state["generator"])
        self._k = None if state["k"] is None else int(state["k"])
        draw = np.array([float(v) for v in state["draw"]])
        if draw.shape != self._draw.shape:
            raise ValueError(f"SensorNoise.restore: a draw of {draw.size} values for a stream of {self._draw.size}")
        self._draw = draw


def _scale(params: SensorNoiseParams) -> FloatArray:
    """(1, 2n): the position then the velocity standard deviations, as the batch engine lays them out."""
    return np.array([[*params.position_std, *params.velocity_std]], dtype=np.float64)


def no_limit(limits: FloatArray) -> FloatArray:
    """A limit of 0 (none) as +inf, so that clipping to it changes nothing."""
    return np.where(limits > 0.0, limits, np.inf)


def actuate(alpha: FloatArray, u: FloatArray, bias: FloatArray | None, stuck: BoolArray | None, held: FloatArray,
            d: FloatArray, limit: FloatArray | None) -> tuple[FloatArray, FloatArray]:
    """The actuators' output and the torque applied, (B, n) each: the one rule of eq. (5) for every plant.

    output = alpha u + b, or for a stuck actuator the ``held`` output it had when it stuck;
    tau = sat(output + d) with ``limit`` (+inf where a joint has none; None: no joint has one).
    """
    out = alpha * u
    if bias is not None:
        out += bias
    if stuck is not None:
        out = np.where(stuck, held, out)
    tau = out + d
    if limit is not None:
        tau = np.minimum(np.maximum(tau, -limit), limit)
    return out, tau


class Plant:
    """The arm and its actuators, stepped one control period at a time: one lane of the batch plant.

    ``faults`` holds the timeline in force and what arrived to change it
    (:class:`~ftc_arm_ros.core.faults.FaultState`): a step first takes what arrived. The
    actuators are :func:`actuate`'s and the integration :func:`~ftc_arm_ros.core.arms.rk4_step`'s,
    as in every batch run.
    """

    def __init__(self, arm: Arm, dt: float, torque_limit: Joints, disturbance: Disturbance,
                 faults: FaultTimeline, initial: tuple[float, ...], max_command: float = math.inf) -> None:
        if arm.size != 1:
            raise ValueError(f"arm: a Plant steps one run; got an arm of {arm.size} lanes")
        self.model = arm
        self.max_command = max_command
        self.dt = dt
        self.torque_limit = torque_limit
        self.disturbance = disturbance
        self.faults = FaultState(faults)
        self.k = 0
        n = arm.n
        if len(initial) != 2 * n:
            raise ValueError(f"initial: {len(initial)} values; the arm's {n} joints need {2 * n} (q, then qdot)")
        self.x: tuple[float, ...] = tuple(float(v) for v in initial)
        self.tau: tuple[float, ...] = (0.0,) * n
        """The torque applied over the step that ended at :attr:`x` (zero at k = 0)."""
        self.output: tuple[float, ...] = (0.0,) * n
        """The actuators' output over that step: what a stuck actuator keeps delivering."""

    @property
    def torque_limit(self) -> Joints:
        """Per joint, the saturation of the applied torque (0: none)."""
        return self._torque_limit

    @torque_limit.setter
    def torque_limit(self, value: Joints) -> None:
        self._torque_limit = value
        limit = no_limit(np.array(value, dtype=np.float64).reshape(1, -1))
        self._limit = limit if np.isfinite(limit).any() else None

    @property
    def t(self) -> float:
        """Sim time of the current state, k dt."""
        return self.k * self.dt

    @property
    def t_ns(self) -> int:
        """Sim time of the current state in whole nanoseconds, as its stamp says."""
        return to_ns(self.k * self.dt)

    def unsafe(self, u: Sequence[float]) -> str | None:
        """Why the plant refuses command ``u`` (beyond ``max_command``), or None if it takes it."""
        if any(abs(v) > self.max_command for v in u):
            return f"command {list(u)} beyond max_command {self.max_command:g} N m"
        return None

    def actuation(self, u: Sequence[float]) -> Actuation:
        """What command ``u`` would do over the next step (draws its noise, uses nothing up)."""
        return self._actuation(u)[0]

    def _actuation(self, u: Sequence[float]) -> tuple[Actuation, FloatArray]:
        """:meth:`actuation` and the applied torque as the (1, n) row the integration takes."""
        faults = self.faults
        faults.take()
        t = self.k * self.dt
        alpha, bias, stuck = faults.applied(round(t * 1e9))  # the stamp's nanoseconds (core.stamps.to_ns)
        d = self.disturbance.at(t)
        rows = np.array((alpha, u, self.output, d, bias), dtype=np.float64)  # one array, five (1, n) views
        out, tau = actuate(rows[0:1], rows[1:2], rows[4:5] if any(bias) else None,
                           None if stuck is None else np.array([stuck], dtype=np.bool_), rows[2:3], rows[3:4],
                           self._limit)
        taus = tuple(tau[0].tolist())
        sat = tuple(lim > 0.0 and abs(v) >= lim for v, lim in zip(taus, self.torque_limit, strict=True))
        return Actuation(alpha, tuple(out[0].tolist()), taus, sat), tau

    def step(self, u: Sequence[float]) -> Actuation | None:
        """Apply ``u`` over one step and integrate; None (and nothing changed) if the state diverged."""
        a, tau = self._actuation(u)
        n = self.model.n
        x = _row(self.x)
        with np.errstate(all="ignore"):  # a runaway arm's inf and nan are caught below
            q, v = rk4_step(self.model, x[:, :n], x[:, n:], tau, self.dt)
        state = (*q[0].tolist(), *v[0].tolist())
        if not all(math.isfinite(s) for s in state):
            return None
        self.x, self.tau, self.output = state, a.tau, a.output
        self.k += 1
        if self.disturbance.noisy:
            self.disturbance.commit()
        return a


def _row(values: Sequence[float]) -> FloatArray:
    return np.array(values, dtype=np.float64).reshape(1, -1)
