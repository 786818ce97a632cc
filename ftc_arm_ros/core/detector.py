"""Actuator fault detection and isolation (FDI) from the measured motion and the applied commands.

The rule, step by step on samples k = 0, 1, ... (times in whole nanoseconds), for B runs at once:

1. Torque balance. The arm obeys tau = M(q) qddot + C(q, qdot) qdot + G(q), which is linear in
   the base parameters theta = (a, b, d, g1, g2) of :class:`~ftc_arm_ros.core.arm.ArmModel`
   (M11 = a + b cos q2, M12 = d + b cos q2 / 2, M22 = d, h = kc b with kc = 1/2 for the
   "consistent" Coriolis form and 1 for "paper"): tau_i = Y_i . theta with

       Y_1 = [acc1, cos q2 (acc1 + acc2/2) - kc sin q2 qdot2 (2 qdot1 + qdot2), acc2, cos q1, cos(q1+q2)]
       Y_2 = [0, cos q2 acc1 / 2 + kc sin q2 qdot1^2, acc1 + acc2, 0, cos(q1+q2)].

   Over the interval (t_{k-1}, t_k] the command u_{k-1} was held; acc = (qdot_k - qdot_{k-1}) / dt_k
   is the interval's mean acceleration and Y is evaluated at the interval's midpoint state. No
   acceleration is measured and none is differentiated twice.
2. Filter. Y and u pass through the same first-order low-pass of bandwidth ``filter_bandwidth``,
   discretised exactly (beta = -expm1(-bandwidth dt_k)), starting at the first interval's values.
   The filter is linear, so the filtered pair still obeys uf_i = Yf_i . theta on a healthy arm,
   while the differentiated sensor noise in acc is averaged away.
3. Learning the healthy arm. For the first ``learning_time`` s the actuators are assumed healthy
   (applied = commanded) and each joint accumulates the normal equations A_i += Yf_i Yf_i^T,
   c_i += Yf_i uf_i. At the first sample after that, theta_hat_i = solve(A_i + rho_i I,
   c_i + rho_i theta_nom) with rho_i = prior_weight trace(A_i) / 5: a ridge regression toward
   the nominal parameters, so what the motion did not excite (joint 2's zero columns, nearly
   collinear directions) stays nominal. The plant may differ from the nominal model by +-20 % in
   masses and lengths, which makes its apparent effectiveness 0.5-1.7 against that model: a
   fixed threshold on the nominal model cannot separate that from a fault, the learnt one can.
   ``learning_time = 0`` uses theta_nom.
4. Test per actuator, after learning: the torque the arm received, filtered, is tau_hat_i =
   Yf_i . theta_hat_i; the residual r_i = uf_i - tau_hat_i fails the test when
   |r_i| > (1 - alpha_threshold) |uf_i| + residual_floor: an effectiveness below alpha_threshold
   (or above 2 - alpha_threshold) where the command is large enough to judge.
   estimated_alpha_i = tau_hat_i / uf_i where |uf_i| > residual_floor, else NaN.
5. Hold and latch. A detection needs the test to fail on hold_steps = max(1, ceil(hold_time / dt
   - 1e-9)) consecutive samples (dt given to the constructor; the 1e-9 keeps 0.07 s / 0.01 s at 7).
   Level 0 is OK, 1 WARN (failing, hold not complete), 2 ERROR (detected, at the sample that
   completed the hold). ERROR is latched for the run: an intermittent fault that
   switches off must not make its actuator look healthy. No test and no WARN while learning.
6. Times. Samples carry integer nanoseconds (a ROS stamp's resolution) and dt_k = (t_k - t_{k-1})
   / 1e9, so a core run at dt = 0.001 and a node reading stamps compute the same floats. The
   first sample only starts the run; a time not after the previous one, a non-finite value or a
   wrong shape is refused (:class:`DetectorError`) and changes nothing.

Each joint's test uses only that joint's command and torque balance, which is what isolates the
faulted actuator: a fault on actuator 1 changes the motion of both joints, but the torque the
learnt model sees at joint 2 still equals the command of joint 2.

Any arm. The torque balance is a :class:`TorqueRegressor`: the paper arm's five base
parameters above (:class:`PaperRegressor`, what a list of ``ArmModel`` gives), or a URDF
arm's base parameters through pinocchio's joint torque regressor
(:class:`~ftc_arm_ros.core.urdf.BaseRegressor`: 6 for paper_2dof.urdf, 15 for the 3-DoF arm,
43 for the Panda). The rule above is the same for n joints and P parameters; the ridge's
rho_i = prior_weight trace(A_i) / P.

One implementation serves a single run and a ROS node (B = 1) and the batch engine (B = 1000);
every operation is elementwise over the batch, so run b of a batch computes the same floats as a
detector of that run alone. Steps 1, 2, 4 and 5 and the sums of step 3 run in compiled loops over
lanes and joints (:mod:`ftc_arm_ros.core.kernels.detector`: a few us per sample at B = 1, where
numpy's per-call overhead cost some 40); the checks, the fit and the messages stay here.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple, NoReturn, Protocol

import numpy as np
from numpy.typing import ArrayLike

from .arm import ArmModel, ArmParams
from .errors import ConfigError, FtcArmError
from .faults import FaultTimeline
from .kernels import detector as kernels
from .params import DetectorParams
from .types import FloatArray, IntArray
from .urdf import BaseRegressor, Robot

OK, WARN, ERROR = 0, 1, 2
"""The levels of :attr:`FaultDetector.level` (those of diagnostic_msgs/DiagnosticStatus)."""
N_PARAMS = 5
"""Base parameters theta = (a, b, d, g1, g2)."""
_SNAPSHOT_VERSION = 2
_COUNT_MAX = 2**63 - 1
"""The hold the compiled test takes (int64): a longer one is never completed either."""


class DetectorError(FtcArmError, ValueError):
    """A sample or snapshot the detector cannot take; nothing is changed when it is raised.

    A time not after the previous one, a non-finite value, a wrong shape, or a snapshot of
    another detector.
    """


def base_parameters(model: ArmModel) -> tuple[tuple[float, float, float, float, float], float]:
    """(theta = (a, b, d, g1, g2), kc) of a model: what the regressor multiplies."""
    kc = 0.5 if model.params.coriolis == "consistent" else 1.0
    return (model._a, model._b, model._d, model._g1, model._g2), kc


def regressor(q: FloatArray, qdot: FloatArray, acc: FloatArray, kc: FloatArray) -> FloatArray:
    """Y of shape (B, 2, 5) with tau_i = Y_i . theta, at states (B, 2) and accelerations (B, 2).

    Lane by lane (compiled: :func:`~ftc_arm_ros.core.kernels.detector.paper_regressor`)::

        c2 = cos q2, ks2 = kc sin q2, c12 = cos(q1 + q2)
        Y_1 = [a1, c2 (a1 + 0.5 a2) - ks2 v2 (2 v1 + v2), a2, cos q1, c12]
        Y_2 = [0, 0.5 c2 a1 + ks2 v1 v1, a1 + a2, 0, c12]
    """
    b = q.shape[0]
    y = np.empty((b, 2, N_PARAMS))
    kc_lanes = np.array(np.broadcast_to(kc, (b,)), dtype=np.float64)  # a copy: writable, as the detector's own
    kernels.paper_regressor(_c_order(q), _c_order(qdot), _c_order(acc), kc_lanes, y)
    return y


def _c_order(x: ArrayLike) -> FloatArray:
    """``x`` as a C-ordered float64 array (a copy only if it is not one): one layout, one compiled kernel."""
    return np.ascontiguousarray(x, dtype=np.float64)


class TorqueRegressor(Protocol):
    """tau = Y(q, qdot, qddot) theta for B lanes: what the detector fits and tests."""

    @property
    def n(self) -> int:
        """Joints (actuators)."""
        ...

    @property
    def size(self) -> int:
        """Lanes B."""
        ...

    @property
    def parameters(self) -> int:
        """P, the length of theta."""
        ...

    @property
    def theta_nom(self) -> FloatArray:
        """(B, P): each lane's nominal parameters, which the ridge pulls toward."""
        ...

    def __call__(self, q: FloatArray, qdot: FloatArray, qddot: FloatArray) -> FloatArray:
        """Y of every lane, (B, n, P)."""
        ...


class PaperRegressor:
    """The paper arm's :func:`regressor` and base parameters of B nominal models."""

    n = 2
    parameters = N_PARAMS

    def __init__(self, nominal: Sequence[ArmModel]) -> None:
        base = [base_parameters(m) for m in nominal]
        self.theta_nom: FloatArray = np.array([t for t, _ in base], dtype=float)
        self.kc: FloatArray = np.array([k for _, k in base], dtype=float)
        self.size = len(nominal)

    def __call__(self, q: FloatArray, qdot: FloatArray, qddot: FloatArray) -> FloatArray:
        """Y (B, 2, 5).

        :class:`FaultDetector` does not call this: it computes the same Y inside its compiled step.
        """
        return regressor(q, qdot, qddot, self.kc)


class ActuatorStatus(NamedTuple):
    """One actuator's state in words and numbers, for a diagnostics message or a log line."""

    level: int
    detected_at: float | None
    """When the fault was detected, in s; None while not detected."""
    estimated_alpha: float | None
    """The effectiveness the learnt model sees; None while learning or with too small a command."""
    message: str


def hold_steps(hold_time: float, dt: float) -> int:
    """The consecutive failing samples a detection needs (the 1e-9 keeps 0.07 s / 0.01 s at 7)."""
    return max(1, math.ceil(hold_time / dt - 1e-9))


def check_sample_period(params: DetectorParams, dt: object) -> float:
    """``dt`` as the detector's sample period, or :class:`ConfigError`.

    It must be finite, > 0, and slow enough for ``params.filter_bandwidth`` (below the Nyquist
    frequency pi / dt): the one check the constructor, the batch engine and a campaign make.
    """
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not (math.isfinite(dt) and dt > 0.0):
        raise ConfigError(f"fault_detector.dt: {dt!r}; expected the sample period in s, finite and > 0")
    if params.filter_bandwidth * dt > math.pi:
        raise ConfigError(
            f"fault_detector.filter_bandwidth: {params.filter_bandwidth:g} rad/s is above the Nyquist "
            f"frequency pi / dt = {math.pi / dt:g} rad/s of samples every {dt:g} s: the filter would pass "
            "the differentiated noise; use a bandwidth well below it")
    return float(dt)


class FaultDetector:
    """The detector of B runs stepped together (B = 1 for one run or a node); see the module doc."""

    def __init__(self, nominal: Sequence[ArmModel] | TorqueRegressor, params: DetectorParams, dt: float) -> None:
        """``nominal``: one ArmModel per run (the paper's arm) or a :class:`TorqueRegressor` of B lanes."""
        regress = PaperRegressor(nominal) if isinstance(nominal, Sequence) else nominal
        if regress.size == 0:
            raise ConfigError("fault_detector: no nominal model given; expected one ArmModel per run")
        self.params = params
        self.dt = check_sample_period(params, dt)
        self.batch = regress.size
        self.joints = regress.n
        self._p = regress.parameters
        self._regress = regress
        self._kc: FloatArray | None = regress.kc if type(regress) is PaperRegressor else None
        """The paper arm's kc per lane: its Y is computed inside the compiled step; None: ``regress`` gives Y."""
        self._theta_nom: FloatArray = np.asarray(regress.theta_nom, dtype=np.float64)
        self.hold_steps = hold_steps(params.hold_time, self.dt)
        self._learning_ns = round(params.learning_time * 1e9)
        self._reset()

    def _reset(self) -> None:
        b, n, p = self.batch, self.joints, self._p
        self._t0_ns: int | None = None
        self._prev_t_ns: int | None = None
        self._gap = False
        self._q_prev: FloatArray = np.zeros((b, n))
        self._qdot_prev: FloatArray = np.zeros((b, n))
        self._filtered = False
        self._yf: FloatArray = np.zeros((b, n, p))
        self._uf: FloatArray = np.zeros((b, n))
        self._a: FloatArray = np.zeros((b, n, p, p))
        self._c: FloatArray = np.zeros((b, n, p))
        self._learned = self._learning_ns == 0
        self._theta_hat: FloatArray = np.repeat(self._theta_nom[:, None, :], n, axis=1)
        self._count: IntArray = np.zeros((b, n), dtype=np.int64)
        self._detected_at_ns: IntArray = np.full((b, n), -1, dtype=np.int64)
        self._level: IntArray = np.zeros((b, n), dtype=np.int64)
        self._alpha: FloatArray = np.full((b, n), np.nan)
        self._residual: FloatArray = np.full((b, n), np.nan)

    # --- inputs --------------------------------------------------------------------------------

    def _pairs(self, name: str, value: ArrayLike) -> FloatArray:
        """``value`` checked (shape, then finite) and copied, C-ordered: the refusals in their order."""
        arr = np.array(value, dtype=float, order="C")  # a copy: the caller may reuse its buffer
        n = self.joints
        if arr.shape != (self.batch, n):
            if arr.shape != (n,) or self.batch != 1:
                raise DetectorError(f"fault_detector: {name} has shape {arr.shape}; expected ({self.batch}, {n})"
                                    + (f" or ({n},)" if self.batch == 1 else ""))
            arr = arr.reshape(1, n)
        if math.isfinite(np.add.reduce(arr, axis=None)):  # one cheap test; only a sum that is not finite is looked into
            return arr
        bad = ~np.isfinite(arr)
        if bad.any():
            runs = sorted({int(r) for r in np.nonzero(bad)[0]})
            raise DetectorError(f"fault_detector: {name} is not finite in run(s) {runs[:5]} "
                                f"({arr[bad][0]!r}); the sample is refused, nothing changed")
        return arr

    def _shaped(self, value: ArrayLike | None) -> FloatArray | None:
        """``value`` as a (B, n) float array without a copy or a look at its values; None if it is not one.

        The fast path's check: what it lets through is read, never kept (a kernel copies it).
        """
        if value is None:
            return None
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            return None
        if arr.shape == (self.batch, self.joints):
            return arr
        return arr.reshape(1, self.joints) if self.batch == 1 and arr.shape == (self.joints,) else None

    def _refuse(self, q: ArrayLike, qdot: ArrayLike, u: ArrayLike | None) -> NoReturn:
        """Raise the first refusal of a sample the fast path found wanting, checking in the order of the rule."""
        self._pairs("q", q)
        self._pairs("qdot", qdot)
        if u is not None:
            self._pairs("u", u)
        raise DetectorError("fault_detector: u is None after the first sample; expected the command "
                            "applied since the previous sample")

    def update(self, t_ns: int, q: ArrayLike, qdot: ArrayLike, u: ArrayLike | None) -> None:
        """Take the sample at ``t_ns`` (measured q, qdot) and the command ``u`` applied since the last.

        The first sample only starts the run (``u`` may be None). Raises :class:`DetectorError`
        and changes nothing for a time not after the previous one or a non-finite input.
        """
        try:
            t = operator.index(t_ns)
        except TypeError:
            raise DetectorError(f"fault_detector: t_ns {t_ns!r} is not an integer; expected whole "
                                "nanoseconds") from None
        if self._prev_t_ns is not None and t <= self._prev_t_ns:
            raise DetectorError(f"fault_detector: sample at t_ns = {t} is not after the previous one "
                                f"({self._prev_t_ns}); times must increase")
        if self._prev_t_ns is None or self._gap:
            q_start = self._pairs("q", q)
            qdot_start = self._pairs("qdot", qdot)
            if u is not None:
                self._pairs("u", u)
            if self._prev_t_ns is None:
                self._t0_ns = t
            self._prev_t_ns = t
            self._q_prev, self._qdot_prev = q_start, qdot_start
            self._filtered = self._gap = False
            return
        # The fast path: shapes here, finiteness in the kernel before it writes anything; a refusal's
        # message is then found by the full checks in the rule's order (_refuse).
        qa, va, ua = self._shaped(q), self._shaped(qdot), self._shaped(u)
        if qa is None or va is None or ua is None:
            self._refuse(q, qdot, u)
        dt = (t - self._prev_t_ns) / 1e9
        beta = -math.expm1(-self.params.filter_bandwidth * dt)
        assert self._t0_ns is not None
        learn = not self._learned and t - self._t0_ns <= self._learning_ns
        if self._kc is not None:
            if not kernels.paper_step(qa, va, ua, dt, beta, self._kc, self._q_prev, self._qdot_prev, self._yf,
                                      self._uf, self._filtered, learn, self._a, self._c):
                self._refuse(q, qdot, u)
        else:
            if not kernels.finite(qa, va, ua):
                self._refuse(q, qdot, u)
            acc = (va - self._qdot_prev) / dt
            y = self._regress(0.5 * (qa + self._q_prev), 0.5 * (va + self._qdot_prev), acc)
            kernels.filter_step(_c_order(y), _c_order(ua), self._yf, self._uf, beta, self._filtered, learn,
                                self._a, self._c)
            self._q_prev, self._qdot_prev = np.array(qa, order="C"), np.array(va, order="C")
        self._filtered = True
        self._prev_t_ns = t
        if learn:
            return
        if not self._learned:
            self._fit()
        self._test(t)

    def _fit(self) -> None:
        """Theta_hat from the learnt normal equations, ridged toward the nominal parameters."""
        trace = np.trace(self._a, axis1=-2, axis2=-1)
        rho = np.where(trace > 0.0, self.params.prior_weight * trace / self._p, 1.0)  # no data: nominal
        lhs = self._a + rho[..., None, None] * np.eye(self._p)
        rhs = self._c + rho[..., None] * self._theta_nom[:, None, :]
        self._theta_hat = _c_order(np.linalg.solve(lhs, rhs[..., None])[..., 0])
        self._learned = True

    def _test(self, t_ns: int) -> None:
        """The test at ``t_ns`` on tau_hat = Yf . theta_hat (:func:`~ftc_arm_ros.core.kernels.detector.judge`).

        Five parameters (the paper arm's) are added left to right in the kernel; a URDF arm's P
        terms are numpy's sum over the last axis, as they always were.
        """
        p = self.params
        judged = (self._uf, 1.0 - p.alpha_threshold, p.residual_floor, min(self.hold_steps, _COUNT_MAX), t_ns,
                  self._count, self._detected_at_ns, self._level, self._alpha, self._residual)
        if self._p == N_PARAMS:
            kernels.judge5(self._yf, self._theta_hat, *judged)
        else:
            kernels.judge(_c_order((self._yf * self._theta_hat).sum(axis=-1)), *judged)

    # --- outputs -------------------------------------------------------------------------------

    @property
    def level(self) -> IntArray:
        """(B, n): 0 OK, 1 WARN, 2 ERROR per actuator."""
        return self._level.copy()

    @property
    def detected_at_ns(self) -> IntArray:
        """(B, n): the t_ns at which each actuator's fault was detected, -1 while not."""
        return self._detected_at_ns.copy()

    @property
    def estimated_alpha(self) -> FloatArray:
        """(B, n): the effectiveness the learnt model sees (NaN while learning or where |uf| is small)."""
        return self._alpha.copy()

    @property
    def residual(self) -> FloatArray:
        """(B, n): the latest residual uf - tau_hat in N m (NaN before the first test)."""
        return self._residual.copy()

    @property
    def theta_hat(self) -> FloatArray:
        """(B, n, P): the base parameters each joint's test uses (nominal until learnt)."""
        return self._theta_hat.copy()

    @property
    def learned(self) -> bool:
        """True once the test runs: learning is over (or there was none)."""
        return self._learned

    def statuses(self, run: int = 0) -> tuple[ActuatorStatus, ...]:
        """Every actuator of ``run`` in words: what a diagnostics message or log line says."""
        if not 0 <= run < self.batch:
            raise DetectorError(f"fault_detector: run {run} does not exist; expected 0 .. {self.batch - 1}")
        out = []
        for i in range(self.joints):
            level = int(self._level[run, i])
            at_ns = int(self._detected_at_ns[run, i])
            at = at_ns / 1e9 if at_ns >= 0 else None
            alpha = float(self._alpha[run, i])
            if not self._learned:
                until = "" if self._t0_ns is None else f" until {(self._t0_ns + self._learning_ns) / 1e9:.3f} s"
                message = f"learning the healthy arm{until}"
            elif at is not None:
                message = f"fault detected at {at:.3f} s"
            elif level == WARN:
                message = f"residual beyond threshold for {int(self._count[run, i])} of {self.hold_steps} samples"
            else:
                message = "healthy"
            out.append(ActuatorStatus(level, at, alpha if math.isfinite(alpha) else None, message))
        return tuple(out)

    def retune(self, params: DetectorParams) -> None:
        """New thresholds from the next sample on, keeping the learnt model and every detection.

        Only ``alpha_threshold``, ``residual_floor`` and ``hold_time`` may change: the others
        shape what was learnt (a node declares them read-only).
        """
        fixed = [k for k in ("learning_time", "filter_bandwidth", "prior_weight")
                 if getattr(params, k) != getattr(self.params, k)]
        if fixed:
            raise DetectorError(f"fault_detector.{fixed[0]}: cannot change while running (it shapes the learnt "
                                "model); restart the detector with the new value")
        self.params = params
        self.hold_steps = hold_steps(params.hold_time, self.dt)

    def skip(self) -> None:
        """Forget the previous sample: the next one starts a new interval (a command was lost).

        The learnt model, the filter's absence of memory and the detections stay; learning goes
        on counting from the run's first sample.
        """
        self._gap = True

    # --- checkpoint ----------------------------------------------------------------------------

    def _identity(self) -> dict[str, Any]:
        return {"version": _SNAPSHOT_VERSION, "batch": self.batch, "dt": self.dt, "params": asdict(self.params),
                "theta_nominal": self._theta_nom.tolist(),
                "kc": self._regress.kc.tolist() if isinstance(self._regress, PaperRegressor) else None}

    def snapshot(self) -> dict[str, Any]:
        """The whole state as JSON-able values (NaN as None), for a node to checkpoint and resume."""
        def floats(a: FloatArray) -> list[list[float | None]]:
            return [[v if math.isfinite(v) else None for v in row] for row in a.tolist()]  # JSON has no NaN

        return {
            "identity": self._identity(),
            "t0_ns": self._t0_ns, "prev_t_ns": self._prev_t_ns, "filtered": self._filtered, "gap": self._gap,
            "learned": self._learned, "q_prev": self._q_prev.tolist(), "qdot_prev": self._qdot_prev.tolist(),
            "yf": self._yf.tolist(), "uf": self._uf.tolist(), "a": self._a.tolist(), "c": self._c.tolist(),
            "theta_hat": self._theta_hat.tolist(), "count": self._count.tolist(),
            "detected_at_ns": self._detected_at_ns.tolist(),
            "level": self._level.tolist(), "estimated_alpha": floats(self._alpha),
            "residual": floats(self._residual),
        }

    def restore(self, state: Mapping[str, Any]) -> None:
        """Continue from a :meth:`snapshot` of a detector of the same shape, models, dt and params.

        Raises :class:`DetectorError` (and changes nothing) for a snapshot of another detector.
        """
        mine = self._identity()
        theirs = state.get("identity")
        if theirs != mine:
            diff = ([k for k in mine if not isinstance(theirs, Mapping) or theirs.get(k) != mine[k]]
                    if isinstance(theirs, Mapping) else ["identity"])
            raise DetectorError(f"fault_detector: the snapshot is of another detector (differs in "
                                f"{', '.join(diff)}); restore it into one made with the same models, dt and params")
        b, n, p = self.batch, self.joints, self._p

        def arr(key: str, shape: tuple[int, ...], dtype: Any = float) -> Any:
            out = np.array(state[key], dtype=dtype)  # None (a NaN in JSON) reads back as NaN
            if out.shape != shape:
                raise DetectorError(f"fault_detector: snapshot {key} has shape {out.shape}; expected {shape}")
            return out

        try:
            values = {
                "_q_prev": arr("q_prev", (b, n)), "_qdot_prev": arr("qdot_prev", (b, n)),
                "_yf": arr("yf", (b, n, p)), "_uf": arr("uf", (b, n)),
                "_a": arr("a", (b, n, p, p)), "_c": arr("c", (b, n, p)),
                "_theta_hat": arr("theta_hat", (b, n, p)),
                "_count": arr("count", (b, n), np.int64),
                "_detected_at_ns": arr("detected_at_ns", (b, n), np.int64), "_level": arr("level", (b, n), np.int64),
                "_alpha": arr("estimated_alpha", (b, n)), "_residual": arr("residual", (b, n)),
            }
            t0, prev = state["t0_ns"], state["prev_t_ns"]
            scalars = {"_t0_ns": None if t0 is None else int(t0), "_prev_t_ns": None if prev is None else int(prev),
                       "_filtered": bool(state["filtered"]), "_learned": bool(state["learned"]),
                       "_gap": bool(state.get("gap", False))}
        except (KeyError, TypeError, ValueError) as exc:
            raise DetectorError(f"fault_detector: the snapshot is incomplete or malformed ({exc!r})") from None
        for key, value in {**values, **scalars}.items():
            setattr(self, key, value)


# --- offline use on a core trace -----------------------------------------------------------------


def nominal_models(arms: Sequence[ArmParams], robots: Sequence[Robot | None]) -> list[ArmModel] | BaseRegressor:
    """What the detectors of B runs learn from: the paper's models, or their URDF arms' base regressor.

    The one rule the batch engine, ``detect_trace`` and a bag's replay use: a run whose detector
    has a robot (its ``DetectorConfig.robot``) takes the URDF's base parameters, else its ``arm``.
    """
    if all(r is None for r in robots):
        return [ArmModel(a) for a in arms]
    if any(r is None for r in robots):
        raise ConfigError("fault_detector: one batch mixes analytic and URDF arms; group runs by arm")
    return BaseRegressor([r for r in robots if r is not None])


def detect_series(t_ns: Sequence[int], q: FloatArray, qdot: FloatArray, u: FloatArray,
                  nominal: ArmModel | TorqueRegressor, params: DetectorParams,
                  dt: float) -> tuple[float | None, ...]:
    """Each actuator's detection time in s (None: not detected) over one run's samples.

    ``q``, ``qdot``: measured, (N, n); ``u[k]`` is the command answered at sample k and held until
    sample k + 1, so it is handed over with sample k + 1. A core trace and a bag both come here.
    ``nominal``: the paper's model, or a one-lane regressor (:func:`nominal_models`).
    """
    det = FaultDetector([nominal] if isinstance(nominal, ArmModel) else nominal, params, dt)
    for k, t in enumerate(t_ns):
        det.update(int(t), q[k], qdot[k], u[k - 1] if k > 0 else None)
    return tuple(v / 1e9 if v >= 0 else None for v in (int(a) for a in det.detected_at_ns[0]))


def run_intervals(last_ns: int, period_ns: int) -> int:
    """The sample intervals of a run from its start (stamp 0) to ``last_ns``, at ``period_ns``."""
    return round(last_ns / period_ns)


def detector_coverage(missed: int, intervals: int) -> float:
    """The share (0..1) of a run's ``intervals`` that the detector took, ``missed`` being those it did not.

    The one rule behind the node's ``coverage`` and the metrics' ``detector_coverage``: what the
    detector could not judge (before its first state, a lost command) is out of its verdicts,
    and a figure below 1 says so. A run without intervals is covered (nothing of it was missed).
    """
    if intervals <= 0:
        return 1.0
    return min(1.0, max(0.0, (intervals - missed) / intervals))


@dataclass(frozen=True)
class DetectionMetrics:
    """How a run's detections compare with its fault timeline."""

    detection_delay_s: list[float | None]
    """Per actuator: detection time minus onset; None when missed, never faulted, or early."""
    false_alarm: bool
    """Some actuator was detected before its onset, or detected without ever being faulted."""
    onset_s: list[float | None]
    """Per actuator: the first sample time at which it is not healthy; None if never."""

    def report_keys(self) -> dict[str, Any]:
        """The two keys of the metrics JSON (``sim``, ``metrics``, the sweep's rows)."""
        return {"detection_delay_s": self.detection_delay_s, "false_alarm": self.false_alarm}


def detection_metrics(detected_at: Sequence[float | None], timeline: FaultTimeline,
                      t_ns: Sequence[int] | IntArray) -> DetectionMetrics:
    """Score detections against the timeline evaluated on the run's own samples ``t_ns``.

    An actuator is unhealthy at a sample when the timeline gives it alpha != 1, a bias != 0 or
    stuck there; its onset is the first such sample.
    """
    n = timeline.joints
    if len(detected_at) != n:
        raise DetectorError(f"detection_metrics: {len(detected_at)} detection times; expected {n}, one per actuator")
    onset: list[float | None] = [None] * n
    for t in t_ns:
        ti = int(t)
        alpha, bias, stuck = timeline.alpha(ti), timeline.bias_at(ti), timeline.stuck_at(ti)
        for i in range(n):
            if onset[i] is None and (alpha[i] != 1.0 or bias[i] != 0.0 or stuck[i]):
                onset[i] = ti / 1e9
        if all(o is not None for o in onset):
            break
    delays: list[float | None] = [None] * n
    false_alarm = False
    for i in range(n):
        at, start = detected_at[i], onset[i]
        if at is None:
            continue
        if start is None or at < start:
            false_alarm = True
        else:
            delays[i] = at - start
    return DetectionMetrics(delays, false_alarm, onset)


__all__ = [
    "ERROR",
    "OK",
    "WARN",
    "ActuatorStatus",
    "DetectionMetrics",
    "DetectorError",
    "DetectorParams",
    "FaultDetector",
    "PaperRegressor",
    "TorqueRegressor",
    "base_parameters",
    "check_sample_period",
    "detect_series",
    "detection_metrics",
    "detector_coverage",
    "hold_steps",
    "nominal_models",
    "regressor",
    "run_intervals",
]
