"""What every region and every path offers, and the registry of their YAML names.

A shape class owns three things: reading itself from its mission-file mapping
(:meth:`Region.from_yaml`), its geometry, and its NLP form (the CasADi expressions and the facts
the optimiser's plan asks for). The registry :data:`REGIONS` / :data:`PATHS` maps the names a
mission file gives under ``shape:`` to the classes, in the order error messages list them; it is
filled in ``designer/geometry/__init__.py`` (one line per kind), so adding a shape is one module
and one name on that line.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, Callable, Protocol

import numpy as np

#: YAML name → region class, in the order error messages list them.
REGIONS: dict[str, type] = {}
#: YAML name → path class, likewise.
PATHS: dict[str, type] = {}


class SectionReader(Protocol):
    """What a shape's reader needs of the mission's reader of one mapping (designer.mission.model):
    typed reads by key that raise the one-line mission error naming the field; ``at`` gives the
    reader of one mapping of a list, ``points`` reads a list of points, ``describe`` names a YAML
    value's kind for messages ("a mapping", "a list", ...)."""

    source: str

    def name(self, key: str) -> str: ...
    def fail(self, message: str, key: str | None = None) -> None: ...
    def has(self, key: str) -> bool: ...
    def raw(self, key: str, default: Any = ...) -> Any: ...
    def section(self, key: str, required: bool = True) -> "SectionReader": ...
    def at(self, key: str, i: int, value: Any) -> "SectionReader": ...
    def number(self, key: str, default: Any = ..., *, positive: bool = False, at_least: float | None = None) -> float: ...
    def boolean(self, key: str, default: Any = ...) -> bool: ...
    def choice(self, key: str, options: tuple[str, ...], default: Any = ...) -> str: ...
    def vector(self, key: str, length: int | None = None, default: Any = ...) -> tuple[float, ...]: ...
    def points(self, key: str, dims: tuple[int, ...], at_least: int) -> list[tuple[float, ...]]: ...
    def describe(self, value: Any) -> str: ...
    def done(self) -> None: ...


def built(section: SectionReader, build: Callable, key: str | None = None):
    """``build()``, its ValueError (a shape's own check) turned into the section's error naming ``key``."""
    try:
        return build()
    except (ValueError, TypeError, OverflowError) as exc:
        section.fail(str(exc).split("\n")[0], key)


def read_region(section: SectionReader):
    """The GPS region of a mission-file mapping: its ``shape`` looked up in :data:`REGIONS`."""
    region = REGIONS[section.choice("shape", tuple(REGIONS))].from_yaml(section)
    section.done()
    return region


def read_path(section: SectionReader):
    """The survey path of a mission-file mapping: its ``shape`` looked up in :data:`PATHS`."""
    path = PATHS[section.choice("shape", tuple(PATHS))].from_yaml(section)
    section.done()
    return path


def read_through_points(cls, section: SectionReader, key: str):
    """A path class through the points listed under ``key``, open unless ``closed: true``."""
    closed = section.boolean("closed", False)
    pts = section.points(key, (2, 3), 3 if closed else 2)
    return built(section, lambda: cls(tuple(pts), closed=closed), key)


def segments_meet_region(region, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether each closed segment ``a[k] b[k]`` (arrays (k, p), metres) shares a point with the
    closed ``region`` (:meth:`Region.meets_segments`: exact up to rounding, no sampling)."""
    return region.meets_segments(np.asarray(a, float), np.asarray(b, float))


class Region(ABC):
    """A GPS region ``X_a``; see the package docstring for the protocol. Subclasses are frozen
    dataclasses; the methods here are the defaults of a shape with no closed forms."""

    @classmethod
    @abstractmethod
    def from_yaml(cls, section: SectionReader) -> "Region":
        """The region given by a mission-file mapping (its keys beside ``shape``)."""

    @abstractmethod
    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance to the boundary, metres: negative inside. (..., p) -> (...)."""

    def meets_segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each closed segment ``a[k] b[k]`` ((k, p) arrays, metres) meets the region, (k,)."""
        raise TypeError(f"no segment test for {type(self).__name__}")

    @property
    def nlp_kind(self) -> str:
        """How the NLP writes the region as one member: "disk" (2-D, the exit moves along its
        circle), "faces" (an intersection of half-planes, :meth:`faces`) or "other" (the NLP keeps
        the heuristic's points and arcs)."""
        return "other"

    def faces(self) -> list[tuple[np.ndarray, float]]:
        """Unit inward normals and offsets ``(n_k, o_k)`` with ``region = {x : n_k · x ≥ o_k}``."""
        raise TypeError(f"{type(self).__name__} is not an intersection of half-spaces")

    def path_distances(self, path, depth: float) -> tuple[float, float, float]:
        """``(d_out, d_back, d_far)``, metres: lower bounds on the distance from the region to the
        path and from its points ``depth`` deep to the path, and the largest distance of a path
        point from the region.

        From densely sampled path points, less half their arc spacing (the signed distance is
        1-Lipschitz along an arc-length parametrised path); ``d_back = d_out + depth`` (no point
        that deep lies nearer to the path).
        """
        k = int(min(200_000, max(4001, math.ceil(path.length / 0.002) + 1)))
        sd = self.signed_distance(path.samples(k))
        d_out = max(0.0, float(np.min(sd)) - 0.5 * path.length / (k - 1))
        d_far = max(0.0, float(np.max(sd)) - 0.5 * path.length / (k - 1))
        return d_out, d_out + depth, d_far


class Path(ABC):
    """A survey path ``x_d(s)`` parametrised by arc length; see the package docstring for the
    protocol. The methods here are the defaults of a smooth path."""

    @classmethod
    @abstractmethod
    def from_yaml(cls, section: SectionReader) -> "Path":
        """The path given by a mission-file mapping (its keys beside ``shape``)."""

    @abstractmethod
    def curvature(self, s: np.ndarray) -> np.ndarray:
        """Curvature at arc length ``s``, 1/metres, shape of ``s``."""

    def max_curvature(self) -> float:
        """Largest curvature of the path (sampled at 4001 points), 1/m."""
        return float(np.max(self.curvature(np.linspace(0.0, self.length, 4001))))

    def arc_segments(self, starts, deltas) -> tuple | None:
        """Per arc ``[s0, s0 + delta]``, the straight segments holding its ends (a polyline);
        None for a smooth path, whose NLP form is smooth as it is."""
        return None
