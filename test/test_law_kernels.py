"""The batched laws' compiled loops against the numpy expressions they replace, bit for bit.

Each law is driven side by side with a numpy twin (the law's own class with ``command`` written
as the numpy expressions core/laws.py held before its kernels), on identical random inputs: B =
1, 3 and 1000, random gains per lane, torque limits on and off, dt = 0 at the first sample and
now and then later, NaN and inf in some lanes, resets of some lanes, the engine's column views
of its state and read-only arrays. After every step the command, alpha_hat and every state
attribute (the law's ``STATE``) must be the same floats bit for bit, NaN at the same places
(:func:`same_bits`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
from numpy.typing import ArrayLike

from ftc_arm_ros.core.arm import ArmParams
from ftc_arm_ros.core.arms import Arm, analytic_arm
from ftc_arm_ros.core.config import ControllerConfig, load_scenario
from ftc_arm_ros.core.laws import (
    LAWS,
    BatchCtc,
    BatchCtcI,
    BatchFtc,
    BatchFtcRls,
    BatchFtsmcFc,
    BatchLaw,
    BatchMracPid,
    BatchPidFc,
    Sample,
)
from ftc_arm_ros.core.types import FloatArray

pytestmark = pytest.mark.unit

PAPER = load_scenario(Path(__file__).resolve().parents[1] / "config" / "paper.yaml").controller
SEED = 20260114


# --- the numpy twins: each law's command as the numpy expressions it had ------------------------


def numpy_errors(law: BatchCtc, q: FloatArray, v: FloatArray, ref: Sample) -> tuple[FloatArray, FloatArray]:
    de = v - ref.qdot_ref
    s = law.lam * (q - ref.q_ref)
    s += de
    return s, ref.qddot_ref - law.lam * de


def numpy_desired_torque(law: BatchCtc, q: FloatArray, v: FloatArray, ref: Sample) -> tuple[FloatArray, FloatArray]:
    s, r = numpy_errors(law, q, v, ref)
    tau = law.model.inverse_dynamics(q, v, r)
    tau -= law.ks * s
    return tau, s


def numpy_pid(law: BatchPidFc, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
    e = q - ref.q_ref
    law._integral = law._integral + e * ref.dt
    out: FloatArray = -(law.kp * e + law.ki * law._integral + law.kd * (v - ref.qdot_ref))
    return out


class NumpyCtc(BatchCtc):
    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        return numpy_desired_torque(self, q, v, ref)[0]


class NumpyFtc(BatchFtc):
    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        tau, s = numpy_desired_torque(self, q, v, ref)
        old = self._alpha
        w = ref.dt * self.gamma * tau * s
        sq = old * old + 2.0 * w
        new = np.where(sq <= self.lo2, self.lo, np.minimum(np.sqrt(sq), self.hi))
        u: FloatArray = tau / new
        over = np.abs(u) > self.limit
        self._alpha = np.where(over, old, new)
        return np.where(over, np.copysign(np.minimum(np.abs(tau / old), self.limit), u), u)


class NumpyPidFc(BatchPidFc):
    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        u = numpy_pid(self, q, v, ref)
        self._alpha_hat = ref.compensation
        return u / ref.compensation


class NumpyMracPid(BatchMracPid):
    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        u = numpy_pid(self, q, v, ref)
        dt = ref.dt
        if self._qm is None:
            self._qm, self._vm = q.copy(), v.copy()
        else:
            am = ref.qddot_ref + self.two_w * (ref.qdot_ref - self._vm) + self.w_w * (ref.q_ref - self._qm)
            self._vm = self._vm + dt * am
            self._qm = self._qm + dt * self._vm
        s = (v - self._vm) + self.lam * (q - self._qm)
        old = self._theta
        new = np.minimum(np.maximum(old - dt * self.gamma * s * u, 1.0), self.theta_max)
        out = new * u
        over = np.abs(out) > self.limit
        self._theta = np.where(over, old, new)
        return np.where(over, np.maximum(-self.limit, np.minimum(self.limit, old * u)), out)


def libm_power(x: FloatArray, p: FloatArray) -> FloatArray:
    """np.power by the C library's pow element by element (numpy's own takes SVML on long arrays)."""
    pb = np.broadcast_to(p, x.shape)
    return np.array([[math.pow(a, b) for a, b in zip(xr, pr, strict=True)] for xr, pr in zip(x, pb, strict=True)])


class NumpyFtsmcFc(BatchFtsmcFc):
    def power_of(self, x: FloatArray, p: FloatArray) -> FloatArray:
        return libm_power(x, p)

    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        de = v - ref.qdot_ref
        sigma = de + self.lam * (q - ref.q_ref)
        sat = np.minimum(np.maximum(sigma / self.boundary, -1.0), 1.0)
        reach = self.k1 * sigma + self.k2 * self.power_of(np.abs(sigma), self.power) * sat
        r = ref.qddot_ref - self.lam * de - reach
        u = self.model.inverse_dynamics(q, v, r)
        self._alpha_hat = ref.compensation
        return np.asarray(u / ref.compensation, dtype=np.float64)


class NumpyPowerFtsmcFc(NumpyFtsmcFc):
    def power_of(self, x: FloatArray, p: FloatArray) -> FloatArray:
        return np.power(x, p)


class NumpyFtcRls(BatchFtcRls):
    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        tau, s = numpy_desired_torque(self, q, v, ref)
        dt = ref.dt
        if dt > 0.0 and self._q_prev is not None and self._v_prev is not None:
            beta, forget, inv_wdt = self._step_constants(dt)
            q0, v0 = self._q_prev, self._v_prev
            y = self.model.inverse_dynamics((q + q0) * 0.5, (v + v0) * 0.5, (v - v0) / dt)
            if self._y_f is None or self._u_f is None:
                self._y_f, self._u_f = y, self._u_prev.copy()
            else:
                self._y_f = (y - self._y_f) * beta + self._y_f
                self._u_f = (self._u_prev - self._u_f) * beta + self._u_f
            self.numpy_fit(forget, inv_wdt)
        old = self._dhat
        new = old + dt * self.ki * s
        u: FloatArray = (tau - new) / self._alpha
        over = np.abs(u) > self.limit
        self._dhat = np.where(over, old, new)
        u = np.where(over, np.copysign(np.minimum(np.abs((tau - old) / self._alpha), self.limit), u), u)
        self._q_prev, self._v_prev = q.copy(), v.copy()
        self._u_prev = u
        return u

    def numpy_fit(self, forget: FloatArray, inv_wdt: FloatArray) -> None:
        assert self._y_f is not None and self._u_f is not None
        y, phi = self._y_f, self._u_f
        error = y - self._alpha * phi - self._bias
        self._over = np.where(np.abs(error) > self.ratio * np.abs(phi) + self.floor, self._over + 1, 0)
        hit = self._over == self.reset_steps
        paa, pab, pbb = (np.where(hit, p0, p) for p0, p in zip(self.cov0, (self._paa, self._pab, self._pbb),
                                                                strict=True))
        pwa = paa * phi + pab
        pwb = pab * phi + pbb
        inv = 1.0 / (phi * pwa + inv_wdt + pwb)
        ka, kb = pwa * inv, pwb * inv
        alpha = self._alpha + ka * error
        self._bias = self._bias + kb * error
        paa = (paa - ka * pwa) / forget
        pab = (pab - ka * pwb) / forget
        pbb = (pbb - kb * pwb) / forget
        ra = paa / self.cov0[0]
        rb = np.where(self.cov0[2] > 0.0, pbb / self.cov0[2], 0.0)
        cap = np.where(rb > ra, rb, ra)
        self._paa, self._pab, self._pbb = (np.where(cap > 1.0, p / cap, p) for p in (paa, pab, pbb))
        self._alpha = np.minimum(np.maximum(alpha, self.lo), self.hi)


class NumpyCtcI(BatchCtcI):
    def command(self, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
        tau, s = numpy_desired_torque(self, q, v, ref)
        old = self._dhat
        new = old + ref.dt * self.ki * s
        u: FloatArray = (tau - new) / 1.0
        over = np.abs(u) > self.limit
        self._dhat = np.where(over, old, new)
        return np.where(over, np.copysign(np.minimum(np.abs((tau - old) / 1.0), self.limit), u), u)


TWINS: dict[str, type[BatchCtc] | type[BatchPidFc] | type[BatchFtsmcFc]] = {
    "ctc": NumpyCtc, "ftc": NumpyFtc, "pid_fc": NumpyPidFc, "mrac_pid": NumpyMracPid, "ftsmc_fc": NumpyFtsmcFc,
    "ftc_rls": NumpyFtcRls, "ctc_i": NumpyCtcI,
}
"""Each law with a kernel of its own, and its numpy expressions (ftc_i is numpy expressions itself:
test_laws_baselines.py checks it against ftc instead)."""


# --- random runs ---------------------------------------------------------------------------------


class WavyArm:
    """An n-joint stand-in for a URDF arm: only ``n`` and ``inverse_dynamics``, what the laws call."""

    def __init__(self, size: int, n: int) -> None:
        self.size, self.n = size, n

    def inverse_dynamics(self, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> FloatArray:
        q, v, a = (np.asarray(x, dtype=np.float64) for x in (q, qdot, qddot))
        assert q.shape == v.shape == a.shape == (self.size, self.n)
        out: FloatArray = (1.5 + np.cos(q)) * a + 0.3 * v * np.abs(v) + 2.0 * np.sin(q)
        return out


def joints(rng: np.random.Generator, lo: float, hi: float, n: int) -> tuple[float, ...]:
    return tuple(float(x) for x in rng.uniform(lo, hi, n))


def random_config(rng: np.random.Generator, n: int, limited: bool) -> ControllerConfig:
    """The paper's controller with every gain the laws read drawn at random (wide: bounds and clips get hit)."""
    c = PAPER
    lo = float(rng.uniform(0.05, 0.4))
    limit = tuple(0.0 if rng.uniform() < 0.3 else float(rng.uniform(0.5, 15.0)) for _ in range(n))
    return replace(
        c,
        gains=replace(c.gains, lam=joints(rng, 1.0, 10.0, n), ks=joints(rng, 1.0, 20.0, n)),
        adaptation=replace(c.adaptation, gamma=joints(rng, 1.0, 800.0, n), bounds=(lo, float(rng.uniform(0.8, 1.0))),
                           initial=joints(rng, lo, 1.0, n)),
        pid=replace(c.pid, kp=joints(rng, 5.0, 100.0, n), ki=joints(rng, 0.0, 4000.0, n),
                    kd=joints(rng, 1.0, 20.0, n)),
        mrac=replace(c.mrac, lam=joints(rng, 1.0, 10.0, n), gamma=joints(rng, 10.0, 900.0, n),
                     theta_max=float(rng.uniform(1.5, 20.0)), model_frequency=float(rng.uniform(0.5, 5.0))),
        ftsmc=replace(c.ftsmc, lam=joints(rng, 5.0, 50.0, n), k1=joints(rng, 0.0, 30.0, n),
                      k2=joints(rng, 0.0, 30.0, n), power=float(rng.uniform(0.1, 0.9)),
                      boundary=float(rng.uniform(1e-3, 0.05))),
        rls=replace(c.rls, bandwidth=float(rng.uniform(50.0, 2000.0)),
                    weight=0.0 if rng.uniform() < 0.1 else float(10.0 ** rng.uniform(-1.0, 1.0)),
                    forgetting_time=float(rng.uniform(0.05, 5.0)),
                    bias_variance=0.0 if rng.uniform() < 0.3 else float(rng.uniform(0.1, 5.0)),
                    reset_ratio=float(rng.uniform(0.01, 0.3)), reset_floor=float(rng.uniform(0.0, 0.2)),
                    reset_steps=int(rng.integers(1, 6)), integral_gain=joints(rng, 100.0, 10000.0, n)),
        torque_limit=limit if limited else (0.0,) * n,
    )


def arm_for(rng: np.random.Generator, size: int, n: int) -> Arm:
    if n == 2:
        return analytic_arm([ArmParams(m1=float(rng.uniform(0.5, 2.0)), m2=float(rng.uniform(0.5, 2.0)),
                                       l1=float(rng.uniform(0.3, 0.6)), l2=float(rng.uniform(0.3, 0.6)))
                             for _ in range(size)])
    return cast(Arm, WavyArm(size, n))


def frozen(a: FloatArray) -> FloatArray:
    """A read-only copy: a kernel must take one."""
    out = a.copy()
    out.flags.writeable = False
    return out


def spoil(rng: np.random.Generator, a: FloatArray, lanes: int) -> None:
    """NaN, +inf or -inf at a random joint of ``lanes`` random lanes."""
    for i in rng.choice(a.shape[0], size=min(lanes, a.shape[0]), replace=False):
        a[i, rng.integers(a.shape[1])] = rng.choice([np.nan, np.inf, -np.inf])


def same_bits(got: Any, want: Any) -> bool:
    """Equal shape, dtype and bits, NaN at the same places; both None also counts.

    A NaN's sign and payload are not compared: LLVM may swap the operands of a commutative
    operation, and of two NaN operands x86 keeps the first. Nothing reads them (a comparison
    ignores a NaN's sign; a copysign only takes a finite command's sign), so no other float
    depends on them.
    """
    if got is None or want is None:
        return got is None and want is None
    got, want = np.asarray(got), np.asarray(want)
    if got.shape != want.shape or got.dtype != want.dtype:
        return False
    if got.dtype == np.float64:
        nan = np.isnan(want)
        return bool(np.array_equal(np.isnan(got), nan) and np.array_equal(got[~nan].view(np.int64),
                                                                        want[~nan].view(np.int64)))
    return bool(np.array_equal(got, want))


def assert_same(law: BatchLaw, twin: BatchLaw, name: str, got: FloatArray, want: FloatArray, k: int) -> None:
    assert same_bits(got, want), f"{name} step {k}: u {got} != {want}"
    assert same_bits(law.alpha_hat, twin.alpha_hat), f"{name} step {k}: alpha_hat"
    for attr in law.STATE:
        assert same_bits(getattr(law, attr), getattr(twin, attr)), f"{name} step {k}: {attr}"


def drive(name: str, twin_class: type[BatchCtc] | type[BatchPidFc] | type[BatchFtsmcFc], size: int, n: int,
          limited: bool, spoilt: bool, seed: int, steps: int,
          check: Callable[[BatchLaw, BatchLaw, str, FloatArray, FloatArray, int], None] = assert_same) -> None:
    """``steps`` samples of law ``name`` and its twin on the same random inputs; ``check`` after each."""
    rng = np.random.default_rng(seed)
    configs = [random_config(rng, n, limited) for _ in range(size)]
    arm = arm_for(rng, size, n)
    law = cast(BatchLaw, LAWS[name](configs, arm))
    twin = cast(BatchLaw, twin_class(configs, arm))
    t = 0.0
    for k in range(steps):
        dt = 0.0 if k == 0 or rng.uniform() < 0.05 else float(rng.choice([1e-3, 2e-3, 5e-4]))
        t += dt
        y = np.concatenate([rng.normal(0.0, 0.5, (size, n)), rng.normal(0.0, 2.0, (size, n))], axis=1)
        refs = [y[:, :n] + rng.normal(0.0, 0.1, (size, n)), y[:, n:] + rng.normal(0.0, 0.5, (size, n)),
                rng.normal(0.0, 5.0, (size, n))]
        compensation = np.where(rng.uniform(size=(size, n)) < 0.5, 1.0, rng.uniform(0.2, 1.0, (size, n)))
        if spoilt and rng.uniform() < 0.1:
            for a in (y, *refs, compensation):
                spoil(rng, a, max(1, size // 100))
            compensation[rng.integers(size), rng.integers(n)] = 0.0
        if rng.uniform() < 0.5:
            refs, compensation = [frozen(a) for a in refs], frozen(compensation)
        ref = Sample(t, dt, refs[0], refs[1], refs[2], compensation)
        q, v = y[:, :n], y[:, n:]  # the engine's views of its state
        with np.errstate(all="ignore"):  # an arm of numpy expressions warns of the NaN lanes
            got = law.command(q, v, ref)
            want = twin.command(q.copy(), v.copy(), ref)
        check(law, twin, name, got, want, k)
        if rng.uniform() < 0.05:
            lanes = rng.uniform(size=size) < 0.3
            law.reset(lanes)
            twin.reset(lanes)
            check(law, twin, name, got, want, k)


CASES = [(size, limited, spoilt) for size in (1, 3, 1000) for limited in (False, True) for spoilt in (False, True)]


@pytest.mark.parametrize("name", list(TWINS))
@pytest.mark.parametrize(("size", "limited", "spoilt"), CASES)
def test_every_law_is_its_numpy_expressions_bit_for_bit(name: str, size: int, limited: bool, spoilt: bool) -> None:
    steps = 40 if size == 1000 else 300
    seed = SEED + 7 * size + 2 * limited + spoilt + 1000 * list(TWINS).index(name)
    drive(name, TWINS[name], size, 2, limited, spoilt, seed, steps)


@pytest.mark.parametrize("name", list(TWINS))
def test_any_number_of_joints(name: str) -> None:
    drive(name, TWINS[name], 5, 3, True, True, SEED + 1, 200)


def test_ftsmc_is_numpys_power_law_to_rounding() -> None:
    """numpy's np.power (SVML on AVX-512, at any B) is 1 ulp off the C library's pow on 5 % of inputs.

    The kernel's ``**`` is pow, Python's float power (the scalar law's): the twin above, with
    libm_power, agrees bit for bit. Against np.power itself the commands differ by rounding
    only: at most 1e-12 of the step's largest command.
    """
    worst = [0.0]

    def close(law: BatchLaw, twin: BatchLaw, name: str, got: FloatArray, want: FloatArray, k: int) -> None:
        fine = np.isfinite(want)
        assert np.array_equal(np.isnan(got), np.isnan(want))
        assert np.array_equal(got[~fine & ~np.isnan(want)], want[~fine & ~np.isnan(want)])
        if fine.any():
            worst[0] = max(worst[0], float(np.max(np.abs(got[fine] - want[fine])) / np.max(np.abs(want[fine]))))

    for size in (1, 1000):
        drive("ftsmc_fc", NumpyPowerFtsmcFc, size, 2, False, True, SEED + 2, 40 if size == 1000 else 2000, close)
    assert 0.0 < worst[0] <= 1e-12


def test_a_wrong_shape_is_refused_not_read_past() -> None:
    law = BatchFtc([PAPER] * 3, analytic_arm([PAPER.arm] * 3))
    good = np.zeros((3, 2))
    with pytest.raises(ValueError, match="shape"):
        law.command(good, good, Sample(0.0, 0.0, np.zeros((1, 2)), good, good, good))


def test_a_returned_command_is_never_written_again() -> None:
    """The engine keeps u (the detector is handed it at the next sample): a law must not reuse its array."""
    for name, law_class in LAWS.items():
        law = cast(BatchLaw, law_class([PAPER] * 2, analytic_arm([PAPER.arm] * 2)))
        rng = np.random.default_rng(SEED)
        kept = []
        for k in range(5):
            y = rng.normal(0.0, 0.3, (2, 4))
            q_ref, qdot_ref, qddot_ref = (rng.normal(0.0, 0.3, (2, 2)) for _ in range(3))
            ref = Sample(k * 1e-3, 0.0 if k == 0 else 1e-3, q_ref, qdot_ref, qddot_ref, np.ones((2, 2)))
            u = law.command(y[:, :2], y[:, 2:], ref)
            kept.append((u, u.copy()))
        law.reset(np.array([True, False]))
        assert all(same_bits(u, copy) for u, copy in kept), name


def test_state_names_every_attribute_a_command_changes() -> None:
    """What a checkpoint keeps is all the law carries from one sample to the next (the dt cache aside)."""

    def same(a: Any, b: Any) -> bool:
        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            return same_bits(a, b)
        return bool(a == b) if not isinstance(a, tuple | list) else all(
            same(x, y) for x, y in zip(a, b, strict=True))

    rng = np.random.default_rng(SEED)
    for name, law_class in LAWS.items():
        configs = [random_config(rng, 2, True) for _ in range(3)]
        law = cast(BatchLaw, law_class(configs, analytic_arm([c.arm for c in configs])))
        changed: set[str] = set()
        for k in range(6):
            before = {a: (v.copy() if isinstance(v, np.ndarray) else v) for a, v in vars(law).items()}
            y = rng.normal(0.0, 0.3, (3, 4))
            q_ref, qdot_ref, qddot_ref = (rng.normal(0.0, 0.3, (3, 2)) for _ in range(3))
            law.command(y[:, :2], y[:, 2:], Sample(k * 1e-3, 0.0 if k == 0 else 1e-3, q_ref, qdot_ref, qddot_ref,
                                                   rng.uniform(0.5, 1.0, (3, 2))))
            changed |= {a for a, v in vars(law).items() if a not in before or not same(before[a], v)}
        assert changed - {"_per_dt"} == set(law.STATE), name


@pytest.mark.parametrize("name", sorted(LAWS))
def test_a_law_that_says_it_ignores_the_fault_gives_the_same_commands_whatever_it_is_told(name: str) -> None:
    """KNOWS_FAULT is what lets a one-run driver skip the timeline: it must be the truth about the law."""
    rng = np.random.default_rng(23)
    size, n = 6, 2
    config = random_config(rng, n, limited=False)
    arm = arm_for(rng, size, n)
    laws = [LAWS[name]([config] * size, arm) for _ in range(2)]
    told = [np.ones((size, n)), rng.uniform(0.2, 0.9, (size, n))]  # healthy, and a fault
    differs = False
    for k in range(40):
        q, v = rng.uniform(-1.0, 1.0, (size, n)), rng.uniform(-1.0, 1.0, (size, n))
        q_ref, qdot_ref, qddot_ref = (rng.uniform(-1.0, 1.0, (size, n)) for _ in range(3))
        dt = 0.0 if k == 0 else 0.001
        u = [law.command(q, v, Sample(0.001 * k, dt, q_ref, qdot_ref, qddot_ref, c))
             for law, c in zip(laws, told, strict=True)]
        differs = differs or not np.array_equal(u[0], u[1])
    assert differs == LAWS[name].KNOWS_FAULT
