"""A campaign file: a base parameter file, controllers, a grid and seeded random samples.

Everything a campaign can get wrong is refused here, before any run (docs/campaigns.md): an
unknown node or parameter, a value its schema refuses, a malformed distribution or one whose
bounds the schema refuses, an unknown controller, too many runs, and a first run (of each
combination of categorical values) that the cross-parameter checks refuse.

Values are written as rcl types them: a campaign is turned into one ROS parameter file per run
(``ftc_arm sweep --emit-config``), so an integer where the schema wants a double is refused in
the words config files use ("write 2.0"), as the node would refuse it. Bounds of ``uniform``
are not values and may be integers.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import yaml

from ..core import rosyaml
from ..core.config import Scenario, _refuse_integers, default_config_path, scenario_from_mapping, section_node
from ..core.detector import check_sample_period
from ..core.errors import ConfigError
from ..core.lawplugin import PluginError
from ..core.metrics import TIME_SLACK
from ..core.params import PAPER_JOINTS, ParamSpec, validate
from ..core.registry import get_law
from ..core.schema import NODE_PARAMS
from .errors import CampaignError

FORMAT = 1
"""Version of campaign.json and of what the fingerprint covers."""
DEFAULT_MAX_RUNS = 100_000
TOP_KEYS = ("base", "controllers", "grid", "random", "compare")
COMPARE_KEYS = ("reference", "confidence", "tolerance", "bootstrap", "seed")
"""The keys of ``compare:``, read by ``ftc_arm compare`` only (docs/comparison.md)."""
MIN_BOOTSTRAP = 100
"""Fewer resamples than this give percentile bounds that move with the seed more than with the data."""
DISTRIBUTIONS = ("uniform", "integers", "choice")
RANDOM_KEYS = ("samples", "seed")
RUN_ID = re.compile(r"r(\d+)-([a-z][a-z0-9_]*)")
"""``r<point>-<controller>``: the point (grid combination x random sample) and the controller of a row."""
WILDCARD_SECTION = "/**/{node}"
"""The section added for a node the base file has none for."""

Document = dict[str, dict[str, dict[str, Any]]]
"""A parameter file as data: ``{section: {"ros__parameters": {name: value}}}`` (rcl's types)."""


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader that also reads ``1e-3`` as a number (YAML 1.2; 1.1 makes it a string)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _show(value: Any) -> str:
    return json.dumps(value)


@dataclass(frozen=True)
class Varied:
    """A parameter the campaign varies (in the grid or drawn at random)."""

    path: str
    """``node.param``, the parameter's ROS name below its node."""
    spec: ParamSpec
    width: int
    """0: a single value (one CSV column); n >= 1: a list (columns ``path_1`` .. ``path_n``)."""
    categorical: bool
    """A string parameter or one drawn by ``choice``: its first run per value combination is checked."""

    @property
    def node(self) -> str:
        """The node the parameter belongs to."""
        return self.path.split(".", 1)[0]

    @property
    def name(self) -> str:
        """The parameter's name in its node."""
        return self.path.split(".", 1)[1]

    def columns(self) -> list[str]:
        """Its CSV column names."""
        return [self.path] if self.width == 0 else [f"{self.path}_{i + 1}" for i in range(self.width)]


@dataclass(frozen=True)
class Distribution:
    """One random parameter: ``uniform`` [lo, hi), ``integers`` [lo, hi) or a ``choice`` of values."""

    kind: str
    args: tuple[Any, ...]
    """uniform, integers: (low, high), each a number or a list (elementwise); choice: the values."""

    def to_json(self) -> dict[str, Any]:
        """The distribution as the campaign file writes it."""
        return {self.kind: list(self.args)}


@dataclass(frozen=True)
class RandomPart:
    """``random:``: how many samples, the seed, and each parameter's distribution."""

    samples: int
    seed: int
    parameters: tuple[tuple[str, Distribution], ...]

    def to_json(self) -> dict[str, Any]:
        """The section as resolved (parameters as [path, distribution] pairs, in file order)."""
        return {"samples": self.samples, "seed": self.seed,
                "parameters": [[p, d.to_json()] for p, d in self.parameters]}


@dataclass(frozen=True)
class CompareSpec:
    """``compare:``: how ``ftc_arm compare`` reads a campaign's results; ``ftc_arm sweep`` ignores it.

    Not part of the fingerprint: it changes no run, so another confidence or reference reuses
    the rows already in an output folder.
    """

    reference: str
    """The law the others are paired against and whose feedback is the budget (default: the first)."""
    confidence: float = 0.95
    tolerance: float = 0.1
    """How far a law's stiffness, damping or integral may exceed the reference's before it is flagged (0.1: 10 %)."""
    bootstrap: int = 2000
    """Bootstrap resamples per interval."""
    seed: int = 0

    def to_json(self) -> dict[str, Any]:
        """The block as resolved (defaults filled in)."""
        return {"reference": self.reference, "confidence": self.confidence, "tolerance": self.tolerance,
                "bootstrap": self.bootstrap, "seed": self.seed}


def _compare_part(raw: object, controllers: Sequence[str]) -> CompareSpec | None:
    """The checked ``compare:`` block (None without one); each refusal names the key and what it accepts."""
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise CampaignError(f"compare: expected a mapping with keys {', '.join(COMPARE_KEYS)} (got {raw!r})")
    unknown = [str(k) for k in raw if k not in COMPARE_KEYS]
    if unknown:
        raise CampaignError(f"compare: unknown key {unknown[0]!r}; compare has {', '.join(COMPARE_KEYS)}")
    reference = raw.get("reference", controllers[0])
    if not isinstance(reference, str) or reference not in controllers:
        raise CampaignError(f"compare: reference: {reference!r} is not one of the campaign's controllers "
                            f"({', '.join(controllers)})")

    def number(key: str, default: float, ok: Callable[[float], bool], accepted: str) -> float:
        value = raw.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                or not ok(float(value)):
            raise CampaignError(f"compare: {key}: expected {accepted} (got {value!r})")
        return float(value)

    def integer(key: str, default: int, least: int, accepted: str) -> int:
        value = raw.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise CampaignError(f"compare: {key}: expected {accepted} (got {value!r})")
        return value

    return CompareSpec(
        reference=reference,
        confidence=number("confidence", 0.95, lambda c: 0.0 < c < 1.0, "a number between 0 and 1, e.g. 0.95"),
        tolerance=number("tolerance", 0.1, lambda t: t >= 0.0, "a number >= 0, e.g. 0.1 for 10 %"),
        bootstrap=integer("bootstrap", 2000, MIN_BOOTSTRAP, f"an integer >= {MIN_BOOTSTRAP} (resamples), e.g. 2000"),
        seed=integer("seed", 0, 0, "an integer >= 0"),
    )


def spec_of(path: object, where: str) -> ParamSpec:
    """The schema of ``node.param``, or a :class:`CampaignError` naming what exists."""
    if not isinstance(path, str) or "." not in path:
        raise CampaignError(f"{where}{path!r}: parameters are named node.param (e.g. fault_injector.fault_time)")
    node, name = path.split(".", 1)
    if node not in NODE_PARAMS:
        raise CampaignError(f"{where}{path}: unknown node {node!r}; the nodes are {', '.join(sorted(NODE_PARAMS))}")
    specs = {s.name: s for s in NODE_PARAMS[node]}
    if name not in specs:
        raise CampaignError(f"{where}{path}: {node} has no parameter {name!r}; its parameters are "
                            + ", ".join(sorted(specs)))
    if path == "ftc_controller.controller":
        raise CampaignError(f"{where}{path}: the controller is varied by 'controllers: [...]' (a column of its own)")
    return specs[name]


def check_value(spec: ParamSpec, value: object, where: str, path: str, joints: int = PAPER_JOINTS) -> None:
    """Refuse a value as a config file would: the schema's message, integers for doubles included.

    ``joints``: the base arm's joint count, which sizes the per-joint lists.
    """
    node = path.split(".", 1)[0]
    try:
        _refuse_integers(spec, value, f"{node}.")
        validate(spec, value, f"{node}.", joints=joints)
    except ConfigError as exc:
        hint = ""
        if spec.kind.endswith("_array") and not isinstance(value, list) and where.startswith("grid"):
            hint = f" (a grid entry is a list of values: for the single value {_show(value)} of a list write " \
                   f"[{_show(value)}] as one element)"
        raise CampaignError(f"{where}{exc}{hint}") from None


def _width(spec: ParamSpec, values: Sequence[Any]) -> int:
    if not spec.kind.endswith("_array"):
        return 0
    return max([1, *(len(v) for v in values if isinstance(v, list))])


def _distribution(path: str, spec: ParamSpec, raw: object, where: str,
                  joints: int = PAPER_JOINTS) -> tuple[Distribution, int]:
    """A checked distribution and its CSV width."""
    if not isinstance(raw, dict) or len(raw) != 1 or next(iter(raw)) not in DISTRIBUTIONS:
        raise CampaignError(f"{where}: expected one of {{uniform: [lo, hi]}}, {{integers: [lo, hi]}}, "
                            f"{{choice: [v1, v2, ...]}} (got {_show(raw) if _jsonable(raw) else repr(raw)})")
    kind, args = next(iter(raw.items()))
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise CampaignError(f"{where}: choice: expected a non-empty list of values (got {args!r})")
        for value in args:
            check_value(spec, value, f"{where}: choice: ", path, joints)
        _no_duplicates(args, f"{where}: choice")
        return Distribution("choice", tuple(args)), _width(spec, args)
    if not isinstance(args, list) or len(args) != 2:
        raise CampaignError(f"{where}: {kind}: expected [low, high] (got {args!r})")
    lo, hi = args
    array = spec.kind.endswith("_array")
    shape = f"two lists of {spec.length or 'n'} numbers" if array else "two numbers"
    if kind == "uniform":
        if spec.kind not in ("double", "double_array"):
            better = "integers: [lo, hi)" if spec.kind.startswith("integer") else "choice: [...]"
            raise CampaignError(f"{where}: uniform draws real numbers, and {path} is {spec.allowed()}; use {better}")
        ok = _numbers(lo, array, integers=False) and _numbers(hi, array, integers=False)
    else:
        if spec.kind not in ("integer", "integer_array"):
            better = "uniform: [lo, hi]" if spec.kind.startswith("double") else "choice: [...]"
            raise CampaignError(f"{where}: integers draws integers, and {path} is {spec.allowed()} (config files "
                                f"refuse an integer for a double); use {better}")
        ok = _numbers(lo, array, integers=True) and _numbers(hi, array, integers=True)
    if not ok or (array and len(lo) != len(hi)):
        what = "integers" if kind == "integers" else "finite numbers"
        raise CampaignError(f"{where}: {kind}: expected [low, high] as {shape} ({what}; got {_show(args)})")
    los, his = (lo, hi) if array else ([lo], [hi])
    if not all(a < b for a, b in zip(los, his, strict=True)):
        raise CampaignError(f"{where}: {kind}: each low bound must be below its high bound (got {_show(args)})")
    node = path.split(".", 1)[0]
    top = [b - 1 for b in his] if kind == "integers" else [float(b) for b in his]
    low = [int(a) for a in los] if kind == "integers" else [float(a) for a in los]
    for label, bound in (("low", low), ("high", top)):
        try:
            validate(spec, bound if array else bound[0], f"{node}.", joints=joints)
        except ConfigError as exc:
            drawn = " (the highest integer drawn: high - 1)" if kind == "integers" and label == "high" else ""
            raise CampaignError(f"{where}: {kind}: the {label} bound{drawn} is refused: {exc}") from None
    return Distribution(kind, (lo, hi)), (len(lo) if array else 0)


def _numbers(value: object, array: bool, integers: bool) -> bool:
    items = value if array and isinstance(value, list) else None if array else [value]
    if items is None or not items:
        return False
    if integers:
        return all(isinstance(v, int) and not isinstance(v, bool) for v in items)
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in items)


def _jsonable(value: object) -> bool:
    try:
        json.dumps(value)
    except (TypeError, ValueError):
        return False
    return True


def _no_duplicates(values: Sequence[Any], where: str) -> None:
    seen: set[str] = set()
    for value in values:
        key = _show(value)
        if key in seen:
            raise CampaignError(f"{where}: the value {key} is given twice")
        seen.add(key)


def _draw(path: str, dist: Distribution, samples: int, seed: int) -> np.ndarray[Any, Any]:
    """The ``samples`` draws of one parameter: its own stream, from the seed and the parameter's name.

    A parameter's draws do not depend on the others', so adding or removing one leaves the rest.
    uniform and integers give values (one row per sample); choice gives indices into the values.
    """
    stream = np.random.SeedSequence([seed, zlib.crc32(path.encode("utf-8"))])
    rng = np.random.Generator(np.random.PCG64(stream))
    if dist.kind == "choice":
        return rng.integers(0, len(dist.args), size=samples)
    lo, hi = dist.args
    size = (samples, len(lo)) if isinstance(lo, list) else samples
    if dist.kind == "uniform":
        return rng.uniform(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float), size=size)
    return rng.integers(np.asarray(lo, dtype=np.int64), np.asarray(hi, dtype=np.int64), size=size)


def _section_key(document: Mapping[str, Any], node: str) -> str | None:
    return next((k for k in document if k != "/**" and section_node(k) == node), None)


def base_value(document: Mapping[str, Any], path: str) -> Any:
    """A parameter's value in a document (None if the document does not set it)."""
    node, name = path.split(".", 1)
    key = _section_key(document, node)
    return None if key is None else document[key].get(rosyaml.PARAMS_KEY, {}).get(name)


def run_document(base: Document, values: Mapping[str, Any], controller: str) -> Document:
    """The base document with ``values`` (``node.param`` -> value) and ``ftc_controller.controller`` set.

    The base is not changed; a node without a section gets a ``/**/node`` one.
    """
    doc: Document = {k: {rosyaml.PARAMS_KEY: dict(body.get(rosyaml.PARAMS_KEY) or {})} for k, body in base.items()}
    for path, value in (*values.items(), ("ftc_controller.controller", controller)):
        node, name = path.split(".", 1)
        key = _section_key(doc, node)
        if key is None:
            key = WILDCARD_SECTION.format(node=node)
            doc[key] = {rosyaml.PARAMS_KEY: {}}
        doc[key][rosyaml.PARAMS_KEY][name] = copy.copy(value)
    return doc


def build_scenario(document: Document, run_id: str) -> Scenario:
    """The scenario of one run, or :class:`ConfigError` (a per-run refusal).

    Besides the config checks: a fault after the last sample leaves the metrics no window, and
    the fault detector must be able to run at the plant's dt (``FaultDetector`` refuses a filter
    above the Nyquist frequency), as ``ftc_arm sim`` needs it to.
    """
    scenario = scenario_from_mapping(document, run_id, ros_typed=True)
    t_f, end = scenario.fault.fault_time, scenario.steps * scenario.plant.dt
    if t_f - TIME_SLACK > end:
        raise ConfigError(f"fault_injector.fault_time: {t_f:g} s is after the end of the run ({end:g} s): "
                          "the metrics have no post-fault window")
    check_sample_period(scenario.detector.params, scenario.plant.dt)
    return scenario


class Campaign:
    """A checked campaign: runs = grid combinations x random samples x controllers.

    A *point* is one (grid combination, sample): ``point = grid_index * samples + sample``, the
    grid in file order with its last parameter varying fastest. Row ids are ``r<point>-<controller>``,
    stable for a given campaign, so a rerun skips what is done. ``joints``: the base arm's joint
    count (the paper arm's 2 unless told), which sizes results.csv's per-joint columns.
    """

    def __init__(self, base: Document, controllers: Sequence[str], grid: Sequence[tuple[str, Sequence[Any]]],
                 random: RandomPart | None, source: Path | None = None, base_path: Path | None = None,
                 joints: int = PAPER_JOINTS, notes: Sequence[str] = (), compare: CompareSpec | None = None) -> None:
        self.base = base
        self.compare = compare
        """The ``compare:`` block (None: the file has none); outside the fingerprint and campaign.json."""
        self.joints = joints
        self.notes = tuple(notes)
        """What loading the base's URDFs noted (a mesh not found), for the command to say once."""
        self.controllers = tuple(controllers)
        self.grid = tuple((p, tuple(v)) for p, v in grid)
        self.random = random
        self.source, self.base_path = source, base_path
        self.grid_points = math.prod(len(v) for _, v in self.grid)
        self.samples = random.samples if random is not None else 1
        self.points = self.grid_points * self.samples
        self.runs = self.points * len(self.controllers)
        self._id_width = max(6, len(str(max(self.points - 1, 0))))
        varied = [self._varied(p, list(v), None) for p, v in self.grid]
        self._draws: dict[str, np.ndarray[Any, Any]] = {}
        if random is not None:
            for path, dist in random.parameters:
                varied.append(self._varied(path, list(dist.args) if dist.kind == "choice" else [], dist))
                self._draws[path] = _draw(path, dist, random.samples, random.seed)
        self.varied = tuple(varied)
        self._dists = dict(random.parameters) if random is not None else {}
        digest = hashlib.sha256()
        for path, draws in self._draws.items():
            digest.update(f"{path}\0{draws.dtype.str}\0".encode() + np.ascontiguousarray(draws).tobytes())
        self.samples_digest = digest.hexdigest()
        canonical = json.dumps(self._identity(), sort_keys=True, separators=(",", ":"))
        self.fingerprint = hashlib.sha256(canonical.encode()).hexdigest()

    @staticmethod
    def _varied(path: str, values: list[Any], dist: Distribution | None) -> Varied:
        spec = spec_of(path, "")
        if dist is not None and dist.kind != "choice":
            lo = dist.args[0]
            width = len(lo) if isinstance(lo, list) else 0
        else:
            width = _width(spec, values)
        categorical = spec.kind in ("string", "string_array") or (dist is not None and dist.kind == "choice")
        return Varied(path, spec, width, categorical)

    def _identity(self) -> dict[str, Any]:
        """What the fingerprint covers: all that decides the runs' values and ids (not file paths)."""
        return {"format": FORMAT, "base_document": self.base, "controllers": list(self.controllers),
                "grid": [[p, list(v)] for p, v in self.grid],
                "random": self.random.to_json() if self.random is not None else None,
                "samples_digest": self.samples_digest}

    def run_id(self, point: int, controller: str) -> str:
        """The id of a row: ``r<point, zero-padded>-<controller>``."""
        return f"r{point:0{self._id_width}d}-{controller}"

    def parse_run_id(self, run_id: str) -> tuple[int, str]:
        """(point, controller) of a row id, or :class:`CampaignError` saying which ids exist."""
        match = RUN_ID.fullmatch(run_id)
        if match is None or int(match[1]) >= self.points or match[2] not in self.controllers \
                or self.run_id(int(match[1]), match[2]) != run_id:
            raise CampaignError(f"{run_id!r}: not a run of this campaign; its run ids are "
                                f"{self.run_id(0, self.controllers[0])} .. "
                                f"{self.run_id(self.points - 1, self.controllers[-1])} "
                                f"(r<point>-<controller>, controllers {', '.join(self.controllers)})")
        return int(match[1]), match[2]

    def grid_index(self, point: int) -> tuple[int, ...]:
        """The index into each grid parameter's values of a point (file order)."""
        rest = point // self.samples
        out = []
        for _, values in reversed(self.grid):
            rest, i = divmod(rest, len(values))
            out.append(i)
        return tuple(reversed(out))

    def values(self, point: int) -> dict[str, Any]:
        """The varied parameters' values at a point (``node.param`` -> value as rcl types it)."""
        out: dict[str, Any] = {}
        for (path, values), i in zip(self.grid, self.grid_index(point), strict=True):
            out[path] = copy.copy(values[i])
        sample = point % self.samples
        for path, draws in self._draws.items():
            dist = self._dists[path]
            if dist.kind == "choice":
                out[path] = copy.copy(dist.args[int(draws[sample])])
            elif dist.kind == "uniform":
                row = draws[sample]
                out[path] = [float(x) for x in row] if draws.ndim == 2 else float(row)
            else:
                row = draws[sample]
                out[path] = [int(x) for x in row] if draws.ndim == 2 else int(row)
        return out

    def document(self, point: int, controller: str) -> Document:
        """The parameter document of one run."""
        return run_document(self.base, self.values(point), controller)

    def run_setting(self, values: Mapping[str, Any], path: str) -> Any:
        """A parameter's value in a run: the varied value, else the base file's (None: unset)."""
        return values[path] if path in values else base_value(self.base, path)

    def iter_runs(self) -> Iterator[tuple[int, str]]:
        """Every (point, controller), points in order, the controllers of a point together."""
        for point in range(self.points):
            for controller in self.controllers:
                yield point, controller

    def resolved(self) -> dict[str, Any]:
        """campaign.json: the campaign as resolved, with its fingerprint."""
        return {**self._identity(), "fingerprint": self.fingerprint,
                "campaign_file": str(self.source) if self.source else None,
                "base": str(self.base_path) if self.base_path else None,
                "grid_points": self.grid_points, "samples": self.samples, "runs": self.runs, "joints": self.joints,
                "run_ids": f"{self.run_id(0, self.controllers[0])} .. "
                           f"{self.run_id(self.points - 1, self.controllers[-1])}",
                "varied": [{"parameter": v.path, "columns": v.columns(), "categorical": v.categorical}
                           for v in self.varied]}

    @classmethod
    def from_resolved(cls, data: Mapping[str, Any], where: str = "campaign.json") -> Campaign:
        """The campaign a campaign.json describes; refused if the draws or fingerprint no longer match.

        Without ``joints`` (a campaign.json written before it was kept) the arm is the paper's 2-joint one.
        """
        joints = data.get("joints", PAPER_JOINTS)
        if not isinstance(joints, int) or isinstance(joints, bool) or joints < 1:
            raise CampaignError(f"{where}: joints: {joints!r}; expected the base arm's joint count, an integer >= 1")
        try:
            if data.get("format") != FORMAT:
                raise CampaignError(f"{where}: format {data.get('format')!r}; this ftc_arm reads format {FORMAT}")
            raw_random = data["random"]
            random = None if raw_random is None else RandomPart(
                int(raw_random["samples"]), int(raw_random["seed"]),
                tuple((p, Distribution(*_only_item(d))) for p, d in raw_random["parameters"]))
            campaign = cls(cast(Document, data["base_document"]), data["controllers"],
                           [(p, v) for p, v in data["grid"]], random,
                           Path(data["campaign_file"]) if data.get("campaign_file") else None,
                           Path(data["base"]) if data.get("base") else None, joints)
        except (KeyError, TypeError, ValueError, StopIteration) as exc:
            if isinstance(exc, CampaignError):
                raise
            raise CampaignError(f"{where}: not a campaign.json of ftc_arm sweep ({type(exc).__name__}: {exc})") \
                from None
        if campaign.fingerprint != data.get("fingerprint"):
            raise CampaignError(f"{where}: its fingerprint does not match its content (edited by hand, or "
                                "another numpy draws other samples); rerun the campaign into a new folder")
        return campaign


def _only_item(mapping: Mapping[str, Any]) -> tuple[str, tuple[Any, ...]]:
    (kind, args), = mapping.items()
    return str(kind), tuple(args)


def _resolve_base(raw: object, campaign_dir: Path) -> Path:
    if not isinstance(raw, str) or not raw:
        raise CampaignError(f"base: expected the path of a ROS parameter file (got {raw!r})")
    given = Path(raw)
    if given.is_absolute():
        candidates = [given]
    else:
        config_dir = default_config_path().parent
        candidates = [campaign_dir / given, Path.cwd() / given, config_dir / given, config_dir.parent / given]
    for path in candidates:
        if path.is_file():
            return path.resolve()
    raise CampaignError(f"base: {raw}: no such file (looked in {', '.join(str(p) for p in candidates)})")


def _absolute_robot_paths(base: Document, folder: Path) -> Document:
    """The base with each robot_description path made absolute (relative to the base file's folder).

    Each run's document is built from the base and may be written out (``--emit-config``) or run
    from another directory: a relative path would then name another file, or none.
    """
    out: Document = {}
    for section, body in base.items():
        params = dict(body.get(rosyaml.PARAMS_KEY) or {})
        value = params.get("robot_description")
        if isinstance(value, str) and value.strip() and not value.lstrip().startswith("<") \
                and not Path(value).is_absolute():
            params["robot_description"] = str((folder / value).resolve())
        out[section] = {**body, rosyaml.PARAMS_KEY: params}
    return out


def campaign_from_mapping(raw: object, source: str = "<campaign>", campaign_dir: Path | None = None,
                          max_runs: int = DEFAULT_MAX_RUNS) -> Campaign:
    """Check a parsed campaign and build it; :class:`CampaignError` says what is refused."""
    if not isinstance(raw, dict):
        raise CampaignError(f"{source}: expected a mapping with keys {', '.join(TOP_KEYS)} "
                            f"(got {type(raw).__name__})")
    unknown = [str(k) for k in raw if k not in TOP_KEYS]
    if unknown:
        raise CampaignError(f"{source}: unknown key {unknown[0]!r}; a campaign has {', '.join(TOP_KEYS)}")
    here = campaign_dir if campaign_dir is not None else Path.cwd()
    base_path = _resolve_base(raw["base"], here) if "base" in raw else default_config_path()
    try:
        base = cast(Document, rosyaml.load(base_path, what="base parameter file").document())
    except ConfigError as exc:
        raise CampaignError(f"base: {exc}") from None
    base = _absolute_robot_paths(base, base_path.parent)
    try:
        base_scenario = scenario_from_mapping(base, str(base_path), ros_typed=True)
        joints = base_scenario.joints
    except ConfigError as exc:
        raise CampaignError(f"base: {exc}") from None

    controllers = raw.get("controllers")
    if controllers is None:
        controllers = [base_value(base, "ftc_controller.controller") or "ftc"]
    if not isinstance(controllers, list) or not controllers:
        raise CampaignError(f"controllers: expected a list of controller names, e.g. [ftc, ctc] (got {controllers!r})")
    for name in controllers:
        if not isinstance(name, str):
            raise CampaignError(f"controllers: {name!r} is not a law name")
        try:
            get_law(name)
        except PluginError as exc:
            raise CampaignError(f"controllers: {str(exc).removeprefix('controller: ')}") from None
    _no_duplicates(controllers, "controllers")

    grid_raw = raw.get("grid") or {}
    if not isinstance(grid_raw, dict):
        raise CampaignError(f"grid: expected a mapping of node.param to a list of values (got {grid_raw!r})")
    grid: list[tuple[str, list[Any]]] = []
    for path, values in grid_raw.items():
        spec = spec_of(path, "grid: ")
        if not isinstance(values, list) or not values:
            raise CampaignError(f"grid: {path}: expected a non-empty list of values (got {values!r})")
        for value in values:
            check_value(spec, value, f"grid: {path}: ", path, joints)
        _no_duplicates(values, f"grid: {path}")
        grid.append((path, values))

    random = _random_part(raw.get("random"), {p for p, _ in grid}, joints)
    grid_points = math.prod(len(v) for _, v in grid)
    samples = random.samples if random is not None else 1
    runs = grid_points * samples * len(controllers)
    if runs > max_runs:
        raise CampaignError(f"{runs:,} runs ({grid_points:,} grid points x {samples:,} samples x "
                            f"{len(controllers)} controllers) are more than --max-runs {max_runs:,}; "
                            "shrink the campaign or raise --max-runs")
    compare = _compare_part(raw.get("compare"), controllers)
    campaign = Campaign(base, controllers, grid, random, Path(source) if source != "<campaign>" else None, base_path,
                        joints, base_scenario.warnings, compare)
    check_first_runs(campaign)
    return campaign


def _random_part(raw: object, gridded: set[str], joints: int = PAPER_JOINTS) -> RandomPart | None:
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise CampaignError(f"random: expected a mapping with samples, seed and node.param: distribution (got {raw!r})")
    samples = raw.get("samples")
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        raise CampaignError(f"random: samples: expected an integer >= 1 (got {samples!r})")
    seed = raw.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise CampaignError(f"random: seed: expected an integer >= 0 (got {seed!r})")
    parameters: list[tuple[str, Distribution]] = []
    for path, body in raw.items():
        if path in RANDOM_KEYS:
            continue
        spec = spec_of(path, "random: ")
        if path in gridded:
            raise CampaignError(f"random: {path}: also in grid; vary a parameter in one of them")
        dist, _ = _distribution(path, spec, body, f"random: {path}", joints)
        parameters.append((path, dist))
    if not parameters:
        raise CampaignError("random: no parameter to draw; add node.param: {uniform: [lo, hi]} "
                            "(or integers, choice), or remove random")
    return RandomPart(samples, seed, tuple(parameters))


def check_first_runs(campaign: Campaign) -> None:
    """Build the first run of each combination of categorical values; refuse the campaign if one is refused.

    Only these: other cross-parameter refusals depend on numbers (e.g. sequence events before a
    gridded fault_time) and are recorded per run (reason ``refused: ...``).
    """
    categorical = [v.path for v in campaign.varied if v.categorical]
    seen: set[str] = set()
    points: Iterator[int] = iter(range(campaign.points)) if categorical else iter([0])
    for point in points:
        values = campaign.values(point)
        key = _show([values[p] for p in categorical])
        if key in seen:
            continue
        seen.add(key)
        controller = campaign.controllers[0]
        run_id = campaign.run_id(point, controller)
        try:
            build_scenario(run_document(campaign.base, values, controller), run_id)
        except ConfigError as exc:
            which = ", ".join(f"{p} = {_show(values[p])}" for p in categorical)
            first = f" (the first with {which})" if categorical else ""
            raise CampaignError(f"run {run_id}{first} is refused: {exc}") from None


def load_campaign(path: str | Path, max_runs: int = DEFAULT_MAX_RUNS) -> Campaign:
    """Read and check a campaign file (YAML); its base path is relative to the file, then the cwd."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise CampaignError(f"{p}: cannot read the campaign file ({reason})") from None
    try:
        raw = yaml.load(text, Loader=_Loader)  # a SafeLoader
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise CampaignError(f"{p}: {where}not valid YAML ({problem})") from None
    return campaign_from_mapping(raw, str(p), p.resolve().parent, max_runs)


def _yaml_scalar(value: Any) -> str:
    """A value as rcl reads it back with the same type: strings quoted, floats with a point or exponent."""
    if value is None:
        return "[]"  # rcl: an empty sequence leaves the parameter unset, as the base file had it
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        text = repr(value)
        return {"inf": ".inf", "-inf": "-.inf", "nan": ".nan"}.get(text, text)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_yaml_scalar(v) for v in value) + "]"
    return json.dumps(str(value))  # a JSON string is a YAML double-quoted scalar


_PLAIN_KEY = re.compile(r"[/*\w]+")
"""Section names written as they are (``/**/arm_plant``); others are quoted."""


def render_params(document: Document, comments: Sequence[str] = ()) -> str:
    """A parameter document as a ROS parameter file that rcl (and ``load_scenario``) reads back unchanged."""
    lines = [f"# {c}" for c in comments]
    for section, body in document.items():
        key = section if _PLAIN_KEY.fullmatch(section) else json.dumps(section)
        lines.append(f"{key}:")
        lines.append(f"  {rosyaml.PARAMS_KEY}:")
        for name, value in (body.get(rosyaml.PARAMS_KEY) or {}).items():
            lines.append(f"    {name}: {_yaml_scalar(value)}")
        lines.append("")
    return "\n".join(lines)


def grid_axes(campaign: Campaign) -> list[tuple[str, tuple[Any, ...]]]:
    """The grid parameters with more than one value (the heat maps' axes when there are two)."""
    return [(p, v) for p, v in campaign.grid if len(v) > 1]


__all__ = [
    "DEFAULT_MAX_RUNS",
    "Campaign",
    "CompareSpec",
    "Distribution",
    "RandomPart",
    "Varied",
    "build_scenario",
    "campaign_from_mapping",
    "check_first_runs",
    "grid_axes",
    "load_campaign",
    "run_document",
]

