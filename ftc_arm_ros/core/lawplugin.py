"""The law interface: what a control law gives the package, whether it ships here or in another distribution.

A law is a :class:`LawPlugin` registered under the entry-point group ``ftc_arm_ros.laws``
(:mod:`~ftc_arm_ros.core.registry`); the package's own eight are registered the same way
(:mod:`~ftc_arm_ros.core.builtin_laws`). A plugin gives

- its parameters as :class:`~ftc_arm_ros.core.params.ParamSpec` s: the schema ftc_controller
  declares its ROS parameters from and the config loader checks files against, so a plugin's
  value is refused in the same words as a built-in's;
- ``build``: its batched implementation for B runs of an arm (the
  :class:`~ftc_arm_ros.core.laws.BatchLaw` protocol: a ``command`` over (B, n) states, the
  references and what it is told of the fault; its state as named arrays for checkpoints);
- ``gains``: its effective linear feedback per joint, what ``ftc_arm compare`` prints and
  holds to one budget.

Why a record and not a base class: a plugin author writes data and two functions, and the
registry can check all of it before any run (:func:`check_plugin`).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import ConfigError, FtcArmError
from .params import ParamSpec, validate
from .types import FloatArray, Joints

if TYPE_CHECKING:
    from .arms import Arm
    from .law_config import ControllerConfig
    from .laws import BatchLaw, Sample

LAW_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")
"""A law's name: lower-case letters, digits and underscores, a letter first (it names run ids and files)."""


class PluginError(ConfigError):
    """A law cannot be used: not installed, failed to import, or its plugin record is not valid.

    The message is one line that names the law (and the entry point it came from).
    """


class LawError(FtcArmError, ValueError):
    """A law's step failed at run time: it raised, or returned something that is not a command.

    ``at``: the sim time of the sample, s.
    """

    def __init__(self, message: str, at: float) -> None:
        super().__init__(message)
        self.at = at


@dataclass(frozen=True)
class EffectiveGains:
    """A law's linear feedback per joint around the healthy arm at rest, for the equal-budget rule.

    ``stiffness``: torque per rad of position error, N m/rad; ``damping``: per rad/s of velocity
    error, N m s/rad; ``integral``: per rad s of integrated error, N m/(rad s). A law that
    works at acceleration level (computed torque) multiplies by the model's M_ii at q(0).
    ``note`` says what the linear figure leaves out (an adaptation, a terminal term).
    """

    stiffness: Joints
    damping: Joints
    integral: Joints
    note: str = ""


BuildLaw = Callable[[Sequence["ControllerConfig"], "Arm"], "BatchLaw"]
"""``build(configs, model)``: the law for len(configs) runs of the arm ``model`` (each run's own values)."""
DeclareGains = Callable[["ControllerConfig", Joints], EffectiveGains]
"""``gains(config, inertia)``: the law's :class:`EffectiveGains` with ``inertia`` = M_ii(q(0)) of its model."""


@dataclass(frozen=True)
class LawPlugin:
    """A control law as the package registers it."""

    name: str
    """The ``controller`` value that selects it; the entry point's name."""
    summary: str
    """One line for ``ftc_arm laws`` and the docs."""
    params: tuple[ParamSpec, ...]
    """Its own parameters (on ftc_controller, beside the common ones); several laws may share one spec."""
    build: BuildLaw
    gains: DeclareGains
    estimates: bool = False
    """Its alpha_hat is an estimate of the effectiveness (Table 2 and Fig. 4 judge it); else it publishes
    what it assumes (1, or the fault it is told)."""


def check_plugin(obj: object, entry: str, common: frozenset[str]) -> LawPlugin:
    """``obj`` as a valid :class:`LawPlugin` loaded from entry point ``entry``, else :class:`PluginError`.

    ``common``: ftc_controller's parameters that are not a law's, which no law may declare.
    """
    where = f"law {entry!r}"
    if not isinstance(obj, LawPlugin):
        raise PluginError(f"{where}: the entry point gives a {type(obj).__name__}, not an "
                          "ftc_arm_ros.core.lawplugin.LawPlugin (docs/your_law.md)")
    if not isinstance(obj.name, str) or not LAW_NAME.match(obj.name):
        raise PluginError(f"{where}: name {obj.name!r} is not a law name (lower-case letters, digits, '_', "
                          "a letter first)")
    if obj.name != entry:
        raise PluginError(f"{where}: the plugin calls itself {obj.name!r}; the entry point and the "
                          "plugin must use one name")
    if not isinstance(obj.summary, str) or not obj.summary.strip():
        raise PluginError(f"{where}: summary must be a non-empty string (got {obj.summary!r})")
    if not isinstance(obj.params, tuple) or not all(isinstance(p, ParamSpec) for p in obj.params):
        raise PluginError(f"{where}: params must be a tuple of ftc_arm_ros.core.params.ParamSpec "
                          f"(got {type(obj.params).__name__})")
    seen: set[str] = set()
    for spec in obj.params:
        if not isinstance(spec.name, str) or not LAW_NAME.match(spec.name):
            raise PluginError(f"{where}: parameter name {spec.name!r} is not a ROS parameter name "
                              "(lower-case letters, digits, '_', a letter first)")
        if spec.name in seen:
            raise PluginError(f"{where}: declares parameter {spec.name!r} twice")
        seen.add(spec.name)
        if spec.name in common or spec.name == "controller":
            raise PluginError(f"{where}: parameter {spec.name!r} is ftc_controller's own; choose another name")
        try:
            validate(spec, spec.default, where=f"{where}: default of ")
        except ConfigError as exc:
            raise PluginError(str(exc)) from None
    for attr in ("build", "gains"):
        if not callable(getattr(obj, attr)):
            raise PluginError(f"{where}: {attr} must be callable (got {type(getattr(obj, attr)).__name__})")
    if not isinstance(obj.estimates, bool):
        raise PluginError(f"{where}: estimates must be True or False (got {obj.estimates!r})")
    return obj


LAW_ATTRIBUTES = ("name", "STATE", "KNOWS_FAULT", "alpha_hat", "command", "reset")
"""What a built law must have (the :class:`~ftc_arm_ros.core.laws.BatchLaw` protocol)."""


def build_law(plugin: LawPlugin, configs: Sequence[ControllerConfig], model: Arm) -> BatchLaw:
    """``plugin.build(configs, model)``, checked: a failure or a thing that is no law is a :class:`PluginError`."""
    try:
        law = plugin.build(configs, model)
    except Exception as exc:
        raise PluginError(f"law {plugin.name!r}: building it failed: {type(exc).__name__}: {exc}") from exc
    missing = [a for a in LAW_ATTRIBUTES if not hasattr(law, a)]
    if missing:
        raise PluginError(f"law {plugin.name!r}: build gave a {type(law).__name__} without {', '.join(missing)} "
                          "(the BatchLaw protocol, docs/your_law.md)")
    shape = (len(configs), model.n)
    alpha = law.alpha_hat
    if not isinstance(alpha, np.ndarray) or alpha.shape != shape:
        raise PluginError(f"law {plugin.name!r}: its alpha_hat is not a {shape} array (runs, joints) after build")
    return law


def guarded_command(law: BatchLaw, q: FloatArray, v: FloatArray, ref: Sample) -> FloatArray:
    """``law.command``, with any failure of the law's own as one :class:`LawError` naming it.

    A command must be a float array of the state's shape (B, n); its values may be anything
    (a non-finite one stops that run as divergence does, in the caller).
    """
    try:
        u = law.command(q, v, ref)
    except Exception as exc:  # a plugin's bug, whatever it is: the run stops with it, not a traceback
        raise LawError(f"{law.name}: its command raised {type(exc).__name__}: {exc} at t = {ref.t:g} s",
                       ref.t) from exc
    if not isinstance(u, np.ndarray) or u.shape != q.shape or u.dtype.kind not in "fiu":
        got = f"an array of shape {u.shape} and dtype {u.dtype}" if isinstance(u, np.ndarray) else \
            f"a {type(u).__name__}"
        raise LawError(f"{law.name}: its command returned {got} at t = {ref.t:g} s; expected a float array of "
                       f"shape {q.shape} (runs, joints)", ref.t)
    return u if u.dtype == np.float64 else u.astype(np.float64)
