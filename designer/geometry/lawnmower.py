"""Lawn-mower (boustrophedon) sweeps over a rectangle or a polygon, built as open polylines."""

from __future__ import annotations

import math

import numpy as np

from designer.geometry.box import Box
from designer.geometry.points import MAX_VERTICES, REL_TOL, as_tuples, vector
from designer.geometry.polygon import Polygon
from designer.geometry.polyline import Polyline
from designer.geometry.segments import cross2
from designer.geometry.shapes import SectionReader, built


def _line_offsets(extent: float, spacing: float) -> np.ndarray:
    """Offsets of the sweep lines across an ``extent`` (m), centred: ``⌈extent / spacing⌉`` lines."""
    lines = extent / spacing
    if not lines <= MAX_VERTICES // 2:
        raise ValueError(f"lawnmower: spacing {spacing:g} m gives {lines:.3g} sweep lines over {extent:g} m, "
                         f"more than designer allows ({MAX_VERTICES // 2}); raise spacing")
    n = max(1, math.ceil(lines - 1e-9))
    margin = (extent - (n - 1) * spacing) / 2.0
    return margin + spacing * np.arange(n)


def _check_spacing(spacing, width: float, height: float, across: float) -> float:
    """``spacing`` as a positive float no larger than the site's extent ``across`` the lines."""
    try:
        spacing = float(spacing)
    except (TypeError, ValueError):
        raise ValueError(f"lawnmower: spacing must be a number, got {spacing!r}") from None
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise ValueError(f"lawnmower: spacing must be > 0, got {spacing:g}")
    if spacing > across:
        raise ValueError(f"lawnmower: spacing {spacing:g} larger than the site ({width:g} × {height:g})")
    return spacing


def _sweep_lines(v: np.ndarray, spacing: float, scale: float) -> list:
    """Per sweep line (horizontal in the rotated frame of the vertices ``v``, ``spacing`` apart),
    its pieces inside the polygon, left to right: ``(x0, x1, edge0, edge1, y)``."""
    lo, hi = v.min(axis=0), v.max(axis=0)
    ext = hi - lo
    a, b = v, np.roll(v, -1, axis=0)
    lines = []
    for off in _line_offsets(ext[1], spacing):
        y = lo[1] + off
        straddle = ((a[:, 1] <= y) & (b[:, 1] > y)) | ((b[:, 1] <= y) & (a[:, 1] > y))
        idx = np.flatnonzero(straddle)
        xs = a[idx, 0] + (y - a[idx, 1]) * (b[idx, 0] - a[idx, 0]) / (b[idx, 1] - a[idx, 1])
        order = np.argsort(xs)
        xs, idx = xs[order], idx[order]
        lines.append(
            [
                (xs[j], xs[j + 1], int(idx[j]), int(idx[j + 1]), y)
                for j in range(0, len(xs) - 1, 2)
                if xs[j + 1] - xs[j] > 1e-9 * scale
            ]
        )
    if not any(lines):
        raise ValueError("lawnmower: no sweep line crosses the polygon")
    return lines


def _cell_order(lines: list, scale: float) -> list:
    """The pieces ``(start, end, start_edge, end_edge)`` in sweep order: cells (runs of pieces on
    consecutive lines that overlap along the lines) swept back and forth in turn, each next cell
    from the lowest line with unswept pieces, at the end nearest the current position."""
    pieces = []
    visited = [[False] * len(line) for line in lines]
    pos = None
    while True:
        k = next((i for i, line in enumerate(visited) if not all(line)), None)
        if k is None:
            return pieces
        choices = [(j, fwd) for j, done in enumerate(visited[k]) if not done for fwd in (True, False)]
        if pos is None:
            j, forward = choices[0]
        else:
            def start_of(c):
                x0, x1, _, _, y = lines[k][c[0]]
                return math.hypot((x0 if c[1] else x1) - pos[0], y - pos[1])

            j, forward = min(choices, key=start_of)
        while True:
            x0, x1, e0, e1, y = lines[k][j]
            visited[k][j] = True
            piece = ((x0, y), (x1, y), e0, e1) if forward else ((x1, y), (x0, y), e1, e0)
            pieces.append(piece)
            pos = piece[1]
            if k + 1 >= len(lines):
                break
            nxt = [
                i for i, (u0, u1, _, _, _) in enumerate(lines[k + 1])
                if not visited[k + 1][i] and min(u1, x1) - max(u0, x0) > 1e-9 * scale
            ]
            if not nxt:
                break
            k, j, forward = k + 1, nxt[0], not forward


def _inside_segment(local: Polygon, v: np.ndarray, p: np.ndarray, q: np.ndarray) -> bool:
    """Whether the straight segment p → q stays in the closed polygon ``local`` (vertices ``v``):
    every piece between its crossings with the edges has its midpoint inside."""
    a, b = v, np.roll(v, -1, axis=0)
    scale = local.scale
    d = q - p
    den = cross2(d[None, :], b - a)
    ok = np.abs(den) > REL_TOL * scale**2
    t = np.where(ok, cross2(a - p, b - a) / np.where(ok, den, 1.0), -1.0)
    u = np.where(ok, cross2(a - p, d[None, :]) / np.where(ok, den, 1.0), -1.0)
    hit = ok & (t > 0.0) & (t < 1.0) & (u >= 0.0) & (u <= 1.0)
    ts = np.concatenate([[0.0, 1.0], t[hit]])
    ts.sort()
    mids = p + ((ts[:-1] + ts[1:]) / 2.0)[:, None] * d
    return bool(np.all(local.signed_distance(mids) <= 1e-9 * scale))


def _boundary_walk(v: np.ndarray, p, ep: int, q, eq: int) -> list:
    """From ``p`` on edge ``ep`` to ``q`` on edge ``eq`` of the polygon ``v`` along its boundary,
    the shorter way round; the points after ``p``."""
    if ep == eq:
        return [q]
    E = len(v)
    fwd = [p] + [v[(ep + 1 + m) % E] for m in range((eq - ep) % E)] + [q]
    bwd = [p] + [v[(ep - m) % E] for m in range((ep - eq) % E)] + [q]
    length = lambda w: float(np.sum(np.linalg.norm(np.diff(np.array(w), axis=0), axis=1)))  # noqa: E731
    return (fwd if length(fwd) <= length(bwd) else bwd)[1:]


def _route(pieces: list, v: np.ndarray, local: Polygon) -> np.ndarray:
    """The pieces joined in order: straight where that stays in the polygon, else along its boundary."""
    route = [np.asarray(pieces[0][0], float), np.asarray(pieces[0][1], float)]
    for (_, end, _, e_end), (start, stop, e_start, _) in zip(pieces[:-1], pieces[1:]):
        p, q = np.asarray(end, float), np.asarray(start, float)
        if _inside_segment(local, v, p, q):
            route.append(q)
        else:
            route.extend(_boundary_walk(v, p, e_end, q, e_start))
        route.append(np.asarray(stop, float))
    return np.array(route)


class LawnMower:
    """Boustrophedon sweeps, built as open :class:`Polyline` objects by the two factories below
    (the class itself is not instantiated; its :meth:`from_yaml` reads a ``lawnmower`` path).

    Sweep lines are ``spacing`` apart; with ``H`` the extent across the lines there are
    ``n = ⌈H / spacing⌉`` of them, centred in the site (so each covers a strip ``spacing`` wide and
    the strips cover the site), joined end to end alternately, starting at the lowest line.
    ``spacing`` larger than ``H`` is rejected.
    """

    def __new__(cls, *args, **kwargs):
        raise TypeError("LawnMower is a factory: use LawnMower.over_rectangle(...) or LawnMower.over_polygon(...)")

    @staticmethod
    def over_rectangle(lower, upper, spacing: float, direction: str = "x") -> Polyline:
        """Sweep the rectangle ``lower ≤ x ≤ upper`` (2-D) with lines parallel to the x axis
        (``direction="x"``) or the y axis (``"y"``), each running the full width, the first from the
        ``lower`` side. Length ``n·W + (n − 1)·spacing`` (W the length of a line)."""
        box = Box(vector(lower, "lawnmower", "lower", dims=(2,)), vector(upper, "lawnmower", "upper", dims=(2,)))
        if direction not in ("x", "y"):
            raise ValueError(f'lawnmower: direction must be "x" or "y", got {direction!r}')
        along = 0 if direction == "x" else 1
        across = 1 - along
        lo, hi = np.asarray(box.lower), np.asarray(box.upper)
        ext = hi - lo
        spacing = _check_spacing(spacing, ext[0], ext[1], ext[across])
        pts = []
        for k, off in enumerate(_line_offsets(ext[across], spacing)):
            ends = (lo[along], hi[along]) if k % 2 == 0 else (hi[along], lo[along])
            for e in ends:
                q = np.empty(2)
                q[along], q[across] = e, lo[across] + off
                pts.append(q)
        return Polyline(as_tuples(np.array(pts)), closed=False)

    @staticmethod
    def over_polygon(vertices, spacing: float, angle: float = 0.0) -> Polyline:
        """Sweep a simple polygon with lines at ``angle`` (radians, counter-clockwise from +x),
        clipped to the polygon.

        A convex polygon gives one piece per line, swept alternately forwards and backwards. For a
        non-convex one a line can cross the polygon several times; the pieces are grouped into
        cells (runs of pieces on consecutive lines that overlap along the lines, taking the first
        overlapping piece where the polygon splits), each cell swept back and forth in turn, the
        next cell starting on the lowest line with unswept pieces, at the end nearest the current
        position. Consecutive pieces are joined by a straight segment where it stays in the
        polygon, otherwise along the polygon's boundary (the shorter way round), so the path always
        stays in the closed polygon; it is not the shortest such sweep. A sweep line that runs
        exactly along an edge parallel to it counts that edge as outside (the half-open crossing
        rule). The site size in the error message is the bounding box in the rotated frame
        (along × across the lines).
        """
        poly = Polygon(vertices)
        c, s_ = math.cos(angle), math.sin(angle)
        rot = np.array([[c, -s_], [s_, c]])  # rotated frame → world
        v = np.asarray(poly.vertices, float) @ rot  # world → rotated frame (rows)
        ext = v.max(axis=0) - v.min(axis=0)
        spacing = _check_spacing(spacing, ext[0], ext[1], ext[1])
        local = Polygon(as_tuples(v))
        scale = local.scale
        pieces = _cell_order(_sweep_lines(v, spacing, scale), scale)
        pts = _route(pieces, v, local) @ rot.T  # back to the world frame
        keep = [0]
        for i in range(1, len(pts)):
            if np.linalg.norm(pts[i] - pts[keep[-1]]) > 1e-9 * scale:
                keep.append(i)
        return Polyline(as_tuples(pts[keep]), closed=False)

    @classmethod
    def from_yaml(cls, section: SectionReader) -> Polyline:
        """``spacing`` (> 0), the site ``over`` (a rectangle with ``direction`` x or y, or a polygon
        with ``angle`` in degrees) and an optional height ``z`` that lifts the sweep into 3-D."""
        spacing = section.number("spacing", positive=True)
        over = section.section("over")
        site = over.choice("shape", ("rectangle", "polygon"))
        build = (_rectangle_reader if site == "rectangle" else _polygon_reader)(section, over, spacing)
        flat = built(section, build, "spacing")
        if not section.has("z"):
            section.raw("z", None)
            return flat
        z = section.number("z")
        pts = np.asarray(flat.points, float)
        return Polyline(tuple(tuple(float(c) for c in row) + (z,) for row in pts), closed=False)


def _rectangle_reader(section: SectionReader, over: SectionReader, spacing: float):
    """The sweep of a rectangle site, to be built (its keys read and checked now)."""
    lower, upper = over.vector("lower", 2), over.vector("upper", 2)
    for i in range(2):
        if not lower[i] < upper[i]:
            over.fail(f"item {i}: must exceed lower ({lower[i]:g}), got {upper[i]:g}", "upper")
    direction = section.choice("direction", ("x", "y"), "x")
    if section.has("angle"):
        section.fail("applies to a polygon site; a rectangle takes direction: x or y", "angle")
    over.done()
    return lambda: LawnMower.over_rectangle(lower, upper, spacing, direction)


def _polygon_reader(section: SectionReader, over: SectionReader, spacing: float):
    """The sweep of a polygon site, to be built (its keys read and checked now)."""
    vertices = over.points("vertices", (2,), 3)
    built(over, lambda: Polygon(vertices), "vertices")
    angle = section.number("angle", 0.0)  # degrees, counter-clockwise from +x
    if section.has("direction"):
        section.fail("applies to a rectangle site; a polygon takes angle (degrees)", "direction")
    over.done()
    return lambda: LawnMower.over_polygon(vertices, spacing, math.radians(angle))
