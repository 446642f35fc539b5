"""The mission as GeoJSON (RFC 7946), for a ground station or QGIS: the path flown, the user's
polyline where its corners were rounded, the GPS regions and the sampled reference.

GeoJSON positions are WGS-84 ``[longitude, latitude, height]``, so a geodetic origin is needed
(``export.origin`` or ``designer export --origin``); the mission's x, y, z are east, north and up
of it, converted exactly (designer.geometry.geodetic). Polygon rings are closed and
counter-clockwise (RFC 7946 §3.1.6). A 3-D GPS region is drawn as its footprint on the ground:
the convex hull of its boundary samples in x–y, at the origin's height.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from designer.geometry import RoundedPolyline, union_members
from designer.geometry.geodetic import enu_to_geodetic
from designer.planning.phases import Design

#: Most points of the path's line string (the path is sampled every 0.1 m up to this many).
MAX_PATH_POINTS = 20_001


def _positions(points: np.ndarray, origin) -> list:
    """``[lon, lat, height]`` of points (k, 2 or 3) east, north (and up) of ``origin``."""
    enu = np.zeros((len(points), 3))
    enu[:, : points.shape[1]] = points
    lat, lon, alt = enu_to_geodetic(enu, origin)
    return [[round(float(a), 9), round(float(b), 9), round(float(c), 4)] for a, b, c in zip(lon, lat, alt)]


def _ring(outline: np.ndarray) -> np.ndarray:
    """``outline`` (k, 2) as a closed counter-clockwise ring (k + 1, 2) (shoelace sign)."""
    x, y = outline[:, 0], outline[:, 1]
    if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0.0:
        outline = outline[::-1]
    return np.vstack([outline, outline[:1]])


def _footprint(member) -> np.ndarray:
    """A region member's outline in x–y, (k, 2): its own for a 2-D one, the hull of its boundary
    samples for a 3-D one."""
    if member.dim == 2:
        return np.asarray(member.patch_outline(), float)
    from scipy.spatial import ConvexHull

    pts = np.asarray(member.boundary_samples(4000), float)[:, :2]
    return pts[ConvexHull(pts).vertices]


def _line(name: str, points: np.ndarray, origin, **properties) -> dict:
    return {"type": "Feature", "properties": {"name": name, **properties},
            "geometry": {"type": "LineString", "coordinates": _positions(points, origin)}}


def mission_geojson(mission, design: Design, reference: np.ndarray, origin) -> dict:
    """The FeatureCollection of ``mission`` flown by ``design``.

    Parameters
    ----------
    reference : ndarray, shape (k, p), m, the sampled reference positions (the export's)
    origin : (latitude °, longitude °, height m) of the mission's (0, 0, 0)
    """
    path = mission.path
    n = int(min(MAX_PATH_POINTS, max(2, np.ceil(path.length / 0.1) + 1)))
    features = [_line("path flown", path.samples(n), origin, length_m=float(path.length))]
    if isinstance(path, RoundedPolyline):
        pts = np.asarray(path.polyline.points, float)
        if path.closed:
            pts = np.vstack([pts, pts[:1]])
        features.append(_line("polyline (as given)", pts, origin, length_m=float(path.polyline.length),
                              deviation_m=float(path.deviation)))
    for i, member in enumerate(union_members(mission.gps)):
        features.append({"type": "Feature", "properties": {"name": f"GPS region {i}"},
                         "geometry": {"type": "Polygon", "coordinates": [_positions(_ring(_footprint(member)), origin)]}})
    features.append(_line("reference", reference, origin, design=design.kind, mission_time_s=design.mission_time))
    return {"type": "FeatureCollection", "name": mission.name, "features": features}


def write_geojson(path: str | os.PathLike, collection: dict) -> Path:
    """Write ``collection`` at ``path`` (a new file: designer.report.export.write_file puts it in place
    by the results-folder rules), return the path."""
    path = Path(path)
    path.write_text(json.dumps(collection, indent=1) + "\n")
    return path
