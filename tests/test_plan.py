"""The geometry plan of a cycle count (designer/planning/optimise/plan.py), against hand
computations on small missions: the kind, the equal arcs from the heuristic's start, and per
cycle the member left (and its face), the member returned to, the exit and cushion points."""

import math

import numpy as np
import pytest

from designer.geometry import union_members
from designer.planning.optimise.plan import plan
from factories import mission

DEPTH = 0.5  # m, the cushion depth of the hand-computed missions


def corridor(gps_west: dict, x=(-2.0, 0.05, 0.0), x_hat=(-2.0, 0.1, 0.0), **overrides):
    """A straight open path from (0, 0) to (10, 0) between a western GPS member ``gps_west`` and
    an eastern disk of radius 1 at (12, 0); the agent starts at ``x`` (estimate ``x_hat``), by
    default in the western member near (−2, 0)."""
    return mission(gps={"shape": "union", "regions": [gps_west, {"shape": "disk", "center": [12.0, 0.0], "radius": 1.0}]},
                   path={"shape": "polyline", "points": [[0.0, 0.0], [10.0, 0.0]], "closed": False},
                   initial__x=list(x), initial__x_hat=list(x_hat),
                   field__domain=[[-4.0, 14.0], [-3.0, 3.0]], bounds__V_u=0.04, design__cushion_depth=DEPTH, **overrides)


WEST_DISK = {"shape": "disk", "center": [-2.0, 0.0], "radius": 1.0}
WEST_BOX = {"shape": "box", "lower": [-3.0, -1.0], "upper": [-1.0, 1.0]}


def test_paper_disk_plan_by_hand():
    m = mission()
    N = 3
    geo = plan(m, N)
    assert geo.kind == "disk" and geo.cycles == N and not geo.reverse and geo.segments is None
    # The path is the circle of radius 2 about the origin; arcs start at the point nearest x̂(0).
    theta0 = math.atan2(0.3, 0.2)
    delta = 2 * math.pi * 2.0 / N
    assert geo.delta == pytest.approx(delta)
    assert np.allclose(geo.starts, [2.0 * theta0 + i * delta for i in range(N)])
    for i in range(N):
        a_start, a_end = theta0 + i * delta / 2.0, theta0 + (i + 1) * delta / 2.0
        # Exit: the unit circle's point nearest the arc's start (same direction from the centre).
        assert np.allclose(geo.exits[i], [math.cos(a_start), math.sin(a_start)])
        # Cushion: the default depth 2√V_u below the circle's point nearest the arc's end.
        depth = 2.0 * math.sqrt(m.V_u)
        assert np.allclose(geo.cushions[i], (1.0 - depth) * np.array([math.cos(a_end), math.sin(a_end)]))
    assert geo.exit_member == (0,) * N and geo.return_member == (0,) * N and geo.exit_face == (-1,) * N


def test_union_of_disks_leaves_where_the_agent_is_and_returns_to_the_nearest_member():
    m = corridor(WEST_DISK)
    geo = plan(m, 3)
    assert geo.kind == "free" and geo.cycles == 3 and not geo.reverse
    # Arcs of 10/3 m from the path's end nearer x̂(0), i.e. from (0, 0).
    assert geo.delta == pytest.approx(10.0 / 3.0)
    assert np.allclose(geo.starts, [0.0, 10.0 / 3.0, 20.0 / 3.0])
    # Arc ends at x = 3.33 (nearer the western disk: 4.33 m vs 7.67 m), 6.67 (nearer the eastern
    # one) and 10 (eastern): each cycle leaves from where the previous returned.
    assert geo.return_member == (0, 1, 1)
    assert geo.exit_member == (0, 0, 1)
    assert geo.exit_face == (-1, -1, -1)
    # Exits: the member's point nearest the arc's start; cushions DEPTH inside below the point
    # of the return member nearest the arc's end.
    assert np.allclose(geo.exits, [[-1.0, 0.0], [-1.0, 0.0], [11.0, 0.0]])
    assert np.allclose(geo.cushions, [[-1.0 - DEPTH, 0.0], [11.0 + DEPTH, 0.0], [11.0 + DEPTH, 0.0]])
    # Free plans on a polyline keep, per arc, the segment of each end (here the only segment).
    assert geo.segments is not None and len(geo.segments) == 3
    assert all(seg[0] == 0 and seg[2] == 0 for seg in geo.segments)


def test_returns_overrides_the_nearest_member():
    m = corridor(WEST_DISK)
    geo = plan(m, 3, returns=(1, 0, 1))
    assert geo.return_member == (1, 0, 1)
    assert geo.exit_member == (0, 1, 0)  # each cycle leaves the member the previous returned to
    assert np.allclose(geo.cushions, [[11.0 + DEPTH, 0.0], [-1.0 - DEPTH, 0.0], [11.0 + DEPTH, 0.0]])
    assert np.allclose(geo.exits[1], [11.0, 0.0]) and np.allclose(geo.exits[2], [-1.0, 0.0])


def test_a_box_member_is_left_through_the_face_nearest_the_exit():
    m = corridor(WEST_BOX)
    geo = plan(m, 3)
    assert geo.kind == "free"
    box = union_members(m.gps)[0]
    # As with the western disk, the arcs end nearer the box (4.33 m), then the disk (4.33 m) twice.
    assert geo.exit_member == (0, 0, 1) and geo.return_member == (0, 1, 1)
    # Both cycles leaving the box do so at its point nearest (0, 0) and (3.33, 0): (−1, 0), on the
    # face x ≤ −1, written −x ≥ 1; the disk has no faces.
    assert np.allclose(geo.exits[:2], [[-1.0, 0.0], [-1.0, 0.0]])
    for i in range(2):
        n, o = box.faces()[geo.exit_face[i]]
        assert np.allclose(n, [-1.0, 0.0]) and o == pytest.approx(1.0)
    assert geo.exit_face[2] == -1
    assert np.allclose(geo.cushions[0], [-1.0 - DEPTH, 0.0])


def test_open_path_swept_from_the_end_nearer_the_start():
    m = corridor(WEST_DISK, x=(12.0, 0.05, 0.0), x_hat=(12.0, 0.1, 0.0))
    geo = plan(m, 4)
    assert geo.reverse
    assert np.allclose(geo.starts, [7.5, 5.0, 2.5, 0.0])  # [s_i, s_i + δ] tiling from s = 10 down
    assert geo.exit_member[0] == 1 and np.allclose(geo.exits[0], [11.0, 0.0])


def test_fixed_plans_hold_the_heuristics_points():
    m = corridor(WEST_DISK, design__free_points=False)
    geo = plan(m, 3)
    assert geo.kind == "fixed" and geo.segments is None
    free = plan(corridor(WEST_DISK), 3)  # on these straight lines the heuristic's points are the free plan's
    assert np.allclose(geo.exits, free.exits) and np.allclose(geo.cushions, free.cushions)
    assert geo.starts == pytest.approx(free.starts)


def test_paper_disk_without_free_points_stays_a_disk_plan():
    assert plan(mission(design__free_points=False), 2).kind == "disk"
