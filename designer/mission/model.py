"""The mission: a YAML file read into frozen, validated dataclasses.

``load_mission(path)`` is the only way in. Every rule a mission must obey is checked on the way
(designer.mission.readers, one reader per section; the GPS region and the path here), and a broken rule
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
from typing import Any

import numpy as np

from designer.mission.quantities import initial_level, lipschitz_constant, position_error_bound
from designer.mission.errors import MissionError, kind
from designer.geometry import PATHS, REGIONS, Polyline, read_path, read_region, segments_meet_region
from designer.geometry.fillet import RoundedPolyline, default_corner_radius
from designer.geometry.geodetic import check_origin
from designer.geometry.shapes import built
from designer.mission.limits import MIN_PATH_LENGTH, folder_name
from designer.mission.readers import (
    read_bounds, read_design, read_disturbance, read_dwell, read_dynamics, read_field, read_gains, read_initial,
    read_map, read_sensor, read_simulation, read_vehicle,
)
from designer.mission.safeyaml import read_file
from designer.mission.scalarfield import Field
from designer.mission.section import Section
from designer.mission.settings import DesignSettings, Disturbance, MapSettings, Sensor, SimulationSettings, Vehicle

__all__ = ["Mission", "MissionError", "load_mission", "parse_mission"]

#: Region shapes a mission file may give for ``gps.shape``, and path shapes for ``path.shape``
#: (the names of designer.geometry's registry).
REGION_SHAPES = tuple(REGIONS)
PATH_SHAPES = tuple(PATHS)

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
    path: Any  # the path flown: Circle, Polyline (also a lawn mower; RoundedPolyline with its corners rounded) or Spline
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
    export_origin: tuple[float, float, float] | None = None  # WGS-84 [lat °, lon °, alt m] of the mission's (0, 0, 0)
    vehicle: Vehicle | None = None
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
        """This 3-D mission as its 2-D map sees it (designer.mapping.fieldmap.map_inputs): the field sliced on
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
    def max_position_error(self) -> float:
        """``√(2·V_u)``, m: the bound on ``‖x − x̂‖`` while ``V ≤ V_u`` (``bounds.max_position_error``, when the
        file gives it instead of ``V_u``; designer.mission.quantities.position_error_bound)."""
        return position_error_bound(self.V_u)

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
        raise MissionError(f"{path}: must be a mapping of sections, got {kind(data)}")
    return parse_mission(data, source=str(path), name=path.stem)


def parse_mission(data: dict, *, source: str = "<mission>", name: str = "mission") -> Mission:
    """Validate a mission given as the mapping read from YAML (see :func:`load_mission`).

    The sections are read in the file's order of dependence: the GPS region and the path fix the
    position dimension p, the initial state fixes n, and each later section is checked against
    what came before it.
    """
    top = Section(data, "", source)
    mission_name = _mission_name(top, name)
    gps, path, ps, corner_radius = _gps_and_path(top)
    field_ = read_field(top.section("field"), gps.dim)
    ins = top.section("initial")
    x0, x_hat0 = read_initial(ins, gps)
    A = read_dynamics(top.section("dynamics"), len(x0))
    k1, k2 = read_gains(top.section("gains"), A)
    disturbance, warnings = read_disturbance(top.section("disturbance"), len(x0))
    V_u, V_l = read_bounds(top.section("bounds"))
    V0 = initial_level(x0, x_hat0)
    if V0 >= V_u:
        ins.fail(f"V(0) = ½‖x − x̂‖² = {V0:g} m², derived from initial.x and initial.x_hat, must be < bounds.V_u = "
                 f"{V_u:g} m²: start x_hat closer to x, or raise bounds.V_u (or bounds.max_position_error)", "x_hat")
    design_settings = read_design(top.section("design"), gps, V_u, ps.data.get("shape"))
    path = _flown_path(ps, gps, path, corner_radius, design_settings)
    ss = top.section("sensor")
    sensor = read_sensor(ss)
    simulation = read_simulation(top.section("simulation", required=False), A, k1, k2)
    if sensor.rate * simulation.dt > 1.0:
        ss.fail(f"must be ≤ 1/simulation.dt = {1.0 / simulation.dt:g} Hz (one sample per simulation step at most), "
                f"got {sensor.rate:g}", "rate")
    vehicle = read_vehicle(top.section("vehicle") if top.has("vehicle") else top.raw("vehicle", None), simulation)
    map_settings = read_map(top.section("map", required=False), design_settings.objective)
    dwell_bound = read_dwell(top.section("dwell", required=False))
    export_origin = _export_origin(top.section("export", required=False))
    top.done()
    return Mission(
        name=mission_name, source=source, field=field_, gps=gps, path=path, A=A,
        disturbance=disturbance, k1=k1, k2=k2, V_u=V_u, V_l=V_l, x0=x0, x_hat0=x_hat0,
        design=design_settings, sensor=sensor, simulation=simulation,
        map=map_settings, dwell_bound=dwell_bound, export_origin=export_origin, vehicle=vehicle,
        warnings=warnings, raw=copy.deepcopy(data),
    )


def _export_origin(es: Section) -> tuple[float, float, float] | None:
    """``export.origin``: the WGS-84 latitude and longitude (degrees) and height (m) of the
    mission's (0, 0, 0), whose x, y, z are then east, north and up (None when not given)."""
    origin = es.raw("origin", None)
    if origin is not None:
        origin = built(es, lambda: check_origin(origin), "origin")
    es.done()
    return origin


def _mission_name(top: Section, default: str) -> str:
    """``name`` (default: the file's name), which names the results folder."""
    mission_name = top.raw("name", default)
    problem = folder_name(mission_name)
    if problem:
        top.fail(problem if "name" in top.data else f"{problem} (the file's name; set name: to a folder name)", "name")
    return mission_name


def _gps_and_path(top: Section):
    """``gps`` and ``path``: a region and a path of the same dimension p, the path at least
    :data:`~designer.mission.limits.MIN_PATH_LENGTH` long and wholly outside the region (in X_u);
    also the path's reader and its ``corner_radius`` (None when not given), which
    :func:`_flown_path` applies once the design's limits are known."""
    gs = top.section("gps")
    gps = read_region(gs)
    p = gps.dim
    ps = top.section("path")
    corner_radius = ps.number("corner_radius", None, at_least=0.0) if ps.has("corner_radius") else ps.raw("corner_radius", None)
    path = read_path(ps)
    if corner_radius is not None and not isinstance(path, Polyline):
        ps.fail("applies to a path with corners (polyline, lawnmower); this path is smooth", "corner_radius")
    if path.dim != p:
        ps.fail(f"is {path.dim}-D but the GPS region is {p}-D")
    if not (math.isfinite(path.length) and path.length >= MIN_PATH_LENGTH):
        ps.fail(f"must be at least {MIN_PATH_LENGTH:g} m long, got {path.length:g} m")
    _check_outside(ps, gps, path)
    return gps, path, ps, corner_radius


def _flown_path(ps: Section, gps, path, corner_radius: float | None, design: DesignSettings):
    """The path the reference follows: a polyline's corners rounded by blends of ``corner_radius``
    (default ``v_max²/a_max`` when ``design.a_max`` is set; without it the corners stay sharp, the
    paper's ideal agent, unless a radius is given). A radius of 0 keeps them sharp, which no
    ``a_max`` allows. The rounded path is checked again to lie outside the GPS region."""
    if not isinstance(path, Polyline):
        return path
    if corner_radius is None:
        corner_radius = 0.0 if design.a_max is None else default_corner_radius(design.v_max, design.a_max)
    if corner_radius == 0.0:
        if design.a_max is not None:
            ps.fail(f"0 keeps the corners sharp, where the reference would need infinite acceleration; design.a_max "
                    f"{design.a_max:g} m/s² needs a radius > 0 (default v_max²/a_max = "
                    f"{default_corner_radius(design.v_max, design.a_max):.4g} m)", "corner_radius")
        return path
    rounded = built(ps, lambda: RoundedPolyline(path, corner_radius), "corner_radius")
    if not rounded.corners:
        return path
    _check_outside(ps, gps, rounded)
    return rounded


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
