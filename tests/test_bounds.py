"""The necessary bounds and the hopeless missions (designer.planning.optimise.bounds)."""

from __future__ import annotations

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
