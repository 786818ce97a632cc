"""Any fixed-base arm of revolute and prismatic joints from its URDF, through pinocchio.

Why. The paper's arm has closed-form dynamics (:mod:`~ftc_arm_ros.core.arm`); every other arm
gets them from its URDF, and pinocchio's recursive algorithms (crba, nonLinearEffects, aba, rnea
and the regressor) compute them: nothing here writes a dynamics algorithm by hand.
:class:`UrdfArm` offers them as an :class:`~ftc_arm_ros.core.arms.Arm` over B lanes, one robot
(its model, possibly :func:`scaled`) and one ``pinocchio.Data`` per lane.

pinocchio is imported only when a URDF is loaded, so the core imports and runs without it.

Refused, with a one-line :class:`RobotDescriptionError` naming the file (``robot_description``
for URDF text) and the joint or element: an unreadable file, XML that does not parse, a
``floating``, ``planar`` or ``continuous`` joint (pinocchio gives them nq != nv), a joint type
other than revolute, prismatic or fixed, a movable joint without ``<limit>``, and a robot with
no actuated joint. Meshes are not needed for dynamics: one that cannot be found is a warning in
:attr:`Robot.warnings`, never an error.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arm import ArmParams
from .arms import AnalyticArm, Arm, lanes
from .errors import ConfigError, RobotDescriptionError
from .types import FloatArray

TEXT_SOURCE = "robot_description"
"""What :attr:`Robot.source` and the errors call URDF given as text (the ROS parameter's name)."""
ACTUATED = ("revolute", "prismatic")
_INSTEAD = {
    "continuous": "pinocchio gives it nq=2 != nv=1 (cos, sin); make it revolute with "
                  '<limit lower="-3.1416" upper="3.1416" effort=".." velocity=".."/>',
    "floating": "a free-floating 6-DoF joint (nq=7 != nv=6); this package takes fixed-base arms: "
                "make it fixed, or drop it and its world link",
    "planar": "a 3-DoF planar joint (nq=4 != nv=3); make it fixed, or two prismatic and one revolute joint",
}
_BIG = 1e308
"""A limit at or beyond this magnitude is none (some pinocchio builds store DBL_MAX, not inf)."""


def _pinocchio() -> Any:
    """The pinocchio module, or an ImportError that says how to install it."""
    try:
        import pinocchio  # type: ignore[import-untyped, import-not-found, unused-ignore]
    except ImportError as err:
        raise ModuleNotFoundError(
            f"URDF arms need pinocchio ({err}): pip install pin==4.1.0, or on ROS apt install ros-jazzy-pinocchio",
            name="pinocchio") from err
    return pinocchio


@dataclass(frozen=True)
class Robot:
    """A URDF's actuated joints, their limits, and the pinocchio model of its dynamics.

    ``mass_scale`` is the factor each joint's body mass and inertia carry relative to the URDF
    (all 1.0 as loaded; see :func:`scaled`): the model itself is left out of eq, hash and repr.
    """

    name: str
    source: str
    joint_names: tuple[str, ...]
    position_limits: tuple[tuple[float, float], ...]
    velocity_limits: tuple[float, ...]
    effort_limits: tuple[float, ...]
    mass_scale: tuple[float, ...]
    warnings: tuple[str, ...] = ()
    model: Any = field(default=None, compare=False, hash=False, repr=False)

    @property
    def n(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)


def _read(source: str | Path) -> tuple[str, str, Path | None]:
    """(label, URDF text, file or None): the file's text, or ``source`` itself if it is XML."""
    if isinstance(source, str) and source.lstrip().startswith("<"):
        return TEXT_SOURCE, source, None
    path = Path(source)
    label = str(path)
    try:
        return label, path.read_text(encoding="utf-8"), path
    except FileNotFoundError:
        raise RobotDescriptionError(label, "no such file (give a .urdf path or the URDF XML text)") from None
    except UnicodeDecodeError as err:
        raise RobotDescriptionError(label, f"not UTF-8 text ({err.reason} at byte {err.start})") from None
    except OSError as err:
        raise RobotDescriptionError(label, f"cannot be read: {err.strerror or err}") from None


def _parse(label: str, text: str) -> ET.Element:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        line, column = err.position
        what = str(err).split(":")[0]
        raise RobotDescriptionError(label, f"line {line}, column {column + 1}: not well-formed XML ({what})") from None
    if root.tag != "robot":
        raise RobotDescriptionError(label, f"the root element is <{root.tag}>, not <robot>: not a URDF")
    return root


def _check_joints(label: str, root: ET.Element) -> None:
    """Refuse the joints pinocchio would take but this package cannot drive, by name."""
    actuated = 0
    links = {link.get("name") for link in root.findall("link")}
    for joint in root.findall("joint"):
        name = joint.get("name", "?")
        kind = joint.get("type")
        for end in ("parent", "child"):
            element = joint.find(end)
            target = None if element is None else element.get("link")
            if target not in links:
                what = f"<{end}> names link {target!r}, which no <link> declares" if element is not None \
                    else f"has no <{end} link=..>"
                raise RobotDescriptionError(label, f"joint {name!r} {what}")
        if kind in _INSTEAD:
            raise RobotDescriptionError(label, f"joint {name!r} is {kind}: {_INSTEAD[kind]}")
        if kind in ACTUATED:
            if joint.find("limit") is None:
                raise RobotDescriptionError(
                    label, f'joint {name!r} ({kind}) has no <limit>: URDF needs <limit lower=".." upper=".." '
                           'effort=".." velocity=".."/> on it')
            actuated += 1
        elif kind != "fixed":
            raise RobotDescriptionError(
                label, f"joint {name!r} has type {kind!r}: only revolute, prismatic (actuated) and fixed are supported")
    if actuated == 0:
        raise RobotDescriptionError(label, "no actuated joint (only fixed joints, or none): nothing to control; "
                                           "make at least one joint revolute or prismatic")


def _mesh_warnings(root: ET.Element, base: Path | None) -> tuple[str, ...]:
    """One warning per visual/collision mesh file that is not there (package:// ones included)."""
    found: list[str] = []
    for tag in ("visual", "collision"):
        for mesh in root.iterfind(f".//{tag}/geometry/mesh"):
            filename = mesh.get("filename", "")
            if "://" in filename and not filename.startswith("file://"):
                missing = True  # package:// (or http://): no resolver in the core
            else:
                path = Path(filename.removeprefix("file://"))
                if not path.is_absolute() and base is not None:
                    path = base.parent / path
                missing = not path.is_file()
            note = f"mesh {filename} not found: dynamics do not need meshes; going on"
            if missing and note not in found:
                found.append(note)
    return tuple(found)


def _limit(x: float) -> float:
    return math.copysign(math.inf, x) if abs(x) >= _BIG else float(x)


def load_robot(source: str | Path) -> Robot:
    """Read a URDF (a path to a .urdf file, or its XML text) into a fixed-base :class:`Robot`."""
    label, text, path = _read(source)
    root = _parse(label, text)
    _check_joints(label, root)
    warnings = _mesh_warnings(root, path)
    pin = _pinocchio()
    try:
        model = pin.buildModelFromUrdf(str(path)) if path is not None else pin.buildModelFromXML(text)
    except (ValueError, RuntimeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise RobotDescriptionError(label, f"pinocchio cannot build a model: {first}") from None
    for i in range(1, model.njoints):
        joint = model.joints[i]
        if joint.nq != joint.nv or joint.nv != 1:
            raise RobotDescriptionError(
                label, f"joint {model.names[i]!r} is a pinocchio {joint.shortname()} with nq={joint.nq}, "
                       f"nv={joint.nv}: only 1-DoF revolute and prismatic joints are supported")
    if model.nv == 0:
        raise RobotDescriptionError(label, "no actuated joint after pinocchio merged the fixed ones")
    names = tuple(str(model.names[i]) for i in range(1, model.njoints))
    return Robot(
        name=str(root.get("name") or model.name),
        source=label,
        joint_names=names,
        position_limits=tuple((_limit(lo), _limit(hi))
                              for lo, hi in zip(model.lowerPositionLimit, model.upperPositionLimit, strict=True)),
        velocity_limits=tuple(_limit(v) for v in model.velocityLimit),
        effort_limits=tuple(_limit(e) for e in model.effortLimit),
        mass_scale=(1.0,) * len(names),
        warnings=warnings,
        model=model,
    )


def scaled(robot: Robot, mass_scale: Sequence[float]) -> Robot:
    """A copy of ``robot`` whose body of joint i has mass and rotational inertia times ``mass_scale[i]``.

    The model error of a controller that believes the wrong masses, for any arm: the centres of
    mass stay where they are, so M, C qdot and G scale with the masses.
    """
    n = robot.n
    if isinstance(mass_scale, str | bytes) or len(mass_scale) != n:
        got = repr(mass_scale) if isinstance(mass_scale, str | bytes) else f"{len(mass_scale)}"
        raise ConfigError(f"model_mass_scale: {robot.name} has n = {n} joints ({', '.join(robot.joint_names)}), "
                          f"so it needs {n} factors, got {got}")
    factors: list[float] = []
    for i, k in enumerate(mass_scale):
        if isinstance(k, bool) or not isinstance(k, int | float) or not math.isfinite(k) or k <= 0:
            raise ConfigError(f"model_mass_scale[{i}] (joint {robot.joint_names[i]} of {robot.name}, n = {n}) "
                              f"= {k!r}: must be a finite number > 0")
        factors.append(float(k))
    pin = _pinocchio()
    model = robot.model.copy()
    for i, k in enumerate(factors, start=1):
        body = model.inertias[i]
        model.inertias[i] = pin.Inertia(k * body.mass, body.lever, k * body.inertia)
    total = tuple(a * b for a, b in zip(robot.mass_scale, factors, strict=True))
    return replace(robot, mass_scale=total, model=model)


@dataclass(frozen=True)
class UrdfArm:
    """An :class:`~ftc_arm_ros.core.arms.Arm` of B lanes, lane i computed by pinocchio on ``robots[i]``.

    The robots must have the same joints (a robot and its :func:`scaled` copies, typically); each
    lane has its own ``pinocchio.Data``, so lanes never share scratch state.
    """

    robots: Sequence[Robot]
    _lanes: tuple[tuple[Any, Any], ...] = field(init=False, repr=False, compare=False)
    _pin: Any = field(init=False, repr=False, compare=False)
    _lower: tuple[NDArray[np.intp], NDArray[np.intp]] | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        robots = tuple(self.robots)
        if not robots:
            raise ConfigError("robots: a UrdfArm needs at least one lane (one Robot), got none")
        first = robots[0]
        for i, r in enumerate(robots):
            if not isinstance(r, Robot):
                raise TypeError(f"robots[{i}] must be a Robot (from load_robot), got {type(r).__name__}")
            if r.joint_names != first.joint_names:
                raise ConfigError(f"robots[{i}] ({r.name}, {r.source}) has joints {list(r.joint_names)}, "
                                  f"robots[0] ({first.name}) has {list(first.joint_names)}: "
                                  "every lane needs the same joints in the same order")
        object.__setattr__(self, "robots", robots)
        object.__setattr__(self, "_pin", _pinocchio())
        object.__setattr__(self, "_lanes", tuple((r.model, r.model.createData()) for r in robots))
        object.__setattr__(self, "_lower", None if self._crba_fills_lower() else np.tril_indices(first.n, -1))

    def _crba_fills_lower(self) -> bool:
        """Whether this pinocchio's crba binding returns M whole (4.1's does), so no copy is needed.

        Probed once at a generic q; an arm whose M has no coupling there gets the copy anyway.
        """
        model, data = self._lanes[0]
        m = np.array(self._pin.crba(model, data, np.linspace(0.3, 1.1, model.nq)))
        upper = np.triu(m, 1)
        return bool(upper.any()) and np.array_equal(m, m.T)

    @property
    def n(self) -> int:
        """Number of actuated joints."""
        return self.robots[0].n

    @property
    def size(self) -> int:
        """One lane per robot."""
        return len(self.robots)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The URDF's actuated joints in pinocchio's (depth-first) order."""
        return self.robots[0].joint_names

    def _symmetrise(self, m: FloatArray) -> None:
        """Copy the upper triangle onto the lower: pinocchio's crba algorithm fills only the upper one.

        pinocchio 4.1's Python binding copies it already (probed once, then skipped: 3 us a call).
        """
        if self._lower is not None:
            rows, cols = self._lower
            m[:, rows, cols] = m[:, cols, rows]

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """M(q) by crba, (B, n, n)."""
        q = lanes(q, "q", self.size, self.n)
        out = np.empty((self.size, self.n, self.n))
        crba = self._pin.crba
        for i, (model, data) in enumerate(self._lanes):
            out[i] = crba(model, data, q[i])
        self._symmetrise(out)
        return out

    def bias(self, q: ArrayLike, qdot: ArrayLike) -> FloatArray:
        """C(q, qdot) qdot + G(q) by nonLinearEffects, (B, n)."""
        q = lanes(q, "q", self.size, self.n)
        v = lanes(qdot, "qdot", self.size, self.n)
        out = np.empty((self.size, self.n))
        nle = self._pin.nonLinearEffects
        for i, (model, data) in enumerate(self._lanes):
            out[i] = nle(model, data, q[i], v[i])
        return out

    def gravity(self, q: ArrayLike) -> FloatArray:
        """G(q) by computeGeneralizedGravity, (B, n)."""
        q = lanes(q, "q", self.size, self.n)
        out = np.empty((self.size, self.n))
        grav = self._pin.computeGeneralizedGravity
        for i, (model, data) in enumerate(self._lanes):
            out[i] = grav(model, data, q[i])
        return out

    def inverse_dynamics(self, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> FloatArray:
        """M qddot + C qdot + G by rnea, (B, n): one O(n) pass, no mass matrix formed."""
        q = lanes(q, "q", self.size, self.n)
        v = lanes(qdot, "qdot", self.size, self.n)
        a = lanes(qddot, "qddot", self.size, self.n)
        out = np.empty((self.size, self.n))
        rnea = self._pin.rnea
        for i, (model, data) in enumerate(self._lanes):
            out[i] = rnea(model, data, q[i], v[i], a[i])
        return out

    def terms(self, q: ArrayLike, qdot: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """M(q) by crba and C qdot + G by nonLinearEffects, lane by lane in one loop."""
        q = lanes(q, "q", self.size, self.n)
        v = lanes(qdot, "qdot", self.size, self.n)
        m = np.empty((self.size, self.n, self.n))
        b = np.empty((self.size, self.n))
        crba, nle = self._pin.crba, self._pin.nonLinearEffects
        for i, (model, data) in enumerate(self._lanes):
            m[i] = crba(model, data, q[i])
            b[i] = nle(model, data, q[i], v[i])
        self._symmetrise(m)
        return m, b

    def acceleration(self, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Forward dynamics by aba (articulated-body algorithm), (B, n)."""
        q = lanes(q, "q", self.size, self.n)
        v = lanes(qdot, "qdot", self.size, self.n)
        u = lanes(tau, "tau", self.size, self.n)
        out = np.empty((self.size, self.n))
        aba = self._pin.aba
        for i, (model, data) in enumerate(self._lanes):
            out[i] = aba(model, data, q[i], v[i], u[i])
        return out


def _state(x: ArrayLike, name: str, n: int) -> FloatArray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) (one value per joint), got {arr.shape}")
    return arr


def joint_torque_regressor(robot: Robot, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> FloatArray:
    """Y(q, qdot, qddot), (n, 10 nbodies), with tau = Y @ :func:`dynamic_parameters` (robot).

    Linear in the bodies' inertial parameters: what a detector estimates to tell a fault from a
    wrong model. Column block j-1 belongs to the body of joint j, in pinocchio's parameter order
    (m, m c, I at the joint frame's origin: xx, xy, yy, xz, yz, zz).
    """
    n = robot.n
    pin = _pinocchio()
    data = robot.model.createData()
    y = pin.computeJointTorqueRegressor(robot.model, data, _state(q, "q", n), _state(qdot, "qdot", n),
                                        _state(qddot, "qddot", n))
    return np.array(y, dtype=np.float64)


def dynamic_parameters(robot: Robot) -> FloatArray:
    """The bodies' inertial parameters stacked, (10 nbodies,), in :func:`joint_torque_regressor`'s order."""
    model = robot.model
    return np.concatenate([np.asarray(model.inertias[i].toDynamicParameters(), dtype=np.float64)
                           for i in range(1, model.njoints)])


BASIS_SEED = 20261225
"""Seed of the states :class:`BaseRegressor` samples to find the base parameters (any generic states do)."""
RANK_TOLERANCE = 1e-10
"""Singular values below this fraction of the largest are no base parameter (round-off, not physics)."""


@dataclass(frozen=True)
class BaseRegressor:
    """A URDF arm's torque balance tau = Y_b(q, qdot, qddot) theta_b in its base parameters, for B lanes.

    Why. pinocchio's joint torque regressor is linear in each body's ten inertial parameters,
    but only some combinations of them move the joints (a 7-DoF Panda: 43 of 70): a fit of all
    ten per body is not determined. The base parameters here are the coordinates of the
    regressor's row space, found once by an SVD of the regressor at ``4 n + 20`` seeded random
    states: Y theta = (Y V) (V' theta) for every state, V the right singular vectors kept. Lane
    i's nominal ``theta_nom[i]`` is V' times robots[i]'s own parameters (a scaled copy is model
    error). test/test_urdf.py checks Y_b theta_b against pinocchio's RNEA at other states.
    """

    robots: Sequence[Robot]
    arm: UrdfArm = field(init=False, repr=False, compare=False)
    """The lanes' arm: the check that every lane has the same joints."""
    basis: FloatArray = field(init=False, repr=False, compare=False)
    theta_nom: FloatArray = field(init=False, repr=False, compare=False)
    _data: tuple[Any, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        robots = tuple(self.robots)
        arm = UrdfArm(robots)  # the same joints in every lane, or its refusal
        pin = _pinocchio()
        first = robots[0]
        model, data = first.model, first.model.createData()
        rng = np.random.default_rng(BASIS_SEED)
        n = first.n
        stacked = np.vstack([
            np.asarray(pin.computeJointTorqueRegressor(model, data, rng.uniform(-2.0, 2.0, n),
                                                       rng.uniform(-2.0, 2.0, n), rng.uniform(-5.0, 5.0, n)))
            for _ in range(4 * n + 20)])
        _, sing, vt = np.linalg.svd(stacked, full_matrices=False)
        basis = np.ascontiguousarray(vt[sing > sing[0] * RANK_TOLERANCE].T)
        object.__setattr__(self, "robots", robots)
        object.__setattr__(self, "arm", arm)
        object.__setattr__(self, "basis", basis)
        object.__setattr__(self, "theta_nom", np.array([basis.T @ dynamic_parameters(r) for r in robots]))
        object.__setattr__(self, "_data", tuple(r.model.createData() for r in arm.robots))

    @property
    def n(self) -> int:
        """Joints."""
        return self.arm.n

    @property
    def size(self) -> int:
        """Lanes B."""
        return self.arm.size

    @property
    def parameters(self) -> int:
        """Base parameters r (the columns of Y_b)."""
        return int(self.basis.shape[1])

    def __call__(self, q: FloatArray, qdot: FloatArray, qddot: FloatArray) -> FloatArray:
        """Y_b of every lane, (B, n, r)."""
        pin = _pinocchio()
        regress = pin.computeJointTorqueRegressor
        full = np.empty((self.size, self.n, self.basis.shape[0]))
        for i, (robot, data) in enumerate(zip(self.robots, self._data, strict=True)):
            full[i] = regress(robot.model, data, q[i], qdot[i], qddot[i])
        return np.asarray(full @ self.basis, dtype=np.float64)


def lane_arm(arms: Sequence[ArmParams], robots: Sequence[Robot | None]) -> Arm:
    """One batched :class:`~ftc_arm_ros.core.arms.Arm` of the lanes' arms: each lane's robot, else its ArmParams.

    The plant's and the laws' arms are built by this one rule; a group mixing the two kinds cannot
    be one arm (the batch engine groups runs by the kinds of their arms).
    """
    if all(r is None for r in robots):
        return AnalyticArm(arms)
    if any(r is None for r in robots):
        raise ConfigError("one batch mixes analytic and URDF arms; group runs by arm")
    return UrdfArm([r for r in robots if r is not None])
