"""A union of pairwise disjoint GPS regions, and the one way to list a region's members."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from designer.geometry.box import Box
from designer.geometry.disk import Disk
from designer.geometry.halfspace import HalfSpace
from designer.geometry.points import REL_TOL, as_points, as_tuples, check_count
from designer.geometry.polygon import Polygon
from designer.geometry.segments import segments_meet
from designer.geometry.shapes import Region, SectionReader, built, read_region

#: Most members of a union given in a mission file.
MAX_MEMBERS = 100


def union_members(region) -> list:
    """The simple regions making up ``region``: a union's members, nested unions flattened in
    order; any other region is its own one member."""
    if isinstance(region, Union):
        return [leaf for member in region.regions for leaf in union_members(member)]
    return [region]


def _as_polygon(region):
    if isinstance(region, Box) and region.dim == 2:
        return Polygon(as_tuples(region.corners()))
    return region


def _polygons_disjoint(pa: Polygon, pb: Polygon) -> bool:
    """Neither holds a vertex of the other and no two edges meet."""
    if np.any(pb.signed_distance(pa.ccw_vertices) <= 0.0) or np.any(pa.signed_distance(pb.ccw_vertices) <= 0.0):
        return False
    ea, eb = pa.ccw_vertices, pb.ccw_vertices
    a1, a2 = ea[:, None, :], np.roll(ea, -1, axis=0)[:, None, :]
    b1, b2 = eb[None, :, :], np.roll(eb, -1, axis=0)[None, :, :]
    tol = REL_TOL * max(pa.scale, pb.scale) ** 2
    return not bool(np.any(segments_meet(a1, a2, b1, b2, tol)))


def disjoint(a, b) -> bool:
    """Whether two closed regions are disjoint (exact for Disk, Box, Polygon, HalfSpace; sampling
    for anything else)."""
    if isinstance(b, HalfSpace) and not isinstance(a, HalfSpace):
        a, b = b, a
    if isinstance(a, HalfSpace):
        na = np.asarray(a.normal)
        if isinstance(b, HalfSpace):
            nb = np.asarray(b.normal)
            return bool(np.allclose(na, -nb, atol=1e-12) and a.offset + b.offset > 0.0)
        if isinstance(b, (Disk, Box, Polygon)):
            return b.support(na) < a.offset
    if isinstance(a, Disk) and isinstance(b, Disk):
        return float(np.linalg.norm(np.subtract(a.center, b.center))) > a.radius + b.radius
    if isinstance(b, Disk) and isinstance(a, (Box, Polygon)):
        a, b = b, a
    if isinstance(a, Disk) and isinstance(b, (Box, Polygon)):
        return float(b.signed_distance(np.asarray(a.center, float))) > a.radius
    if isinstance(a, Box) and isinstance(b, Box):
        return bool(np.any((np.asarray(a.upper) < b.lower) | (np.asarray(b.upper) < a.lower)))
    pa, pb = _as_polygon(a), _as_polygon(b)
    if isinstance(pa, Polygon) and isinstance(pb, Polygon):
        return _polygons_disjoint(pa, pb)
    # fallback for other region types: boundary samples and deepest points of each outside the other
    for r, s in ((a, b), (b, a)):
        pts = np.vstack([r.boundary_samples(2000), r.deepest_point()[None, :]])
        if np.any(s.signed_distance(pts) <= 0.0):
            return False
    return True


@dataclass(frozen=True)
class Union(Region):
    """Several GPS regions of the same dimension, which must be pairwise disjoint (checked: exactly
    for Disk, Box, Polygon, HalfSpace and nested unions of them; by boundary sampling otherwise).
    Touching members are rejected too.

    The signed distance is the least of the members' signed distances. For overlapping members
    that would be wrong inside the overlap (the boundary there is not the union's); for disjoint
    members it is exact everywhere: outside, the nearest member is the nearest point of the union;
    inside member k, the others lie beyond k's boundary, which is therefore the nearest.
    """

    regions: tuple

    def __post_init__(self):
        try:
            regions = tuple(self.regions)
        except TypeError:
            raise ValueError("union: regions must be a sequence of regions") from None
        if not regions:
            raise ValueError("union: no regions")
        for i, r in enumerate(regions):
            if not (hasattr(r, "signed_distance") and hasattr(r, "closest_boundary_point") and hasattr(r, "dim")):
                raise ValueError(f"union: member {i} ({type(r).__name__}) is not a region")
        dims = {r.dim for r in regions}
        if len(dims) != 1:
            raise ValueError(f"union: members have different dimensions {sorted(dims)}")
        flat = [(i, leaf) for i, r in enumerate(regions) for leaf in union_members(r)]
        for x in range(len(flat)):
            for y in range(x + 1, len(flat)):
                (i, a), (j, b) = flat[x], flat[y]
                if i == j:
                    continue  # the same nested union, already checked
                if not disjoint(a, b):
                    raise ValueError(f"union: regions {i} and {j} overlap or touch; members must be pairwise disjoint")
        object.__setattr__(self, "regions", regions)

    @classmethod
    def from_yaml(cls, section: SectionReader) -> "Union":
        """``regions``: a list of region mappings, each read by its own ``shape``."""
        items = section.raw("regions")
        if not isinstance(items, list) or not items:
            section.fail(f"must be a non-empty list of region mappings, got {section.describe(items)}", "regions")
        if len(items) > MAX_MEMBERS:
            section.fail(f"{len(items)} regions, more than designer allows ({MAX_MEMBERS})", "regions")
        members = [read_region(section.at("regions", i, item)) for i, item in enumerate(items)]
        dims = {m.dim for m in members}
        if len(dims) != 1:
            section.fail(f"the regions have different dimensions {sorted(dims)}", "regions")
        return built(section, lambda: cls(tuple(members)), "regions")

    @property
    def dim(self) -> int:
        return self.regions[0].dim

    @property
    def inradius(self) -> float:
        return max(float(r.inradius) for r in self.regions)

    def _all_sd(self, points) -> np.ndarray:
        x = as_points(points, self.dim, "union")
        return np.stack([r.signed_distance(x) for r in self.regions])

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """The least of the members' signed distances (exact for disjoint members), shape (...)."""
        return np.min(self._all_sd(points), axis=0)

    def contains(self, points: np.ndarray) -> np.ndarray:
        x = as_points(points, self.dim, "union")
        return np.any(np.stack([r.contains(x) for r in self.regions]), axis=0)

    def member(self, points: np.ndarray) -> np.ndarray:
        """Index of the nearest member (the containing one inside), int array of shape (...)."""
        return np.argmin(self._all_sd(points), axis=0)

    def _select(self, points, method: str) -> np.ndarray:
        x = as_points(points, self.dim, "union")
        k = self.member(x)
        per = np.stack([getattr(r, method)(x) for r in self.regions])  # (M, ..., p)
        return np.take_along_axis(per, k[None, ..., None], axis=0)[0]

    def closest_boundary_point(self, points: np.ndarray) -> np.ndarray:
        """That of the nearest member, shape (..., p)."""
        return self._select(points, "closest_boundary_point")

    def inward_normal(self, boundary_points: np.ndarray) -> np.ndarray:
        """That of the nearest member, shape (..., p)."""
        return self._select(boundary_points, "inward_normal")

    def deepest_point(self) -> np.ndarray:
        """The deepest point of the member with the largest inradius (the first on ties)."""
        k = int(np.argmax([float(r.inradius) for r in self.regions]))
        return self.regions[k].deepest_point()

    def boundary_samples(self, n: int) -> np.ndarray:
        """``n`` boundary points, shared out as evenly as possible among the members, in order."""
        n = check_count(n, "union")
        M = len(self.regions)
        counts = [n // M + (1 if i < n % M else 0) for i in range(M)]
        parts = [r.boundary_samples(c) for r, c in zip(self.regions, counts) if c > 0]
        return np.vstack(parts)

    def patch_outline(self) -> list:
        """One outline per member (nested unions flattened), a list of (k, 2) arrays."""
        out = []
        for r in self.regions:
            o = r.patch_outline()
            out.extend(o if isinstance(o, list) else [o])
        return out

    def meets_segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Member by member, (k,)."""
        return np.any([m.meets_segments(a, b) for m in self.regions], axis=0)

    def casadi_depth(self, x):
        raise NotImplementedError(
            "union: no casadi_depth (the depth is a max over members, a discrete choice); "
            "constrain with projections (closest_boundary_point / inward_normal) or a fixed member"
        )
