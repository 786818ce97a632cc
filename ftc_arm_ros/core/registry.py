"""Which laws are installed: the entry points of group ``ftc_arm_ros.laws``, loaded and checked once.

One registry per process (:func:`registry`). Every entry point is loaded and checked
(:func:`~ftc_arm_ros.core.lawplugin.check_plugin`); one that fails is kept as :class:`Broken`
with its reason, so a broken package cannot take the working laws down with it, and choosing
it is refused with that reason (:meth:`Registry.get`). The package's own laws are entry points
of its own distribution; only when its metadata lacks them (a source tree that was never
installed, an egg-info from before they existed) are they taken from
:mod:`~ftc_arm_ros.core.builtin_laws` directly, with a note saying so.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from typing import TYPE_CHECKING

import numpy as np

from .lawplugin import EffectiveGains, LawPlugin, PluginError, check_plugin
from .params import CONTROLLER_COMMON_PARAMS, CONTROLLER_NAMES, ParamSpec

ENTRY_POINT_GROUP = "ftc_arm_ros.laws"
OWN_DISTRIBUTION = "ftc_arm_ros"
if TYPE_CHECKING:
    from .law_config import ControllerConfig

_COMMON = frozenset(s.name for s in CONTROLLER_COMMON_PARAMS)


@dataclass(frozen=True)
class Installed:
    """A law that loaded and passed the checks."""

    plugin: LawPlugin
    source: str
    """Where it came from: ``<distribution> <version> (<module>:<attribute>)``."""
    builtin: bool


@dataclass(frozen=True)
class Broken:
    """An entry point that could not be used, and why (one line)."""

    name: str
    source: str
    reason: str


@dataclass(frozen=True)
class Registry:
    """The installed laws in listing order (the package's own first, then the others by name)."""

    laws: Mapping[str, Installed]
    broken: Mapping[str, Broken] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def names(self) -> tuple[str, ...]:
        """The usable laws' names."""
        return tuple(self.laws)

    def get(self, name: str) -> LawPlugin:
        """The law ``name``, or :class:`PluginError` saying why not (not installed, or broken and how)."""
        found = self.laws.get(name)
        if found is not None:
            return found.plugin
        broken = self.broken.get(name)
        if broken is not None:
            raise PluginError(f"controller: law {name!r} ({broken.source}) cannot be used: {broken.reason}")
        raise PluginError(f"controller: unknown law {name!r}; installed: {', '.join(self.laws)} (a law of "
                          f"another package is found once that package is installed: ftc_arm laws lists them)")

    def estimates(self, name: str) -> bool:
        """Whether law ``name``'s alpha_hat is an estimate (an unknown law's is not)."""
        found = self.laws.get(name)
        return found is not None and found.plugin.estimates

    def params(self) -> tuple[ParamSpec, ...]:
        """Every installed law's own parameters, each once, in listing order."""
        out: dict[str, ParamSpec] = {}
        for entry in self.laws.values():
            for spec in entry.plugin.params:
                out.setdefault(spec.name, spec)
        return tuple(out.values())


def _source(ep: metadata.EntryPoint) -> str:
    dist = ep.dist
    where = f"{dist.metadata['Name']} {dist.version}" if dist is not None else "an unknown distribution"
    return f"{where} ({ep.value})"


def _is_own(ep: metadata.EntryPoint) -> bool:
    dist = ep.dist
    return dist is not None and dist.metadata["Name"].replace("-", "_").lower() == OWN_DISTRIBUTION


def _conflict(plugin: LawPlugin, taken: Mapping[str, tuple[ParamSpec, str]]) -> str | None:
    """Why ``plugin``'s parameters clash with those already declared by other laws (None: they do not)."""
    for spec in plugin.params:
        other = taken.get(spec.name)
        if other is not None and other[0] != spec:
            return (f"parameter {spec.name!r} is declared differently by law {other[1]!r} (a shared name must "
                    "have the same type, default, bounds and description); rename it")
    return None


def load(entry_points: list[metadata.EntryPoint] | None = None) -> Registry:
    """Load and check every entry point of the group (``entry_points``: these instead, for tests)."""
    eps = list(metadata.entry_points(group=ENTRY_POINT_GROUP)) if entry_points is None else entry_points
    own = sorted((ep for ep in eps if _is_own(ep)), key=lambda ep: CONTROLLER_NAMES.index(ep.name)
                 if ep.name in CONTROLLER_NAMES else len(CONTROLLER_NAMES))
    others = sorted((ep for ep in eps if not _is_own(ep)), key=lambda ep: ep.name)
    laws: dict[str, Installed] = {}
    broken: dict[str, Broken] = {}
    taken: dict[str, tuple[ParamSpec, str]] = {}
    notes: list[str] = []

    def add(plugin: LawPlugin, source: str, builtin: bool) -> None:
        clash = _conflict(plugin, taken)
        if clash is not None:
            broken[plugin.name] = Broken(plugin.name, source, clash)
            return
        laws[plugin.name] = Installed(plugin, source, builtin)
        for spec in plugin.params:
            taken.setdefault(spec.name, (spec, plugin.name))

    for ep in own:
        add(check_plugin(ep.load(), ep.name, _COMMON), _source(ep), True)  # ours: a failure is a bug, raised
    missing = [n for n in CONTROLLER_NAMES if n not in laws]
    if missing:
        from . import builtin_laws

        for plugin in builtin_laws.BUILTINS:
            if plugin.name in missing:
                add(plugin, f"{OWN_DISTRIBUTION} source ({builtin_laws.__name__}:{plugin.name.upper()})", True)
        notes.append(f"{', '.join(missing)}: not among {OWN_DISTRIBUTION}'s installed entry points (a source tree "
                     "never installed, or installed before they existed: pip install -e . or colcon build); "
                     "taken from its source")
    for ep in others:
        source = _source(ep)
        if ep.name in laws or ep.name in broken:
            broken.setdefault(f"{ep.name} ({source})", Broken(ep.name, source, f"the name {ep.name!r} is taken by "
                              f"{(laws[ep.name].source if ep.name in laws else broken[ep.name].source)}"))
            continue
        try:
            obj = ep.load()
        except BaseException as exc:  # an import that fails in any way (even SystemExit) breaks that law only
            if isinstance(exc, KeyboardInterrupt):
                raise
            broken[ep.name] = Broken(ep.name, source, f"importing {ep.value} failed: {type(exc).__name__}: {exc}")
            continue
        try:
            plugin = check_plugin(obj, ep.name, _COMMON)
            required = [spec.name for spec in plugin.params if spec.required]
            if required:
                raise PluginError(f"parameter {required[0]!r} is required (required=True); a law's own parameters "
                                  "must have defaults, since configs that do not use the law leave them out")
            add(plugin, source, False)
        except PluginError as exc:
            broken[ep.name] = Broken(ep.name, source, str(exc).removeprefix(f"law {ep.name!r}: "))
    return Registry(laws, broken, tuple(notes))


def builtins() -> Registry:
    """The package's own laws alone, whatever else is installed (what its documentation lists)."""
    from .builtin_laws import BUILTINS

    return Registry({p.name: Installed(p, f"{OWN_DISTRIBUTION} ({p.name})", True) for p in BUILTINS})


_REGISTRY: Registry | None = None


def registry() -> Registry:
    """The registry of this process, loaded on first use."""
    global _REGISTRY
    if _REGISTRY is None:
        _REGISTRY = load()
    return _REGISTRY


def reload() -> Registry:
    """Scan the entry points again (after installing a law in this process; tests)."""
    global _REGISTRY
    _REGISTRY = None
    return registry()


def law_names() -> tuple[str, ...]:
    """The installed laws' names, in listing order."""
    return registry().names()


def get_law(name: str) -> LawPlugin:
    """The installed law ``name`` (:class:`PluginError` if it is not, or is broken)."""
    return registry().get(name)


def effective_gains(name: str, config: ControllerConfig, q0: Sequence[float]) -> EffectiveGains:
    """Law ``name``'s declared :class:`EffectiveGains` with ``config``, its model's M_ii taken at ``q0``.

    :class:`PluginError` if the law's ``gains`` fails or gives something other than n finite values per
    figure (n: the model's joints).
    """
    from .urdf import lane_arm

    plugin = get_law(name)
    model = lane_arm([config.arm], [config.robot])
    m = model.mass_matrix(np.array([list(q0)], dtype=np.float64))[0]
    inertia = tuple(float(m[i, i]) for i in range(model.n))
    try:
        gains = plugin.gains(config, inertia)
    except Exception as exc:
        raise PluginError(f"law {name!r}: its gains raised {type(exc).__name__}: {exc}") from exc
    if not isinstance(gains, EffectiveGains):
        raise PluginError(f"law {name!r}: its gains gave a {type(gains).__name__}, not an EffectiveGains")
    for figure in ("stiffness", "damping", "integral"):
        values = getattr(gains, figure)
        if len(values) != model.n or not all(isinstance(v, float | int) and math.isfinite(v) for v in values):
            raise PluginError(f"law {name!r}: its {figure} {values!r} is not {model.n} finite numbers (one per joint)")
    return EffectiveGains(tuple(float(v) for v in gains.stiffness), tuple(float(v) for v in gains.damping),
                          tuple(float(v) for v in gains.integral), str(gains.note))
