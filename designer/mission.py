"""The mission: a YAML file read into frozen, validated dataclasses.

``load_mission(path)`` is the only way in. Every rule a mission must obey is checked on the way
(designer.readers, one reader per section; the GPS region and the path here), and a broken rule
raises :class:`MissionError` with a one-line message naming the file and the field::

    problems/x.yaml: gps.radius: must be > 0, got -1

A :class:`Mission` changes only through its checked methods: :meth:`Mission.replace` (the changed
file is checked again) and :meth:`Mission.on_survey_plane` (the 2-D view a 3-D mission's map takes).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from designer.dwell import initial_level, lipschitz_constant
from designer.errors import MissionError, kind as _kind, show as _show  # the shape readers' names for them
from designer.geometry import Box, Circle, Disk, HalfSpace, LawnMower, Polygon, Polyline, Spline, Union, segments_meet_region
from designer.limits import MAX_MEMBERS, MIN_PATH_LENGTH, folder_name
from designer.readers import (
    read_bounds, read_design, read_disturbance, read_dwell, read_dynamics, read_field, read_gains, read_initial,
    read_map, read_sensor, read_simulation,
)
from designer.safeyaml import read_file
from designer.scalarfield import Field
from designer.section import Section, number as _number  # likewise
from designer.settings import DesignSettings, Disturbance, MapSettings, Sensor, SimulationSettings

__all__ = ["Mission", "MissionError", "load_mission", "parse_mission"]

#: Region shapes a mission file may give for ``gps.shape``, and path shapes for ``path.shape``.
REGION_SHAPES = ("disk", "box", "polygon", "halfspace", "union")
PATH_SHAPES = ("circle", "polyline", "lawnmower", "spline")

#: Arc-length spacing of the samples with which a curved path (circle, spline) is checked to stay out
#: of the GPS region, m (polylines are checked exactly, segment against region).
PATH_CHECK_SPACING = 0.005
#: The most samples of that check (a very long curve is checked more coarsely).
PATH_CHECK_MAX = 400_000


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
        return lipschitz_constant(self.A)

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

    def on_survey_plane(self, z0: float, path: Any) -> "Mission":
        """This 3-D mission as its 2-D map sees it (designer.fieldmap.map_inputs): the field sliced on
        the plane ``z = z0`` (:meth:`Field.slice`, exact) and ``path``, the mission's path projected
        to x–y. Not a mission file (its region stays 3-D), so it has none to :meth:`replace` in.

        Raises
        ------
        ValueError
            Unless the mission is 3-D and ``path`` is a 2-D path as long as the mission's.
        """
        if self.p != 3 or path.dim != 2 or path.length != self.path.length:
            raise ValueError(f"{self.source}: the survey plane of a 3-D mission takes its path projected to x–y, "
                             f"got a {path.dim}-D path of {path.length:g} m for a {self.p}-D mission")
        return dataclasses.replace(self, field=self.field.slice(2, z0), path=path, raw=None)

    @property
    def V0(self) -> float:
        """Lyapunov function at t = 0: ``½‖x(0) − x̂(0)‖²`` (the reference starts at ``x̂(0)``)."""
        return initial_level(self.x0, self.x_hat0)


def load_mission(path: str | os.PathLike) -> Mission:
    """Read and validate a mission file.

    Raises
    ------
    MissionError
        With a one-line message ``"<file>: <field>: <what is wrong>"``.
    """
    path = Path(path)
    data = read_file(path)
    if not isinstance(data, dict):
        raise MissionError(f"{path}: must be a mapping of sections, got {_kind(data)}")
    return parse_mission(data, source=str(path), name=path.stem)


def parse_mission(data: dict, *, source: str = "<mission>", name: str = "mission") -> Mission:
    """Validate a mission given as the mapping read from YAML (see :func:`load_mission`).

    The sections are read in the file's order of dependence: the GPS region and the path fix the
    position dimension p, the initial state fixes n, and each later section is checked against
    what came before it.
    """
    top = Section(data, "", source)
    mission_name = _mission_name(top, name)
    gps, path = _gps_and_path(top)
    field_ = read_field(top.section("field"), gps.dim)
    ins = top.section("initial")
    x0, x_hat0 = read_initial(ins, gps)
    A = read_dynamics(top.section("dynamics"), len(x0))
    k1, k2 = read_gains(top.section("gains"), A)
    disturbance, warnings = read_disturbance(top.section("disturbance"), len(x0))
    V_u, V_l = read_bounds(top.section("bounds"))
    V0 = initial_level(x0, x_hat0)
    if V0 >= V_u:
        ins.fail(f"V(0) = ½‖x − x̂‖² = {V0:g} must be < bounds.V_u = {V_u:g}", "x_hat")
    design_settings = read_design(top.section("design"), gps, V_u)
    ss = top.section("sensor")
    sensor = read_sensor(ss)
    simulation = read_simulation(top.section("simulation"), A, k1, k2)
    if sensor.rate * simulation.dt > 1.0:
        ss.fail(f"must be ≤ 1/simulation.dt = {1.0 / simulation.dt:g} Hz (one sample per simulation step at most), "
                f"got {sensor.rate:g}", "rate")
    map_settings = read_map(top.section("map", required=False))
    dwell_bound = read_dwell(top.section("dwell", required=False))
    top.done()
    return Mission(
        name=mission_name, source=source, field=field_, gps=gps, path=path, A=A,
        disturbance=disturbance, k1=k1, k2=k2, V_u=V_u, V_l=V_l, x0=x0, x_hat0=x_hat0,
        design=design_settings, sensor=sensor, simulation=simulation,
        map=map_settings, dwell_bound=dwell_bound, warnings=warnings, raw=copy.deepcopy(data),
    )


def _mission_name(top: Section, default: str) -> str:
    """``name`` (default: the file's name), which names the results folder."""
    mission_name = top.raw("name", default)
    problem = folder_name(mission_name)
    if problem:
        top.fail(problem if "name" in top.data else f"{problem} (the file's name; set name: to a folder name)", "name")
    return mission_name


def _gps_and_path(top: Section):
    """``gps`` and ``path``: a region and a path of the same dimension p, the path at least
    :data:`~designer.limits.MIN_PATH_LENGTH` long and wholly outside the region (in X_u)."""
    gs = top.section("gps")
    gps = _region(gs)
    p = gps.dim
    ps = top.section("path")
    path = _path(ps)
    if path.dim != p:
        ps.fail(f"is {path.dim}-D but the GPS region is {p}-D")
    if not (math.isfinite(path.length) and path.length >= MIN_PATH_LENGTH):
        ps.fail(f"must be at least {MIN_PATH_LENGTH:g} m long, got {path.length:g} m")
    _check_outside(ps, gps, path)
    return gps, path


def _check_outside(ps: Section, gps, path) -> None:
    """Refuse a path that enters the GPS region: a polyline exactly, segment against region; a
    curve sampled every :data:`PATH_CHECK_SPACING` of arc (more coarsely past :data:`PATH_CHECK_MAX`)."""
    if isinstance(path, Polyline):
        pts = np.asarray(path.points, float)
        ends = np.vstack([pts[1:], pts[:1]]) if path.closed else pts[1:]
        meets = segments_meet_region(gps, pts[: len(ends)], ends)
        if meets.any():
            k = int(np.argmax(meets))
            ps.fail(f"enters the GPS region (its segment {k}, from {_point(pts[k])} to {_point(ends[k])}, meets it); "
                    "the path must lie in X_u")
    else:
        count = int(min(PATH_CHECK_MAX, max(2001, math.ceil(min(path.length / PATH_CHECK_SPACING, 1e12)) + 1)))
        clearance = float(np.min(gps.signed_distance(path.samples(count))))
        if not clearance > 0.0:
            ps.fail(f"enters the GPS region (comes {-clearance:.3g} m inside it); the path must lie in X_u")


def _point(p) -> str:
    return "(" + ", ".join(f"{c:.4g}" for c in p) + ")"


# --------------------------------------------------------------------------- shapes


def _geometry(section: "Section", build: Callable, key: str | None = None):
    """Build a geometry object; its ValueError becomes a MissionError naming the field."""
    try:
        return build()
    except (ValueError, TypeError, OverflowError) as exc:
        message = str(exc).split("\n")[0]
        section.fail(message, key)


def _point_list(section: "Section", key: str, dims: tuple[int, ...], at_least: int) -> list[tuple[float, ...]]:
    """A list of points (each a list of 2 or 3 numbers, all of the same length)."""
    value = section.raw(key)
    if not isinstance(value, list):
        section.fail(f"must be a list of points, got {_kind(value)}", key)
    if len(value) < at_least:
        section.fail(f"fewer than {at_least} points (got {len(value)})", key)
    points = []
    for i, item in enumerate(value):
        if not isinstance(item, list) or len(item) not in dims:
            allowed = " or ".join(str(d) for d in dims)
            section.fail(f"item {i}: must be a point of {allowed} numbers, got {_show(item)}", key)
        points.append(tuple(_number(v, lambda m, i=i: section.fail(f"item {i}: {m}", key)) for v in item))
    if len({len(pt) for pt in points}) != 1:
        section.fail("points must all have the same number of coordinates", key)
    return points


def _region(section: "Section"):
    """A GPS region from its section (``shape`` and the shape's keys); unions recurse."""
    shape = section.choice("shape", REGION_SHAPES)
    if shape == "disk":
        center = section.vector("center", None, [0.0, 0.0])
        if len(center) not in (2, 3):
            section.fail(f"must have 2 or 3 numbers, got {len(center)}", "center")
        region = Disk(center, section.number("radius", positive=True))
    elif shape == "box":
        lower, upper = section.vector("lower"), section.vector("upper")
        for key, v in (("lower", lower), ("upper", upper)):
            if len(v) not in (2, 3):
                section.fail(f"must have 2 or 3 numbers, got {len(v)}", key)
        if len(lower) != len(upper):
            section.fail(f"must have as many numbers as lower ({len(lower)}), got {len(upper)}", "upper")
        region = _geometry(section, lambda: Box(lower, upper), "upper")
    elif shape == "polygon":
        vertices = _point_list(section, "vertices", (2,), 3)
        region = _geometry(section, lambda: Polygon(vertices), "vertices")
    elif shape == "halfspace":
        normal = section.vector("normal")
        if len(normal) not in (2, 3):
            section.fail(f"must have 2 or 3 numbers, got {len(normal)}", "normal")
        offset = section.number("offset", 0.0)
        region = _geometry(section, lambda: HalfSpace(normal, offset), "normal")
    else:
        items = section.raw("regions")
        if not isinstance(items, list) or not items:
            section.fail(f"must be a non-empty list of region mappings, got {_kind(items)}", "regions")
        if len(items) > MAX_MEMBERS:
            section.fail(f"{len(items)} regions, more than designer allows ({MAX_MEMBERS})", "regions")
        members = []
        for i, item in enumerate(items):
            sub = section.at("regions", i, item)
            members.append(_region(sub))
        dims = {m.dim for m in members}
        if len(dims) != 1:
            section.fail(f"the regions have different dimensions {sorted(dims)}", "regions")
        region = _geometry(section, lambda: Union(tuple(members)), "regions")
    section.done()
    return region


def _path(section: "Section"):
    """A survey path from its section."""
    shape = section.choice("shape", PATH_SHAPES)
    if shape == "circle":
        center = section.vector("center", 2, [0.0, 0.0])
        path = Circle(center, section.number("radius", positive=True))
    elif shape in ("polyline", "spline"):
        closed = section.boolean("closed", False)
        key = "points" if shape == "polyline" else "waypoints"
        pts = _point_list(section, key, (2, 3), 3 if closed else 2)
        cls = Polyline if shape == "polyline" else Spline
        path = _geometry(section, lambda: cls(tuple(pts), closed=closed), key)
    else:
        spacing = section.number("spacing", positive=True)
        over = section.section("over")
        site = over.choice("shape", ("rectangle", "polygon"))
        if site == "rectangle":
            lower, upper = over.vector("lower", 2), over.vector("upper", 2)
            for i in range(2):
                if not lower[i] < upper[i]:
                    over.fail(f"item {i}: must exceed lower ({lower[i]:g}), got {upper[i]:g}", "upper")
            direction = section.choice("direction", ("x", "y"), "x")
            if section.has("angle"):
                section.fail("applies to a polygon site; a rectangle takes direction: x or y", "angle")
            over.done()
            build = lambda: LawnMower.over_rectangle(lower, upper, spacing, direction)  # noqa: E731
        else:
            vertices = _point_list(over, "vertices", (2,), 3)
            _geometry(over, lambda: Polygon(vertices), "vertices")
            angle = section.number("angle", 0.0)  # degrees, counter-clockwise from +x
            if section.has("direction"):
                section.fail("applies to a rectangle site; a polygon takes angle (degrees)", "direction")
            over.done()
            build = lambda: LawnMower.over_polygon(vertices, spacing, math.radians(angle))  # noqa: E731
        flat = _geometry(section, build, "spacing")
        if section.has("z"):
            z = section.number("z")
            pts = np.asarray(flat.points, float)
            path = Polyline(tuple(tuple(float(c) for c in row) + (z,) for row in pts), closed=False)
        else:
            section.raw("z", None)
            path = flat
    section.done()
    return path
