"""``design.objective: map``: the least predicted map uncertainty within a time budget, or the least
time that reaches a target std (docs/design.md §12).

The design problem is split in two. The inner problem is the time-optimal certified NLP of
``objective: time`` (designer.planning.optimise), unchanged: for a given path, speed bound and cycle
count it chooses the arcs per cycle, the exit levels and the points in X_a, with every dwell
constraint and the certificate exactly as before, so every candidate is certified as before. The outer
problem chooses a few scalars the NLP takes as given (:data:`designer.mission.settings.MAP_VARIABLES`):

    spacing  the lawn mower's line spacing, m (a lawnmower path)
    angle    its lines' angle, degrees (a polygon site), or direction x/y (a rectangle site)
    speed    a scale s ≤ 1 on design.v_max: slower flight takes more samples per metre, but each
             stay outside GPS lasts longer, so the certified error radius (the samples' input noise) grows
    cycles   cycles beyond the least-time count: more returns to GPS, smaller error radii, more time

and judges each candidate by the predicted posterior std of its map (designer.mapping.prediction,
with ``map.prior``), its mean or max over the map's grid of field.domain. The predicted std is a
piecewise-smooth function of these scalars at best (the sample count, the line count and the cycle
count jump), so the search is derivative-free: a coordinate search over small grids
(:class:`Grid`), the best candidate kept, repeated while it improves (at most :data:`PASSES` times
and :data:`MAX_EVALUATIONS` inner solves). The spacing and the angle are searched one at a time, the
others held; the speed and the extra cycles together, as one block, since both buy map quality with
time and trade against each other for it. Along both a candidate only takes longer, so the block
walks each count's speeds from the fastest until one breaks the budget (or, for a target, reaches
it: the slower ones take longer still), and stops at the count whose fastest speed does.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from designer.mapping.prediction import Prediction, predict_map
from designer.mission.errors import MissionError
from designer.mission.model import Mission, parse_mission
from designer.mission.settings import PATH_VARIABLES, MapObjective
from designer.planning.phases import InfeasibleDesign
from designer.progress import say

#: The speed scales on design.v_max the search tries, fastest first (1: the file's v_max).
SPEEDS = (1.0, 0.85, 0.7, 0.55, 0.4)
#: Cycles beyond the candidate's least-time count.
EXTRA_CYCLES = (0, 1, 2)
#: Line spacings tried, as multiples of map.prior's length scale (the file's spacing is tried too):
#: lines much closer than the length scale sample the same field twice, much farther leave gaps.
SPACING_FACTORS = (0.5, 0.75, 1.0, 1.5)
#: Line angles tried, degrees added to the file's (a polygon site; a rectangle's lines go along x or y).
ANGLE_STEPS = (0.0, 45.0, 90.0, 135.0)
#: The most inner solves (designs) one search makes, and the most passes over the variables.
MAX_EVALUATIONS = 24
PASSES = 3


@dataclass(frozen=True)
class Point:
    """One candidate of the outer search.

    spacing : float or None, m (None: the path is not a lawn mower, or its spacing is not varied)
    angle : float, degrees (a polygon site), "x" or "y" (a rectangle site's direction), or None
    speed : float, the scale on design.v_max, in (0, 1]
    extra : int, cycles beyond the least-time count of the same path and speed
    """

    spacing: float | None
    angle: float | str | None
    speed: float
    extra: int

    def describe(self) -> str:
        """``"spacing 0.8 m, angle 45°, speed ×0.85, cycles +1"`` (the parts the path has)."""
        parts = [] if self.spacing is None else [f"spacing {self.spacing:.4g} m"]
        if self.angle is not None:
            parts.append(f"direction {self.angle}" if isinstance(self.angle, str) else f"angle {self.angle:g}°")
        return ", ".join([*parts, f"speed ×{self.speed:g}", f"cycles +{self.extra}"])


@dataclass(frozen=True)
class Grid:
    """The values the search may give each variable (a variable not varied keeps its first value).

    spacing : tuple of float, m, or (None,); angle : tuple of degrees or directions, or (None,)
    speed : tuple of float in (0, 1], the first the file's (1.0); extra : tuple of int ≥ 0, the first 0
    """

    spacing: tuple
    angle: tuple
    speed: tuple[float, ...] = SPEEDS
    extra: tuple[int, ...] = EXTRA_CYCLES


@dataclass(frozen=True)
class Candidate:
    """One candidate evaluated: its design's mission time and predicted std, or why it has none.

    point : Point; mission_time : float, s (nan without a design); cycles : int (0 without)
    mean_std, max_std : float, field units, the predicted posterior std over the map's grid (nan without)
    failure : str or None, why the candidate has no design (its mission or its NLP refused)
    """

    point: Point
    mission_time: float
    cycles: int
    mean_std: float
    max_std: float
    failure: str | None = None

    def measure(self, which: str) -> float:
        """The predicted std ``which`` ("mean" or "max") judges by, field units."""
        return self.mean_std if which == "mean" else self.max_std

    def to_dict(self) -> dict:
        """The candidate as summary.json's ``map_objective`` lists it."""
        p = self.point
        return {"spacing": p.spacing, "angle": p.angle, "speed_scale": p.speed, "extra_cycles": p.extra,
                "cycles": self.cycles, "mission_time": self.mission_time, "mean_std": self.mean_std,
                "max_std": self.max_std, "failure": self.failure}


def rank(candidate: Candidate, objective: MapObjective) -> tuple:
    """The order of candidates, smaller better: first those that meet the objective's bound (the
    budget, or the target std), by the measure (then time) under a budget and by time (then the
    measure) for a target; then those that break it, by how far; last those without a design."""
    if candidate.failure is not None:
        return (2, 0.0, 0.0)
    t, value = candidate.mission_time, candidate.measure(objective.measure)
    if objective.time_budget is not None:
        return (0, value, t) if within(t, objective.time_budget) else (1, t - objective.time_budget, value)
    return (0, t, value) if value <= objective.target_std else (1, value - objective.target_std, t)


def within(mission_time: float, budget: float) -> bool:
    """Whether a mission of ``mission_time`` s keeps to the ``budget`` s (up to rounding, 1e-9 relative)."""
    return mission_time <= budget * (1.0 + 1e-9)


def meets(candidate: Candidate, objective: MapObjective) -> bool:
    """Whether ``candidate`` meets the objective's bound (the budget, or the target std)."""
    return rank(candidate, objective)[0] == 0


def start_point(mission: Mission) -> Point:
    """The file's own values: its lines (when a lawn mower), the full speed, the least-time count."""
    path = mission.raw.get("path", {})
    if path.get("shape") != "lawnmower":
        return Point(None, None, 1.0, 0)
    rectangle = path.get("over", {}).get("shape") == "rectangle"
    angle = path.get("direction", "x") if rectangle else float(path.get("angle", 0.0))
    return Point(float(path["spacing"]), angle, 1.0, 0)


def coverage_point(mission: Mission) -> Point | None:
    """The coverage baseline, which ignores localisation (issue 26): the lawn mower's lines at the
    spacing map.prior's length scale suggests, the file's angle, full speed, the least-time count
    (the NLP inserts the returns to GPS the dwell bound forces); None for a path with no lines."""
    start = start_point(mission)
    return None if start.spacing is None else replace(start, spacing=round(mission.map.prior.length_scale, 6))


def default_grid(mission: Mission) -> Grid:
    """The values :func:`map_design` tries: spacings around map.prior's length scale and the file's,
    the file's angle turned by :data:`ANGLE_STEPS` (a rectangle's two directions), :data:`SPEEDS`
    and :data:`EXTRA_CYCLES`; a variable the objective does not vary keeps the file's value."""
    vary, start = mission.design.map_objective.vary, start_point(mission)
    spacing, angle = (start.spacing,), (start.angle,)
    if "spacing" in vary:
        beta = mission.map.prior.length_scale
        spacing = tuple(sorted({start.spacing, *(round(f * beta, 6) for f in SPACING_FACTORS)}))
    if "angle" in vary:
        angle = ("x", "y") if isinstance(start.angle, str) else tuple((start.angle + a) % 180.0 for a in ANGLE_STEPS)
    return Grid(spacing, angle, SPEEDS if "speed" in vary else (1.0,), EXTRA_CYCLES if "cycles" in vary else (0,))


def variant(mission: Mission, point: Point, least_cycles: int | None = None) -> Mission:
    """``mission`` with the candidate's values, as the mission file whose time-optimal design is the
    candidate's: the lines, ``design.v_max`` scaled, ``design.cycles`` pinned to ``least_cycles +
    extra`` when extra > 0, and ``design.objective: time``. Checked as any file (MissionError)."""
    data = copy.deepcopy(mission.raw)
    path, design = data["path"], data["design"]
    if point.spacing is not None:
        path["spacing"] = point.spacing
    if isinstance(point.angle, str):
        path["direction"] = point.angle
    elif point.angle is not None:
        path["angle"] = point.angle
    design["v_max"] = mission.design.v_max * point.speed
    if point.extra:
        design["cycles"] = least_cycles + point.extra
    design["objective"] = "time"
    design.pop("map_objective", None)
    return parse_mission(data, source=mission.source, name=mission.name)


@dataclass(frozen=True)
class MapChoice:
    """The design ``objective: map`` chose, and how.

    given : Mission, as the file gives it (``objective: map``)
    assessment : designer.prove.assessment.Assessment of the chosen candidate: its mission is
        :func:`variant` of ``given`` (the chosen lines and speed, ``objective: time``), its design that
        mission's time-optimal certified design
    prediction : Prediction, the chosen design's predicted map (map.prior)
    chosen, time_optimal : Candidate, the choice and the file's own time-optimal design
    coverage : Candidate or None, the coverage baseline (:func:`coverage_point`; None without lines)
    candidates : tuple of Candidate, every candidate evaluated, in order
    """

    given: Mission
    assessment: object
    prediction: Prediction
    chosen: Candidate
    time_optimal: Candidate
    coverage: Candidate | None
    candidates: tuple[Candidate, ...]

    @property
    def objective(self) -> MapObjective:
        return self.given.design.map_objective

    def to_dict(self) -> dict:
        """The ``map_objective`` part of summary.json (designer/schemas/summary.schema.json)."""
        o = self.objective
        return {"measure": o.measure, "time_budget": o.time_budget, "target_std": o.target_std, "vary": list(o.vary),
                "chosen": self.chosen.to_dict(), "time_optimal": self.time_optimal.to_dict(),
                "coverage": self.coverage.to_dict() if self.coverage else None,
                "evaluations": len(self.candidates), "candidates": [c.to_dict() for c in self.candidates]}


def objective_line(s: dict) -> str:
    """The run table's line of ``objective: map``, from summary.json's ``map_objective``."""
    c, t0, which = s["chosen"], s["time_optimal"], s["measure"]
    goal = f"time budget {s['time_budget']:g} s" if s["time_budget"] is not None else f"target {which} std {s['target_std']:g}"
    point = Point(c["spacing"], c["angle"], c["speed_scale"], c["extra_cycles"]).describe()
    return (f"map ({goal}; {which} std over the domain): {point} → {c['mission_time']:.4g} s, mean/max std "
            f"{c['mean_std']:.3g}/{c['max_std']:.3g}; time-optimal {t0['mission_time']:.4g} s, "
            f"{t0['mean_std']:.3g}/{t0['max_std']:.3g}{_coverage_words(s['coverage'])} ({s['evaluations']} candidates)")


def _coverage_words(c: dict | None) -> str:
    """The coverage baseline's part of :func:`objective_line` (nothing without one)."""
    if c is None:
        return ""
    if c["failure"] is not None:
        return "; coverage baseline: no design"
    return f"; coverage baseline ({c['spacing']:.4g} m lines) {c['mission_time']:.4g} s, {c['mean_std']:.3g}/{c['max_std']:.3g}"


class _Search:
    """The candidates of one search: each evaluated once, at most ``most`` inner solves."""

    def __init__(self, mission: Mission, solve: Callable, most: int):
        self.mission, self.solve, self.most = mission, solve, most
        self.objective = mission.design.map_objective
        self.hyperparameters = mission.map.prior.as_hyperparameters()
        self.found: dict[Point, tuple[Candidate, object, Prediction | None]] = {}
        self.exhausted = False

    def evaluate(self, point: Point, bounded: bool = True) -> Candidate | None:
        """The candidate at ``point`` (None once the solves are spent, unless not ``bounded``)."""
        if point in self.found:
            return self.found[point][0]
        least = None
        if point.extra:
            base = self.evaluate(replace(point, extra=0), bounded)
            if base is None:
                return None
            if base.failure is not None:
                return self._keep(point, _failed(point, base.failure), None, None)
            least = base.cycles
            if least + point.extra > self.mission.design.max_cycles:
                why = f"{least + point.extra} cycles, more than design.max_cycles = {self.mission.design.max_cycles}"
                return self._keep(point, _failed(point, why), None, None)
        if bounded and len(self.found) >= self.most:
            self.exhausted = True
            return None
        try:
            assessment = self.solve(variant(self.mission, point, least))
        except (MissionError, InfeasibleDesign) as exc:
            return self._keep(point, _failed(point, str(exc)), None, None)
        design = assessment.design
        prediction = predict_map(assessment.mission, design, self.hyperparameters, certificate=assessment.certificate)
        candidate = Candidate(point, design.mission_time, design.cycles, float(np.mean(prediction.std)),
                              float(np.max(prediction.std)))
        return self._keep(point, candidate, assessment, prediction)

    def _keep(self, point, candidate, assessment, prediction) -> Candidate:
        self.found[point] = (candidate, assessment, prediction)
        if candidate.failure is not None:
            say(f"  map design: candidate {len(self.found)}: {point.describe()}: no design ({candidate.failure})")
        else:
            bound = "" if meets(candidate, self.objective) else (
                ", over the budget" if self.objective.time_budget is not None else ", above the target")
            say(f"  map design: candidate {len(self.found)}: {point.describe()}: {candidate.cycles} cycles, "
                f"{candidate.mission_time:.4g} s, std mean {candidate.mean_std:.4g} / max {candidate.max_std:.4g}{bound}")
        return candidate

    def better(self, best: Point, point: Point) -> Point:
        """Of two evaluated points, the one :func:`rank` puts first (``best`` on a tie)."""
        return point if rank(self.found[point][0], self.objective) < rank(self.found[best][0], self.objective) else best

    def line(self, incumbent: Point, variable: str, values: tuple) -> Point:
        """The best point along the path variable ``variable`` from ``incumbent`` (itself if none is better)."""
        best = incumbent
        for value in values:
            point = replace(incumbent, **{variable: value})
            if self.evaluate(point) is None:
                break
            best = self.better(best, point)
        return best

    def timing(self, incumbent: Point, speeds: tuple, extras: tuple) -> Point:
        """The best point over the speeds and extra cycles together, the lines held (``incumbent``'s).

        Both only make a mission longer, and trade against each other for the same time (slower
        flight or more returns), so they are searched as one block, not one after the other: per
        count, the speeds from the fastest until one :meth:`stops` (the slower ones take longer
        still), and the counts until their fastest speed stops."""
        best = incumbent
        for extra in extras:
            for k, speed in enumerate(speeds):
                point = replace(incumbent, speed=speed, extra=extra)
                candidate = self.evaluate(point)
                if candidate is None:
                    return best
                best = self.better(best, point)
                if candidate.failure is None and self._stops(candidate):
                    if k == 0:
                        return best
                    break
        return best

    def _stops(self, candidate: Candidate) -> bool:
        """Whether the later values of an ordered variable (each taking longer) cannot be better:
        this one breaks the budget, or already reaches the target."""
        if self.objective.time_budget is not None:
            return not within(candidate.mission_time, self.objective.time_budget)
        return meets(candidate, self.objective)


def _failed(point: Point, why: str) -> Candidate:
    return Candidate(point, math.nan, 0, math.nan, math.nan, why)


def map_design(mission: Mission, solve: Callable, *, grid: Grid | None = None, most: int = MAX_EVALUATIONS) -> MapChoice:
    """The design of ``mission`` (``design.objective: map``) that the outer search chooses (module docstring).

    Parameters
    ----------
    mission : Mission with ``design.map_objective`` and ``map.prior``
    solve : Mission → Assessment, the inner solve: the time-optimal design of a candidate's mission,
        assessed (designer.pipeline.assessed_design); InfeasibleDesign when it has none
    grid : the values tried (default :func:`default_grid`); most : the most inner solves

    Raises
    ------
    InfeasibleDesign
        When the file's own mission has no design, the budget is below its time-optimal design's
        mission time (the message says that least time), or no candidate reaches the target std.
    """
    objective = mission.design.map_objective
    grid = grid or default_grid(mission)
    search = _Search(mission, solve, most)
    start = start_point(mission)
    first = search.evaluate(start)
    if first.failure is not None:
        raise InfeasibleDesign(f"{first.failure} (design.objective: map starts from the file's own time-optimal design)")
    if objective.time_budget is not None and not within(first.mission_time, objective.time_budget):
        raise InfeasibleDesign(
            f"{mission.source}: design.map_objective.time_budget: {objective.time_budget:g} s is below the mission time of "
            f"the time-optimal design, {first.mission_time:.6g} s ({first.cycles} cycles), the least this mission takes: "
            f"raise it to at least {first.mission_time:.6g} s")
    incumbent = start
    speeds, extras = grid.speed, grid.extra
    for _ in range(PASSES):
        before = incumbent
        for variable in (v for v in PATH_VARIABLES if v in objective.vary):
            incumbent = search.line(incumbent, variable, getattr(grid, variable))
        incumbent = search.timing(incumbent, speeds, extras)
        if incumbent == before or search.exhausted:
            break
    if search.exhausted:
        say(f"  map design: {search.most} candidates evaluated, the most one search makes: the best of them is kept")
    chosen, assessment, prediction = search.found[incumbent]
    if not meets(chosen, objective):
        raise InfeasibleDesign(
            f"{mission.source}: design.map_objective.target_std: no candidate's {objective.measure} std reaches "
            f"{objective.target_std:g}; the least found is {chosen.measure(objective.measure):.4g} ({chosen.point.describe()}, "
            f"{chosen.mission_time:.4g} s): raise target_std, or vary more (design.map_objective.vary)")
    baseline = coverage_point(mission)
    coverage = None if baseline is None else search.evaluate(baseline, bounded=False)  # on the grid: seldom a new solve
    candidates = tuple(c for c, _, _ in search.found.values())
    return MapChoice(mission, assessment, prediction, chosen, first, coverage, candidates)
