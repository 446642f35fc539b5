"""The mission: a YAML file read into frozen, validated dataclasses.

``load_mission(path)`` is the only way in. Every rule a mission must obey is checked here, and a
broken rule raises :class:`MissionError` with a one-line message naming the file and the field::

    problems/x.yaml: gps.radius: must be > 0, got -1
"""

from __future__ import annotations

import copy
import math
import os
import re
import reprlib
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from designer.geometry import PATHS, REGIONS, Polyline, Union, read_path, read_region, segments_meet_region, union_members
from designer.gp import HyperparameterBounds, Hyperparameters

#: Region shapes a mission file may give for ``gps.shape``, and path shapes for ``path.shape``
#: (the names of designer.geometry's registry).
REGION_SHAPES = tuple(REGIONS)
PATH_SHAPES = tuple(PATHS)

#: The GP hyperparameters a mission may fix or bound in ``map:`` (the fields of designer.gp.Hyperparameters),
#: and the position-error variances ``map.input_noise`` may give the noisy-input model.
HYPERPARAMETERS = ("amplitude", "length_scale", "noise")
INPUT_NOISES = ("observed", "corrected", "design")
#: How the observer and controller run in simulation (designer.simulation).
LOOPS = ("digital", "continuous")
#: Growth bounds of V̄ without GPS (designer.dwell): the comparison lemma, or the paper's eq. (24).
DWELL_BOUNDS = ("sharp", "paper")

#: Arc-length spacing of the samples with which a curved path (circle, spline) is checked to stay out
#: of the GPS region, m (polylines are checked exactly, segment against region).
PATH_CHECK_SPACING = 0.005
#: The most samples of that check (a very long curve is checked more coarsely).
PATH_CHECK_MAX = 400_000


class MissionError(ValueError):
    """A mission file that cannot be used; the message names the file and the field."""


# --------------------------------------------------------------------------- limits

#: Limits of the YAML itself: file size (bytes), nesting depth, and values after expanding aliases
#: (an alias bomb expands to billions).
MAX_FILE_BYTES = 10_000_000
MAX_DEPTH = 50
MAX_VALUES = 1_000_000
#: Every number of a mission lies within ±MAGNITUDE (coordinates in metres, rates, gains, …)
#: unless :data:`LIMITS` gives its own range: beyond it the arithmetic overflows long before the
#: physics means anything.
MAGNITUDE = 1e7
#: Sensible ranges of single numbers, key → (least, most), both included; outside them ``check``
#: refuses the mission with the range (README, "Limits"). Further limits: ``sensor.rate`` ≤
#: 1/``simulation.dt`` (one sample per step at most); the path at least :data:`MIN_PATH_LENGTH`
#: long; polygons at most :data:`designer.geometry.MAX_VERTICES` vertices; a mission name a
#: folder name (:func:`folder_name`); the simulation and the map within :data:`MEMORY_BUDGET`.
LIMITS = {
    "gps.radius": (1e-6, MAGNITUDE),
    "path.radius": (1e-6, MAGNITUDE),
    "path.spacing": (1e-6, MAGNITUDE),
    "field.gamma": (1e-12, 1e12),
    "bounds.V_u": (1e-12, 1e6),
    "bounds.V_l": (1e-12, 1e6),
    "disturbance.low": (-1e6, 1e6),
    "disturbance.high": (-1e6, 1e6),
    "disturbance.gbar": (0.0, 1e6),
    "design.v_max": (1e-6, 1e4),
    "design.a_max": (1e-6, 1e6),
    "design.u_max": (1e-6, 1e6),
    "design.cushion_depth": (1e-6, MAGNITUDE),
    "design.energy_weight": (0.0, 1e6),
    "design.max_cycles": (1, 1000),
    "sensor.sigma": (1e-9, 1e6),
    "sensor.rate": (1e-6, 1e6),
    "simulation.dt": (1e-5, 1.0),
    "simulation.seed": (0, 2**32 - 1),
    "simulation.settle": (0.0, 1e4),
    "map.restarts": (0, 100),
    "map.grid": (2, 1000),
    "map.band": (1e-6, MAGNITUDE),
    **{f"map.hyperparameters.{k}": (1e-6, 1e6) for k in ("amplitude", "length_scale", "noise")},
}
#: The shortest path, m.
MIN_PATH_LENGTH = 1e-3
#: Most state components and field sources (the most members of a GPS union: designer.geometry.MAX_MEMBERS).
MAX_STATE, MAX_SOURCES = 50, 1000
#: Most ``simulation.dt`` times the fastest rate of the closed loop (RK4 is stable up to 2.78).
MAX_STEP_RATE = 2.5
#: Most memory the simulation or the map may need, bytes; a mission needing more is refused with the figure.
MEMORY_BUDGET = 4 * 2**30
#: Most characters of a mission name (it names the results folder).
MAX_NAME = 100
_NAME_FORBIDDEN = re.compile(r'[/\\:*?"<>|\x00-\x1f\x7f]')


def check_memory(source: str, what: str, needed: float, advice: str) -> None:
    """Refuse before allocating when ``what`` needs more than :data:`MEMORY_BUDGET` bytes."""
    if needed > MEMORY_BUDGET:
        raise MissionError(f"{source}: {what} needs {needed / 2**30:.1f} GiB (designer allows "
                           f"{MEMORY_BUDGET / 2**30:.0f} GiB): {advice}")


def folder_name(name: Any) -> str | None:
    """What is wrong with ``name`` as the name of a results folder, or None if nothing."""
    if not isinstance(name, str) or not name.strip():
        return "must be a non-empty string"
    if len(name) > MAX_NAME:
        return f"must be at most {MAX_NAME} characters (it names the results folder), got {len(name)}"
    if name.startswith(".") or name != name.strip() or name.endswith("."):
        return f"names the results folder: must not start with '.', nor start or end with a space or end with '.', got {_show(name)}"
    if _NAME_FORBIDDEN.search(name):
        return f"names the results folder: must not hold / \\ : * ? \" < > | or control characters, got {_show(name)}"
    return None


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring, _REPR.maxother = 3, 6, 4, 70, 70


def _show(value: Any, width: int = 80) -> str:
    """``repr(value)`` cut to about ``width`` characters (a message names a value, never a whole document)."""
    text = _REPR.repr(value)
    return text if len(text) <= width else text[: width - 1] + "…"


@dataclass(frozen=True)
class Field:
    """The scalar field of eq. (33): a sum of Gaussian sources, in the p-D position space.

    sources : ((x, y, intensity), ...) in 2-D or ((x, y, z, intensity), ...) in 3-D, metres and
        field units
    gamma : float, 1/m², decay constant
    domain : ((x_min, x_max), (y_min, y_max)[, (z_min, z_max)]), metres, where the map is judged
    units : str, the field's unit for labels (e.g. "µg/m³"); "" when not given
    """

    sources: tuple[tuple[float, ...], ...]
    gamma: float
    domain: tuple[tuple[float, float], ...]
    units: str = ""

    @property
    def dim(self) -> int:
        """Number of position components the field depends on (2 or 3)."""
        return len(self.domain)

    def value(self, points: np.ndarray) -> np.ndarray:
        """Field value at ``points`` (shape (..., p) or wider: the first p columns are used); shape (...)."""
        p = self.dim
        xy = np.asarray(points, float)[..., :p]
        h = np.zeros(xy.shape[:-1])
        for source in self.sources:
            *centre, intensity = source
            d2 = (xy[..., 0] - centre[0]) ** 2
            for k in range(1, p):
                d2 = d2 + (xy[..., k] - centre[k]) ** 2
            h += intensity * np.exp(-self.gamma * d2)
        return h

    def slice(self, axis: int, value: float) -> "Field":
        """The field on the plane ``x[axis] = value`` as a (p − 1)-D field (a Gaussian source stays
        Gaussian on a plane: its intensity is scaled by ``exp(−γ (value − c_axis)²)``)."""
        keep = [k for k in range(self.dim) if k != axis]
        sources = tuple(
            tuple(s[k] for k in keep) + (s[-1] * math.exp(-self.gamma * (value - s[axis]) ** 2),) for s in self.sources
        )
        return Field(sources, self.gamma, tuple(self.domain[k] for k in keep), self.units)


@dataclass(frozen=True)
class Disturbance:
    """Unmodelled dynamics ``g``: each component drawn uniformly from ``[low, high]`` every step.

    gbar : float, the bound on ``‖g‖`` used by the theory (derived from the box unless set larger)
    """

    low: float
    high: float
    gbar: float


#: The design kinds: the paper's heuristic and the multi-phase NLP.
DESIGN_KINDS = ("heuristic", "optimised")


@dataclass(frozen=True)
class DesignSettings:
    """How the switching trajectory is designed.

    kind : "heuristic" (the paper's fixed weights) or "optimised" (the multi-phase NLP)
    weights : (w0, w1, w2), fractions of the GPS-denied dwell for U1, U2, U3 (heuristic)
    v_max : float, m/s, peak speed allowed on every segment
    cushion_depth : float, metres, depth of the cushion point inside ``X_a`` (≥ 2√V_u)
    a_max : float or None, m/s², peak acceleration of the reference (optimised designs)
    u_max : float or None, bound on the nominal control ‖ẋ̄_d − A x̄_d‖ (optimised designs)
    exit_level : "fixed" (leave X_a when V̄ reaches V_l, as the paper), "below_V_l" (any level in
        (0, V_l]) or "free" (any level up to V_u): the level V̄ at which the agent leaves X_a
    free_points : bool, let the NLP move exit and cushion points inside X_a instead of projecting
    objective : "time" or "time_energy" (time + energy_weight · ∫‖ẋ̄_d‖² dt)
    energy_weight : float, s³/m², weight of the energy term
    max_cycles : int, the most cycles the NLP's cycle search tries
    certified : bool, count every moment the reference is within the error radius of X_u as without GPS
    certificate : "tracked" (error radius √(2V̄): the reference starts at x̂(0), so e2 ≡ 0 by
        eq. 17 and ‖x − x̄_d‖ = ‖e1‖ ≤ √(2V)) or "worst_case" (radius 2√V̄ for any e2, DESIGN.md §5)
    cycles : int or None, pin the NLP's cycle count (None: search it, up to ``max_cycles``)
    solver_options : tuple of (name, value), IPOPT options overriding the optimiser's defaults
    """

    kind: str
    weights: tuple[float, float, float]
    v_max: float
    cushion_depth: float
    a_max: float | None = None
    u_max: float | None = None
    exit_level: str = "fixed"
    free_points: bool = True
    objective: str = "time"
    energy_weight: float = 0.0
    max_cycles: int = 100
    certified: bool = False
    certificate: str = "tracked"
    cycles: int | None = None
    solver_options: tuple[tuple[str, str | float | int | bool], ...] = ()


@dataclass(frozen=True)
class Sensor:
    """Field sensor: samples ``z = h(x) + N(0, sigma²)`` at ``rate`` Hz while on the path."""

    sigma: float
    rate: float


@dataclass(frozen=True)
class SimulationSettings:
    """Closed-loop simulation (designer.simulation).

    dt : float, s, the plant's integration step (RK4), over which the disturbance is held
    seed : int, the disturbance seed of the first run
    settle : float, s simulated past the mission end
    control_rate : float, Hz, rate of the digital observer and controller; its period
        ``1/control_rate`` is a whole multiple of ``dt`` (the plant takes that many steps per period)
    loop : "digital" (observer and controller sampled at ``control_rate``, their outputs u and v_r
        and the GPS flag held between samples) or "continuous" (re-evaluated at every RK4 stage)
    """

    dt: float
    seed: int
    settle: float
    control_rate: float = 1000.0
    loop: str = "digital"

    @property
    def control_period(self) -> float:
        """The hold ``h = 1/control_rate``, s."""
        return 1.0 / self.control_rate

    @property
    def substeps(self) -> int:
        """Plant steps per control period, ``h/dt`` (a whole number)."""
        return max(1, round(self.control_period / self.dt))


@dataclass(frozen=True)
class MapSettings:
    """GP map of the field.

    restarts : int, extra random starts of the marginal-likelihood optimiser (unused when the
        hyperparameters are fixed)
    mean : "zero" or "constant" prior mean
    grid : int, test points per axis over the domain
    band : float, metres, half-width of the band around the path where the map is judged
    bounds : HyperparameterBounds, the box ``(lo, hi)`` the marginal-likelihood search stays in:
        amplitude in field units, length scale in metres, noise (standard deviation) in field units
    hyperparameters : Hyperparameters or None, when given the GP hyperparameters of every model
        (amplitude, field units; length scale, metres; noise standard deviation, field units), used
        as they are without a marginal-likelihood fit; then ``restarts`` and ``bounds`` are unused
    input_noise : what the noisy-input model is given (see designer.fieldmap.input_noise):
        "observed" (the estimated positions, with the observer's estimate of its position error's
        second moment), "corrected" (the positions the observer predicts, with the covariance of
        their error) or "design" (the estimated positions, with the design's guaranteed bound read
        as two standard deviations)
    """

    restarts: int
    mean: str
    grid: int
    band: float
    bounds: HyperparameterBounds = HyperparameterBounds()
    hyperparameters: Hyperparameters | None = None
    input_noise: str = "observed"


@dataclass(frozen=True)
class Mission:
    """A validated mission. Matrices are stored as nested tuples; the properties give arrays."""

    name: str
    source: str
    field: Field
    gps: Any  # a region of designer.geometry: Disk, Box, Polygon, HalfSpace or Union
    path: Any  # a path of designer.geometry: Circle, Polyline (also a lawn mower) or Spline
    A: tuple[tuple[float, ...], ...]
    disturbance: Disturbance
    k1: tuple[tuple[float, ...], ...]
    k2: tuple[tuple[float, ...], ...]
    V_u: float
    V_l: float
    x0: tuple[float, ...]
    x_hat0: tuple[float, ...]
    design: DesignSettings
    sensor: Sensor
    simulation: SimulationSettings
    map: MapSettings
    dwell_bound: str = "sharp"
    warnings: tuple[str, ...] = field(default=(), compare=False)
    raw: Any = field(default=None, compare=False, repr=False)

    @property
    def n(self) -> int:
        """Dimension of the state."""
        return len(self.x0)

    @property
    def p(self) -> int:
        """Number of position components (the first ``p`` of the state)."""
        return self.gps.dim

    @property
    def L_f(self) -> float:
        """Lipschitz constant of ``f(x) = A x``: the spectral norm ``‖A‖₂``."""
        return float(np.linalg.norm(np.array(self.A), 2))

    def replace(self, key: str, value: Any) -> "Mission":
        """A copy with the mission-file entry ``key`` (dotted, e.g. ``"design.v_max"``) set to ``value``.

        The changed file is checked exactly as :func:`load_mission` checks a file, so a bad value
        raises :class:`MissionError` naming the field (unlike ``dataclasses.replace``).
        """
        data = copy.deepcopy(self.raw) if isinstance(self.raw, dict) else {}
        parts = key.split(".")
        if not all(parts):
            raise MissionError(f"{self.source}: {key!r}: not a dotted mission-file key such as 'design.v_max'")
        node = data
        for depth, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                raise MissionError(f"{self.source}: {'.'.join(parts[: depth + 1])}: is not a section, cannot set {key}")
            node = child
        node[parts[-1]] = value
        return parse_mission(data, source=self.source, name=self.name)

    @property
    def V0(self) -> float:
        """Lyapunov function at t = 0: ``½‖x(0) − x̂(0)‖²`` (the reference starts at ``x̂(0)``)."""
        e1 = np.subtract(self.x0, self.x_hat0)
        return 0.5 * float(e1 @ e1)


# --------------------------------------------------------------------------- loading


def load_mission(path: str | os.PathLike) -> Mission:
    """Read and validate a mission file.

    Raises
    ------
    MissionError
        With a one-line message ``"<file>: <field>: <what is wrong>"``.
    """
    path = Path(path)
    where = str(path)
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise MissionError(f"{where}: not a regular file")
        if info.st_size > MAX_FILE_BYTES:
            raise MissionError(f"{where}: {info.st_size} bytes, more than a mission file may have ({MAX_FILE_BYTES})")
        text = path.read_bytes()[: MAX_FILE_BYTES + 1].decode("utf-8")
    except FileNotFoundError:
        raise MissionError(f"{where}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionError(f"{where}: cannot read the file ({exc.__class__.__name__})") from None
    data = read_yaml(text, where)
    if not isinstance(data, dict):
        raise MissionError(f"{where}: must be a mapping of sections, got {_kind(data)}")
    return parse_mission(data, source=where, name=path.stem)


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # libyaml's parser where installed: 5× faster
    """PyYAML's safe loader with YAML 1.2's floats (``1e1`` is the number 10.0, not a string as in
    YAML 1.1), refusing duplicate keys."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(key_node, yaml.ScalarNode):
                    continue
                key = self.construct_object(key_node)
                line = key_node.start_mark.line + 1
                if key in seen:
                    raise MissionError(f"line {line}: duplicate key {_show(key)} (first on line {seen[key]})")
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:float"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9][0-9_]*(?:\.[0-9_]*)?)(?:[eE][-+]?[0-9]+)?"
               r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."),
)


def read_yaml(text: str, where: str) -> Any:
    """The one document of ``text``, read safely: nested at most :data:`MAX_DEPTH` deep, at most
    :data:`MAX_VALUES` values once its aliases are expanded, no duplicate keys, no tags building
    objects.

    Raises
    ------
    MissionError
        One line naming ``where`` and, where known, the line.
    """
    def line_of(exc) -> str:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        return f"line {mark.line + 1}: " if mark else ""

    loader = None
    try:
        loader = _Loader(text)
        depth = 0
        for event in yaml.parse(text, Loader=_Loader):  # the parser keeps its own stack: no recursion
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    raise MissionError(f"{where}: line {event.start_mark.line + 1}: nested more than {MAX_DEPTH} levels deep")
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expansion(node, where)
        return loader.construct_document(node)
    except MissionError as exc:
        message = str(exc)
        raise MissionError(message if message.startswith(where) else f"{where}: {message}") from None
    except yaml.reader.ReaderError as exc:
        raise MissionError(f"{where}: character {exc.character!r} at position {exc.position} is not allowed in YAML "
                           "(not a text file?)") from None
    except yaml.constructor.ConstructorError as exc:
        problem = str(exc.problem or "")
        if "unhashable" in problem:
            raise MissionError(f"{where}: {line_of(exc)}a key must be a plain value, not a list or a mapping") from None
        raise MissionError(f"{where}: {line_of(exc)}YAML tags that build objects are not allowed ({_show(problem)[1:-1]})") from None
    except yaml.YAMLError as exc:
        raise MissionError(f"{where}: {line_of(exc)}not valid YAML ({_show(str(getattr(exc, 'problem', None) or exc))[1:-1]})") from None
    finally:
        if loader is not None:
            loader.dispose()


def _check_expansion(root, where: str) -> None:
    """Refuse a node graph that expands to more than :data:`MAX_VALUES` values or deeper than
    :data:`MAX_DEPTH` (aliases may nest what the text does not), or that contains itself."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    open_: set[int] = set()
    stack = [(root, False)]
    while stack:  # post-order, iterative: the expanded depth may exceed Python's recursion limit
        node, children_done = stack.pop()
        if id(node) in size:
            continue
        if isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        else:
            children = []
        if not children_done:
            if id(node) in open_:
                raise MissionError(f"{where}: line {node.start_mark.line + 1}: an alias refers to a value containing it")
            open_.add(id(node))
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in size)
            continue
        open_.discard(id(node))
        size[id(node)] = 1 + sum(size[id(c)] for c in children)
        depth[id(node)] = 1 + max((depth[id(c)] for c in children), default=0)
        if size[id(node)] > MAX_VALUES:
            raise MissionError(f"{where}: line {node.start_mark.line + 1}: expands to more than {MAX_VALUES} values "
                               "once its aliases are expanded")
        if depth[id(node)] > MAX_DEPTH + 1:
            raise MissionError(f"{where}: line {node.start_mark.line + 1}: nested more than {MAX_DEPTH} levels deep "
                               "once its aliases are expanded")


class _Section:
    """A mapping being read: takes keys one by one, then rejects the ones nobody took."""

    def __init__(self, data: Any, key: str, source: str):
        self.key, self.source = key, source
        if data is None:
            data = {}
        if not isinstance(data, dict):
            self.fail(f"must be a mapping, got {_kind(data)}")
        self.data, self.taken = data, set()

    def name(self, key: str) -> str:
        return f"{self.key}.{key}" if self.key else key

    def fail(self, message: str, key: str | None = None) -> None:
        field_name = self.name(key) if key else self.key
        raise MissionError(f"{self.source}: {field_name}: {message}" if field_name else f"{self.source}: {message}")

    def has(self, key: str) -> bool:
        return self.data.get(key) is not None

    def raw(self, key: str, default: Any = ...) -> Any:
        self.taken.add(key)
        if key not in self.data or self.data[key] is None:
            if default is ...:
                self.fail("is required", key)
            return default
        return self.data[key]

    def section(self, key: str, required: bool = True) -> "_Section":
        if required and key not in self.data:
            self.fail("is required", key)
        return _Section(self.raw(key, {}), self.name(key), self.source)

    def at(self, key: str, i: int, value: Any) -> "_Section":
        """The reader of item ``i`` (the mapping ``value``) of the list under ``key``."""
        return type(self)(value, f"{self.name(key)}[{i}]", self.source)

    def describe(self, value: Any) -> str:
        """What kind of YAML value ``value`` is, for messages ("a mapping", "a list", ...)."""
        return _kind(value)

    def points(self, key: str, dims: tuple[int, ...], at_least: int) -> list[tuple[float, ...]]:
        """A list of at least ``at_least`` points, each a list of n numbers (n in ``dims``, the same for all)."""
        value = self.raw(key)
        if not isinstance(value, list):
            self.fail(f"must be a list of points, got {_kind(value)}", key)
        if len(value) < at_least:
            self.fail(f"fewer than {at_least} points (got {len(value)})", key)
        points = []
        for i, item in enumerate(value):
            if not isinstance(item, list) or len(item) not in dims:
                allowed = " or ".join(str(d) for d in dims)
                self.fail(f"item {i}: must be a point of {allowed} numbers, got {_show(item)}", key)
            points.append(tuple(_number(v, lambda m, i=i: self.fail(f"item {i}: {m}", key)) for v in item))
        if len({len(pt) for pt in points}) != 1:
            self.fail("points must all have the same number of coordinates", key)
        return points

    def number(self, key: str, default: Any = ..., *, positive: bool = False, at_least: float | None = None) -> float:
        own = self.name(key) in LIMITS  # then its own range is named instead of the general one
        value = _number(self.raw(key, default), lambda m: self.fail(m, key), math.inf if own else MAGNITUDE)
        if positive and not value > 0:
            self.fail(f"must be > 0, got {value:g}", key)
        if at_least is not None and value < at_least:
            self.fail(f"must be ≥ {at_least:g}, got {value:g}", key)
        self._within_limits(key, value)
        return value

    def integer(self, key: str, default: Any = ..., *, at_least: int = 0) -> int:
        value = self.raw(key, default)
        if isinstance(value, float) and value.is_integer() and abs(value) <= 2**53:
            value = int(value)  # 1e3 is the integer 1000
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(f"must be an integer, got {_kind(value)} {_show(value)}", key)
        if value < at_least:
            self.fail(f"must be ≥ {at_least}, got {_show(value)}", key)
        self._within_limits(key, value)
        return int(value)

    def _within_limits(self, key: str, value: float) -> None:
        """Refuse a value outside its :data:`LIMITS` range, naming the range."""
        lo, hi = LIMITS.get(self.name(key), (-math.inf, math.inf))
        if not lo <= value <= hi:
            shown = f"{value:g}" if abs(value) < 1e300 else _show(value)  # an integer past floats cannot be :g
            self.fail(f"must lie in [{lo:g}, {hi:g}] (designer's limits), got {shown}", key)

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            self.fail(f"must be true or false, got {_kind(value)} {_show(value)}", key)
        return value

    def choice(self, key: str, options: tuple[str, ...], default: Any = ...) -> str:
        value = self.raw(key, default)
        if value not in options:
            self.fail(f"must be one of {', '.join(options)}, got {_show(value)}", key)
        return value

    def vector(self, key: str, length: int | None = None, default: Any = ...) -> tuple[float, ...]:
        value = self.raw(key, default)
        if not isinstance(value, list):
            self.fail(f"must be a list of numbers, got {_kind(value)}", key)
        numbers = tuple(_number(v, lambda m, i=i: self.fail(f"item {i}: {m}", key)) for i, v in enumerate(value))
        if length is not None and len(numbers) != length:
            self.fail(f"must have {length} numbers, got {len(numbers)}", key)
        return numbers

    def matrix(self, key: str, n: int, default: Any = ...) -> tuple[tuple[float, ...], ...]:
        """A scalar (times the identity), a list of n numbers (the diagonal) or an n×n list of lists."""
        value = self.raw(key, default)
        fail = lambda m: self.fail(m, key)  # noqa: E731
        if isinstance(value, list) and value and all(isinstance(r, list) for r in value):
            rows = [tuple(_number(v, fail) for v in r) for r in value]
            if len(rows) != n or any(len(r) != n for r in rows):
                fail(f"must be {n}×{n} to match the state, got {len(rows)} rows of {[len(r) for r in rows]}")
            return tuple(rows)
        if isinstance(value, list):
            diag = [_number(v, fail) for v in value]
            if len(diag) != n:
                fail(f"a diagonal must have {n} numbers to match the state, got {len(diag)}")
            return tuple(tuple(diag[i] if i == j else 0.0 for j in range(n)) for i in range(n))
        scalar = _number(value, fail)
        return tuple(tuple(scalar if i == j else 0.0 for j in range(n)) for i in range(n))

    def done(self) -> None:
        unknown = [k for k in self.data if k not in self.taken]
        if unknown:
            valid = ", ".join(sorted(self.taken))
            key = unknown[0]
            self.fail(f"unknown key (valid keys: {valid})", _show(key)[1:-1] if isinstance(key, str) else _show(key))


def _point(p) -> str:
    return "(" + ", ".join(f"{c:.4g}" for c in p) + ")"


def _kind(value: Any) -> str:
    return {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean"}.get(type(value), type(value).__name__)


def _number(value: Any, fail: Callable[[str], None], magnitude: float = MAGNITUDE) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(f"must be a number, got {_kind(value)} {_show(value)}")
    try:
        value = float(value)
    except OverflowError:
        fail("must be finite, got an integer of more than 300 digits")
    if not math.isfinite(value):
        fail(f"must be finite, got {value}")
    if abs(value) > magnitude:
        fail(f"must lie within ±{magnitude:g} (designer's limits), got {value:g}")
    return value


def _hyperparameter_bounds(section: "_Section") -> HyperparameterBounds:
    """``map.bounds``: an optional ``[lo, hi]`` with ``0 < lo < hi`` per hyperparameter; the ones not
    given keep the defaults of :class:`designer.gp.HyperparameterBounds`."""
    pairs = {}
    for key in HYPERPARAMETERS:
        if not section.has(key):
            section.raw(key, None)
            continue
        pair = section.vector(key)
        if len(pair) != 2 or not 0.0 < pair[0] < pair[1]:
            section.fail(f"must be [lo, hi] with 0 < lo < hi, got [{', '.join(f'{v:g}' for v in pair[:4])}]", key)
        least, most = LIMITS[f"map.hyperparameters.{key}"]
        if not least <= pair[0] < pair[1] <= most:
            section.fail(f"must lie in [{least:g}, {most:g}] (designer's limits), got [{pair[0]:g}, {pair[1]:g}]", key)
        pairs[key] = pair
    section.done()
    return HyperparameterBounds(**pairs)  # finite (_number) with 0 < lo < hi: valid by construction


def _solver_options(dg: "_Section") -> tuple:
    """``design.solver_options``: a mapping of IPOPT option names (strings) to scalar values."""
    options = dg.raw("solver_options", {})
    if not isinstance(options, dict):
        dg.fail(f"must be a mapping of IPOPT option names to values, got {_kind(options)}", "solver_options")
    for name, value in options.items():
        if not isinstance(name, str):
            dg.fail(f"option names must be strings, got {_kind(name)} {name!r}", "solver_options")
        if not isinstance(value, (str, int, float, bool)):
            dg.fail(f"{name}: must be a number, string or boolean, got {_kind(value)}", "solver_options")
    return tuple(sorted(options.items()))


def parse_mission(data: dict, *, source: str = "<mission>", name: str = "mission") -> Mission:
    """Validate a mission given as the mapping read from YAML (see :func:`load_mission`)."""
    top = _Section(data, "", source)
    warnings: list[str] = []
    mission_name = top.raw("name", name)
    problem = folder_name(mission_name)
    if problem:
        top.fail(problem if "name" in data else f"{problem} (the file's name; set name: to a folder name)", "name")

    # GPS region and path (they fix the position dimension p)
    gs = top.section("gps")
    gps = read_region(gs)
    p = gps.dim
    ps = top.section("path")
    path = read_path(ps)
    if path.dim != p:
        ps.fail(f"is {path.dim}-D but the GPS region is {p}-D")
    if not (math.isfinite(path.length) and path.length >= MIN_PATH_LENGTH):
        ps.fail(f"must be at least {MIN_PATH_LENGTH:g} m long, got {path.length:g} m")
    if isinstance(path, Polyline):  # exact, segment against region
        pts = np.asarray(path.points, float)
        ends = np.vstack([pts[1:], pts[:1]]) if path.closed else pts[1:]
        meets = segments_meet_region(gps, pts[: len(ends)], ends)
        if meets.any():
            k = int(np.argmax(meets))
            ps.fail(f"enters the GPS region (its segment {k}, from {_point(pts[k])} to {_point(ends[k])}, meets it); "
                    "the path must lie in X_u")
    else:  # a curve: sampled every PATH_CHECK_SPACING of arc (more coarsely past PATH_CHECK_MAX samples)
        count = int(min(PATH_CHECK_MAX, max(2001, math.ceil(min(path.length / PATH_CHECK_SPACING, 1e12)) + 1)))
        clearance = float(np.min(gps.signed_distance(path.samples(count))))
        if not clearance > 0.0:
            ps.fail(f"enters the GPS region (comes {-clearance:.3g} m inside it); the path must lie in X_u")

    # field
    fs = top.section("field")
    sources = fs.raw("sources")
    coords = "[x, y, intensity]" if p == 2 else "[x, y, z, intensity]"
    if not isinstance(sources, list) or not sources:
        fs.fail(f"must be a non-empty list of {coords}", "sources")
    if len(sources) > MAX_SOURCES:
        fs.fail(f"{len(sources)} sources, more than designer allows ({MAX_SOURCES})", "sources")
    parsed_sources = []
    for i, s in enumerate(sources):
        if not isinstance(s, list) or len(s) != p + 1:
            fs.fail(f"item {i}: must be {coords} for a {p}-D mission, got {_show(s)}", "sources")
        parsed_sources.append(tuple(_number(v, lambda m, i=i: fs.fail(f"item {i}: {m}", "sources")) for v in s))
    gamma = fs.number("gamma", positive=True)
    domain = fs.raw("domain", [[-5.0, 5.0]] * p)
    axes = "xyz"[:p]
    shape = ", ".join(f"[{a}_min, {a}_max]" for a in axes)
    if not isinstance(domain, list) or len(domain) != p or not all(isinstance(r, list) and len(r) == 2 for r in domain):
        fs.fail(f"must be [{shape}]", "domain")
    dom = tuple(tuple(_number(v, lambda m: fs.fail(m, "domain")) for v in r) for r in domain)
    for axis, (lo, hi) in zip(axes, dom):
        if not lo < hi:
            fs.fail(f"{axis}: min must be < max, got [{lo:g}, {hi:g}]", "domain")
    units = fs.raw("units", "")
    if not isinstance(units, str):
        fs.fail(f"must be a string (a unit for the figures' labels, e.g. \"µg/m³\"), got {units!r}", "units")
    fs.done()
    field_ = Field(tuple(parsed_sources), gamma, dom, units.strip())

    # initial state: fixes n
    ins = top.section("initial")
    x0 = ins.vector("x")
    if len(x0) < gps.dim:
        ins.fail(f"must have at least the {gps.dim} position components, got {len(x0)}", "x")
    n = len(x0)
    if n > MAX_STATE:
        ins.fail(f"{n} state components, more than designer allows ({MAX_STATE})", "x")
    x_hat0 = ins.vector("x_hat", n)
    for key, value in (("x", x0), ("x_hat", x_hat0)):
        if not gps.contains(np.array(value[: gps.dim])):
            ins.fail(f"position {list(value[:gps.dim])} lies outside the GPS region; the agent starts in X_a", key)
    ins.done()

    # dynamics, gains, disturbance
    ds = top.section("dynamics")
    A = ds.matrix("A", n)
    ds.done()
    L_f = float(np.linalg.norm(np.array(A), 2))
    gn = top.section("gains")
    k1, k2 = gn.matrix("k1", n), gn.matrix("k2", n)
    gn.done()
    lam1 = float(np.min(np.linalg.eigvalsh(0.5 * (np.array(k1) + np.array(k1).T))))
    lam2 = float(np.min(np.linalg.eigvalsh(0.5 * (np.array(k2) + np.array(k2).T))))
    if lam1 <= L_f:
        gn.fail(f"λ_min(k1) = {lam1:g} must exceed L_f = ‖A‖₂ = {L_f:g} so that λ_a > 0", "k1")
    if lam2 <= 0:
        gn.fail(f"must be positive definite, got λ_min = {lam2:g}", "k2")

    dist = top.section("disturbance")
    dist.choice("kind", ("uniform",), "uniform")
    low, high = dist.number("low"), dist.number("high")
    if not low <= high:
        dist.fail(f"must be ≥ low = {low:g}, got {high:g}", "high")
    derived = math.sqrt(n) * max(abs(low), abs(high))
    gbar = derived
    if dist.has("gbar"):
        user = dist.number("gbar", at_least=0.0)
        if user < derived:
            warnings.append(
                f"{source}: disturbance.gbar: {user:g} is below the bound {derived:g} of the uniform model; "
                "the dwell-time guarantees then rest on your value"
            )
        gbar = user
    else:
        dist.raw("gbar", None)
    dist.done()

    bs = top.section("bounds")
    V_u = bs.number("V_u", positive=True)
    V_l = bs.number("V_l", positive=True)
    if V_l >= V_u:
        bs.fail(f"must be < V_u = {V_u:g}, got {V_l:g}", "V_l")
    bs.done()
    V0 = 0.5 * float(np.sum(np.subtract(x0, x_hat0) ** 2))
    if V0 >= V_u:
        ins.fail(f"V(0) = ½‖x − x̂‖² = {V0:g} must be < bounds.V_u = {V_u:g}", "x_hat")

    # design
    dg = top.section("design")
    kind = dg.choice("kind", ("heuristic", "optimised"), "optimised")
    weights = dg.vector("weights", 3, [0.2, 0.6, 0.2])
    if any(not 0.0 < w < 1.0 for w in weights):
        dg.fail(f"each weight must lie in (0, 1), got {list(weights)}", "weights")
    if abs(sum(weights) - 1.0) > 1e-9:
        dg.fail(f"must sum to 1, got {sum(weights):.12g}", "weights")
    v_max = dg.number("v_max", positive=True)
    min_depth = 2.0 * math.sqrt(V_u)
    depth = dg.number("cushion_depth", min_depth, positive=True)
    if depth < min_depth * (1 - 1e-12):
        dg.fail(f"must be ≥ 2√V_u = {min_depth:g} m so the agent is surely back in X_a, got {depth:g}", "cushion_depth")
    members = union_members(gps)  # every cushion lies in one simple member
    nested = isinstance(gps, Union) and len(members) > len(gps.regions)
    for k, member in enumerate(members):
        if depth >= member.inradius:
            item = "counting the members of nested unions in order" if nested else f"gps.regions item {k}"
            which = "the GPS region" if len(members) == 1 else f"GPS region {k} ({item})"
            dg.fail(f"{depth:g} m does not fit inside {which} (depth available {member.inradius:g} m)", "cushion_depth")
    optional = lambda key: dg.number(key, positive=True) if dg.has(key) else dg.raw(key, None)  # noqa: E731
    a_max, u_max = optional("a_max"), optional("u_max")
    exit_level = dg.choice("exit_level", ("fixed", "below_V_l", "free"), "fixed")
    free_points = dg.boolean("free_points", True)
    objective = dg.choice("objective", ("time", "time_energy"), "time")
    energy_weight = dg.number("energy_weight", 0.0, at_least=0.0)
    if objective == "time_energy" and energy_weight == 0.0:
        dg.fail("must be > 0 when objective is time_energy", "energy_weight")
    max_cycles = dg.integer("max_cycles", 100, at_least=1)
    certified = dg.boolean("certified", kind == "optimised")
    certificate = dg.choice("certificate", ("tracked", "worst_case"), "tracked")
    cycles = dg.integer("cycles", at_least=1) if dg.has("cycles") else dg.raw("cycles", None)
    solver_options = _solver_options(dg)
    dg.done()
    design_settings = DesignSettings(
        kind, weights, v_max, depth, a_max, u_max, exit_level, free_points, objective, energy_weight, max_cycles,
        certified, certificate, cycles, solver_options,
    )

    ss = top.section("sensor")
    sensor = Sensor(ss.number("sigma", positive=True), ss.number("rate", positive=True))
    ss.done()
    sim = top.section("simulation")
    dt = sim.number("dt", 1e-3, positive=True)
    control_rate = sim.number("control_rate", 1.0 / dt, positive=True)
    ratio = 1.0 / (control_rate * dt)
    if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
        sim.fail(f"the control period 1/control_rate = {1.0 / control_rate:.6g} s must be a whole multiple of "
                 f"simulation.dt = {dt:g} s (got {ratio:.6g} steps); set control_rate to 1/(k·dt)", "control_rate")
    simulation = SimulationSettings(
        dt, sim.integer("seed", 0), sim.number("settle", 0.5, at_least=0.0), control_rate,
        sim.choice("loop", LOOPS, "digital"),
    )
    sim.done()
    fastest = max(float(np.linalg.norm(np.subtract(A, k1), 2)), float(np.linalg.norm(np.array(k2), 2)), L_f)
    if fastest * simulation.dt > MAX_STEP_RATE:
        sim.fail(f"{simulation.dt:g} s is too long a step for the closed loop's fastest rate {fastest:g} 1/s "
                 f"(‖A − k1‖₂, ‖k2‖₂, ‖A‖₂): the simulation would diverge; use at most {MAX_STEP_RATE / fastest:.3g} s", "dt")
    if sensor.rate * simulation.dt > 1.0:
        ss.fail(f"must be ≤ 1/simulation.dt = {1.0 / simulation.dt:g} Hz (one sample per simulation step at most), "
                f"got {sensor.rate:g}", "rate")
    ms = top.section("map", required=False)
    restarts, mean = ms.integer("restarts", 3), ms.choice("mean", ("zero", "constant"), "zero")
    map_grid, band = ms.integer("grid", 50, at_least=2), ms.number("band", 0.5, positive=True)
    hyper_bounds = _hyperparameter_bounds(ms.section("bounds", required=False))
    hyperparameters = None
    if ms.has("hyperparameters"):
        if ms.has("bounds"):
            ms.fail(f"cannot be combined with {ms.name('bounds')}", "hyperparameters")
        hs = ms.section("hyperparameters")
        hyperparameters = Hyperparameters(*(hs.number(key, positive=True) for key in HYPERPARAMETERS))
        hs.done()
    else:
        ms.raw("hyperparameters", None)
    input_noise = ms.choice("input_noise", INPUT_NOISES, "observed")
    ms.done()
    map_settings = MapSettings(restarts, mean, map_grid, band, hyper_bounds, hyperparameters, input_noise)
    dw = top.section("dwell", required=False)
    dwell_bound = dw.choice("bound", DWELL_BOUNDS, "sharp")
    dw.done()
    top.done()

    return Mission(
        name=mission_name, source=source, field=field_, gps=gps, path=path, A=A,
        disturbance=Disturbance(low, high, gbar), k1=k1, k2=k2, V_u=V_u, V_l=V_l, x0=x0, x_hat0=x_hat0,
        design=design_settings, sensor=sensor, simulation=simulation,
        map=map_settings, dwell_bound=dwell_bound, warnings=tuple(warnings), raw=copy.deepcopy(data),
    )
