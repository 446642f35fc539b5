"""Local east-north-up coordinates to WGS-84 latitude, longitude and height, exactly.

No local-tangent-plane (flat-earth) approximation: a point ``(e, n, u)`` metres from the origin
``(lat0, lon0, h0)`` is carried to Earth-centred, Earth-fixed coordinates (ECEF) by the rotation of
the origin's ENU frame, and back to geodetic coordinates by Bowring's fixed-point iteration on the
latitude, run until it no longer moves (under 1e-13 rad, a micrometre, after a few steps for any
point within 1000 km of the surface). ``u`` is height along the origin's ellipsoidal normal, so
a mission's z (metres up) becomes height above the ellipsoid: ``h0 + z`` at the origin, and
``h0 + z + d²/(2R)`` a distance d away (the Earth curves away below the plane: 0.08 m at 1 km).
"""

from __future__ import annotations

import math

import numpy as np

#: WGS-84 semi-major axis, m, and flattening (NIMA TR8350.2).
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)

#: Bowring iterations at most; each gains many digits, so this is never reached near the Earth.
MAX_ITERATIONS = 20


def geodetic_to_ecef(lat_deg, lon_deg, height) -> np.ndarray:
    """ECEF coordinates (m), shape (..., 3), of geodetic latitude and longitude (degrees) and
    ellipsoidal height (m): the closed form with the prime-vertical radius N = a/√(1 − e² sin²φ)."""
    phi, lam = np.radians(lat_deg), np.radians(lon_deg)
    N = WGS84_A / np.sqrt(1.0 - WGS84_E2 * np.sin(phi) ** 2)
    return np.stack([(N + height) * np.cos(phi) * np.cos(lam), (N + height) * np.cos(phi) * np.sin(lam),
                     (N * (1.0 - WGS84_E2) + height) * np.sin(phi)], axis=-1)


def ecef_to_geodetic(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Latitude and longitude (degrees) and ellipsoidal height (m) of ECEF points ``xyz`` (..., 3), m.

    Bowring's iteration ``φ ← atan2(z, p (1 − e² N/(N + h)))`` with ``h = p/cos φ − N``, from
    ``φ = atan2(z, p (1 − e²))``; points within 1 km of the Earth's axis are not supported (the
    longitude is undefined on it), which a survey near a pole would need.
    """
    xyz = np.asarray(xyz, float)
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    p = np.hypot(x, y)
    if np.any(p < 1e3):
        raise ValueError("a point lies within 1 km of the Earth's axis (a pole): its longitude is undefined")
    phi = np.arctan2(z, p * (1.0 - WGS84_E2))
    for _ in range(MAX_ITERATIONS):
        N = WGS84_A / np.sqrt(1.0 - WGS84_E2 * np.sin(phi) ** 2)
        h = p / np.cos(phi) - N
        new = np.arctan2(z, p * (1.0 - WGS84_E2 * N / (N + h)))
        done = np.max(np.abs(new - phi)) < 1e-13
        phi = new
        if done:
            break
    N = WGS84_A / np.sqrt(1.0 - WGS84_E2 * np.sin(phi) ** 2)
    return np.degrees(phi), np.degrees(np.arctan2(y, x)), p / np.cos(phi) - N


def enu_rotation(lat_deg: float, lon_deg: float) -> np.ndarray:
    """The rows are the unit east, north and up vectors of the origin in ECEF, shape (3, 3)."""
    phi, lam = math.radians(lat_deg), math.radians(lon_deg)
    return np.array([[-math.sin(lam), math.cos(lam), 0.0],
                     [-math.sin(phi) * math.cos(lam), -math.sin(phi) * math.sin(lam), math.cos(phi)],
                     [math.cos(phi) * math.cos(lam), math.cos(phi) * math.sin(lam), math.sin(phi)]])


def enu_to_geodetic(enu: np.ndarray, origin: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Latitude, longitude (degrees) and height (m) of points ``enu`` (..., 3) metres east, north
    and up of ``origin`` = (latitude °, longitude °, height m); exact (module docstring)."""
    lat0, lon0, h0 = origin
    ecef = geodetic_to_ecef(lat0, lon0, h0) + np.asarray(enu, float) @ enu_rotation(lat0, lon0)
    return ecef_to_geodetic(ecef)


def check_origin(origin) -> tuple[float, float, float]:
    """``origin`` as (latitude, longitude, height), or a ValueError naming what is wrong: latitude
    in (−89, 89) degrees (the east axis is undefined at a pole), longitude in [−180, 180] degrees,
    height within ±100 km."""
    try:
        lat, lon, alt = (float(v) for v in origin)
    except (TypeError, ValueError):
        shown = ",".join(origin) if isinstance(origin, list) and all(isinstance(v, str) for v in origin) else repr(origin)
        raise ValueError(f"must be [latitude °, longitude °, altitude m], got {shown}") from None
    if not all(math.isfinite(v) for v in (lat, lon, alt)):
        raise ValueError(f"must be finite, got {[lat, lon, alt]}")
    if not -89.0 < lat < 89.0:
        raise ValueError(f"latitude must lie in (−89, 89) degrees, got {lat:g}")
    if not -180.0 <= lon <= 180.0:
        raise ValueError(f"longitude must lie in [−180, 180] degrees, got {lon:g}")
    if not abs(alt) <= 1e5:
        raise ValueError(f"altitude must lie within ±100 km, got {alt:g} m")
    return lat, lon, alt
