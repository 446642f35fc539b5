"""The necessary bounds and the hopeless missions (designer.planning.optimise.bounds)."""

from __future__ import annotations

import math

import pytest

from designer.mission.model import load_mission
from designer.planning.optimise import optimised_design
from designer.planning.phases import InfeasibleDesign
from factories import ROOT


def test_a_path_too_far_for_v_max_is_hopeless():
    # problems/lawnmower_survey.yaml under eq. (24): 9.21 s outside GPS; its far sweep ends lie about
    # 21 m from the pad, so a stay there needs ≥ 15/8 · (2 · 21 + 2.83) / 9.21 ≈ 9.1 m/s.
    m = load_mission(ROOT / "problems" / "lawnmower_survey.yaml")
    slow = m.replace("dwell.bound", "paper").replace("design.v_max", 5.0)
    with pytest.raises(InfeasibleDesign, match=r"v_max 5 m/s cannot reach the path's farthest point \(2\d\.\d+ m .* needs at least 9\.\d+ m/s"):
        optimised_design(slow)


def test_free_junctions_count_the_round_trip_as_one_motion_from_rest_to_rest():
    from designer.planning.feasibility import trip_time
    from designer.planning.optimise.bounds import necessary_bounds, raise_if_hopeless
    from factories import mission

    m = mission(design__junctions="free", design__v_max=2.0)
    b = necessary_bounds(m)
    # The paper at 2 m/s: 1 m out and 1.9 m back; the longest arc one stay can hold is 2·dwell − 2.9 m.
    arc = b.dwell * 2.0 - 2.9
    assert b.least_cycles == math.ceil(m.path.length / arc) == 6
    assert necessary_bounds(mission(design__v_max=2.0)).least_cycles == 0  # rest: 15/8 · 2.9 m / 2 m/s > dwell
    # Under a_max the trip brakes at both ends.
    slow = mission(design__junctions="free", design__v_max=10.0, design__a_max=0.5)
    with pytest.raises(InfeasibleDesign, match="even without stopping at the path"):
        raise_if_hopeless(slow, necessary_bounds(slow), 100)
    assert trip_time(2.9, 10.0, 0.5) > necessary_bounds(slow).dwell
