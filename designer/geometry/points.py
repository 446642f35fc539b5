"""Point helpers shared by the shapes: input checks, unit vectors, even samples, arc-length wrap."""

from __future__ import annotations

import math

import numpy as np

#: Relative tolerance (of a shape's size) under which two points count as the same point.
REL_TOL = 1e-12
#: Most vertices of a polygon and points of a polyline (a lawn mower's sweep included): the
#: simplicity and path-against-region tests compare pairs of segments.
MAX_VERTICES = 10_000


def as_points(points, dim: int, who: str) -> np.ndarray:
    """``points`` as a float array whose last axis has length ``dim``; ``who`` names the shape in the error."""
    x = np.asarray(points, float)
    if x.ndim == 0 or x.shape[-1] != dim:
        raise ValueError(f"{who}: points must have shape (..., {dim}), got {x.shape}")
    return x


def vector(values, who: str, name: str, dims=(2, 3)) -> tuple[float, ...]:
    """A finite coordinate tuple whose length is one of ``dims``; ``name`` is the field in the error."""
    try:
        v = np.asarray(values, float)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: {name} must be a sequence of numbers, got {values!r}") from None
    if v.ndim != 1 or len(v) not in dims:
        allowed = " or ".join(str(d) for d in dims)
        raise ValueError(f"{who}: {name} must have {allowed} coordinates, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{who}: {name} must be finite, got {tuple(v.tolist())}")
    return tuple(float(c) for c in v)


def point_array(values, who: str, name: str, dims=(2, 3)) -> np.ndarray:
    """An (m, p) finite array of points, p in ``dims``."""
    try:
        arr = np.asarray(values, float)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: {name} must be a sequence of equally long coordinate tuples") from None
    if arr.ndim != 2 or arr.shape[1] not in dims:
        allowed = " or ".join(str(d) for d in dims)
        raise ValueError(f"{who}: {name} must be points with {allowed} coordinates, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{who}: {name} must be finite")
    return arr


def chain(values, closed: bool, who: str, noun: str) -> np.ndarray:
    """The points of a polyline or spline, checked: enough of them, no two consecutive ones equal,
    and (closed) the last not repeating the first. Shape (k, p)."""
    pts = point_array(values, who, noun)
    need = 3 if closed else 2
    if len(pts) < need:
        raise ValueError(f"{who}: fewer than {need} {noun} (got {len(pts)})")
    if len(pts) > MAX_VERTICES:
        raise ValueError(f"{who}: {len(pts)} {noun}, more than designer allows ({MAX_VERTICES})")
    scale = max(1.0, float(np.max(np.ptp(pts, axis=0))))
    gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    for k in np.flatnonzero(gaps <= REL_TOL * scale):
        raise ValueError(f"{who}: {noun} {k} and {k + 1} coincide")
    if closed and np.linalg.norm(pts[-1] - pts[0]) <= REL_TOL * scale:
        raise ValueError(f"{who}: the last {noun[:-1]} repeats the first; list each once (closed=True joins them)")
    return pts


def as_tuples(arr: np.ndarray) -> tuple[tuple[float, ...], ...]:
    """The rows of a 2-D array as tuples of floats (how the frozen shapes store points)."""
    return tuple(tuple(float(c) for c in row) for row in arr)


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` normalised along its last axis (zero vectors stay zero)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0.0, n, 1.0)


def fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` nearly evenly spread unit vectors in R^3, shape (n, 3)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = np.pi * (3.0 - math.sqrt(5.0)) * k
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def perimeter_samples(vertices: np.ndarray, n: int) -> np.ndarray:
    """``n`` points evenly spaced along the closed polygon ``vertices`` (start at vertex 0, end excluded)."""
    closed = np.vstack([vertices, vertices[:1]])
    seg = np.diff(closed, axis=0)
    lens = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    s = np.linspace(0.0, cum[-1], n, endpoint=False)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(lens) - 1)
    return closed[k] + seg[k] * ((s - cum[k]) / lens[k])[:, None]


def check_count(n, who: str) -> int:
    """A number of samples, checked to be a positive integer."""
    if int(n) != n or n < 1:
        raise ValueError(f"{who}: the number of samples must be a positive integer, got {n!r}")
    return int(n)


def wrap_closed(s: np.ndarray, length: float) -> np.ndarray:
    """Arc length ``s`` wrapped into ``[0, length)`` for a closed path."""
    w = np.mod(s, length)
    return np.where(w >= length, 0.0, w)  # the modulo can round a tiny negative s up to the length
