"""GPS regions and measurement paths.

A region is the set ``X_a`` where the agent has GPS; a path is the arc-length parametrised curve
``x_d(s)`` in ``X_u`` along which it measures the field. Every function is vectorised over the
leading axes of its point arguments.

Regions (:class:`Disk`, :class:`Box`, :class:`Polygon`, :class:`HalfSpace`, :class:`Union`) share
one protocol:

    dim                          number of position components p (2 or 3)
    inradius                     depth of the deepest interior point, metres (``math.inf`` for a
                                 half-space)
    signed_distance(points)      (..., p) -> (...): exact Euclidean distance to the boundary,
                                 negative inside, positive outside
    contains(points)             (..., p) -> bool (...): the closed set
    closest_boundary_point(pts)  (..., p) -> (..., p): the nearest boundary point (eq. 27), for
                                 points inside or outside
    inward_normal(bpts)          (..., p) -> (..., p): unit normal into the region at boundary
                                 points (at a polygon or box corner: the normalised bisector of the
                                 faces' normals)
    deepest_point()              (p,): a point of maximal depth
    boundary_samples(n)          (n, p): points on the boundary, for plots and checks
    patch_outline()              (k, 2) outline for 2-D plots (a list of them for a union)
    casadi_depth(x)              CasADi expression of the depth (positive inside) at the columns of
                                 x, (p, k) -> (1, k), for ``depth >= d`` constraints (a non-convex
                                 polygon and a union raise NotImplementedError: use projections)
    meets_segments(a, b)         (k, p), (k, p) -> bool (k,): the closed segments meeting the region
    nlp_kind, faces()            how the NLP writes the region (designer.planning.optimise.plan)
    path_distances(path, depth)  distances between the path and the region (designer.planning.optimise.bounds)
    from_yaml(section)           the region of a mission-file mapping (classmethod)

Paths (:class:`Circle`, :class:`Polyline`, :class:`Spline`; :class:`LawnMower` builds polylines)
share another:

    dim, closed, length
    point(s), tangent(s), curvature(s)   s of any shape -> (..., p), (..., p), (...)
    closest_arclength(point)             float in [0, length) (closed) or [0, length] (open)
    samples(n)                           (n, p), evenly spaced in arc length, both ends included
                                         (a closed path repeats its start at the end)
    casadi_point(s), casadi_tangent(s)   CasADi expressions, s scalar or a (1, k) row -> (p, k)
    max_curvature(), arc_segments(...)   what the NLP needs of the path (designer.planning.optimise.plan)
    from_yaml(section)                   the path of a mission-file mapping (classmethod)

The defaults live in :class:`designer.geometry.shapes.Region` and ``Path``; the registry of YAML
names is the one line per kind at the end of this module. CasADi is imported only inside the
``casadi_*`` methods, when an NLP is built.

Arc length outside ``[0, length]`` wraps for a closed path and is clamped for an open one.
Constructors of the new shapes take coordinates in any sequence form, store them as tuples of
floats and raise ``ValueError`` naming the problem on invalid input (:class:`Disk` and
:class:`Circle` keep their fields as given and do not validate, as before).
"""

from designer.geometry.box import Box
from designer.geometry.circle import Circle
from designer.geometry.disk import CASADI_SQRT_EPS, Disk
from designer.geometry.fillet import RoundedPolyline
from designer.geometry.halfspace import HALFSPACE_DEEPEST_DEPTH, HalfSpace
from designer.geometry.lawnmower import LawnMower
from designer.geometry.points import MAX_VERTICES
from designer.geometry.polygon import Polygon
from designer.geometry.polyline import Polyline
from designer.geometry.shapes import PATHS, REGIONS, read_path, read_region, segments_meet_region
from designer.geometry.spline import Spline
from designer.geometry.union import MAX_MEMBERS, Union, union_members

# The registry: the YAML names of the shapes, in the order error messages list them.
REGIONS.update(disk=Disk, box=Box, polygon=Polygon, halfspace=HalfSpace, union=Union)
PATHS.update(circle=Circle, polyline=Polyline, lawnmower=LawnMower, spline=Spline)

__all__ = [
    "Box", "Circle", "Disk", "HalfSpace", "LawnMower", "Polygon", "Polyline", "RoundedPolyline", "Spline", "Union",
    "CASADI_SQRT_EPS", "HALFSPACE_DEEPEST_DEPTH", "MAX_MEMBERS", "MAX_VERTICES", "PATHS", "REGIONS",
    "read_path", "read_region", "segments_meet_region", "union_members",
]
