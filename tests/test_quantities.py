"""The mission's derived quantities (designer.mission.quantities) against closed forms, and the
one definition serving the mission, the file's check and the rates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from designer.mission.model import MissionError
from designer.mission.quantities import (
    initial_level, least_eigenvalue, level_of_position_error, lipschitz_constant, position_error_bound,
)
from designer.planning.dwell import rates
from factories import mission



def test_lipschitz_constant_is_the_largest_singular_value():
    # [[0, 2], [0, 0]] maps e2 to 2·e1: its norm is 2 though both eigenvalues are 0; a rotation has norm 1.
    assert lipschitz_constant(((0.0, 2.0), (0.0, 0.0))) == pytest.approx(2.0, rel=1e-15)
    c, s = math.cos(0.3), math.sin(0.3)
    assert lipschitz_constant(((3 * c, -3 * s), (3 * s, 3 * c))) == pytest.approx(3.0, rel=1e-14)


def test_least_eigenvalue_is_that_of_the_symmetric_part():
    # [[3, 10], [0, 3]] has eigenvalues 3, 3; its symmetric part [[3, 5], [5, 3]] has 3 ± 5.
    assert least_eigenvalue(((3.0, 10.0), (0.0, 3.0))) == pytest.approx(-2.0, rel=1e-14)
    assert least_eigenvalue(np.diag([4.0, 0.5, 2.0])) == 0.5


def test_initial_level_is_half_the_squared_distance():
    assert initial_level((0.1, 0.2, 0.0), (0.2, 0.3, math.pi / 6)) == pytest.approx(0.5 * (0.02 + (math.pi / 6) ** 2), rel=1e-14)
    assert initial_level((1.0, 2.0), (1.0, 2.0)) == 0.0


def test_one_definition_serves_the_mission_the_file_check_and_the_rates():
    m = mission(dynamics__A=[[0.2, 0.1, 0.0], [0.0, -0.3, 0.4], [0.0, 0.0, 0.1]], gains__k1=[[3, 1, 0], [0, 3, 0], [0, 0, 3]])
    assert m.L_f == lipschitz_constant(m.A) and m.V0 == initial_level(m.x0, m.x_hat0)
    r = rates(mission(dwell__bound="paper", gains__k1=[[3, 1, 0], [0, 3, 0], [0, 0, 3]]))
    L_f = lipschitz_constant(((0.5, 0, 0), (0, 0.5, 0), (0, 0, 0.5)))
    assert r.lambda_a == 2.0 * min(least_eigenvalue(((3, 1, 0), (0, 3, 0), (0, 0, 3))) - L_f, 3.0)
    # The file's check refuses k1 exactly when λ_min(k1) ≤ L_f, the same numbers as the rates.
    k1 = [[0.6, 0.4, 0], [0, 0.6, 0], [0, 0, 3]]  # symmetric part's λ_min = 0.6 − 0.2 = 0.4 < L_f = 0.5
    with pytest.raises(MissionError, match=f"λ_min\\(k1\\) = {least_eigenvalue(k1):g} must exceed L_f = ‖A‖₂ = 0.5"):
        mission(gains__k1=k1)


@pytest.mark.parametrize("V", [0.2025, 1e-4, 2.0, 0.0])
def test_position_error_bound_is_that_of_the_largest_e1_at_that_level(V):
    # all of V in e1 (e2 = 0): ½‖e1‖² = V gives ‖e1‖ = √(2V); any e2 ≠ 0 leaves less for e1
    e1 = np.array([3.0, -4.0, 12.0]) / 13.0 * math.sqrt(2.0 * V)
    assert position_error_bound(V) == pytest.approx(float(np.linalg.norm(e1)), rel=1e-14, abs=1e-300)
    assert initial_level(e1, np.zeros(3)) == pytest.approx(V, rel=1e-14, abs=1e-300)
    assert level_of_position_error(position_error_bound(V)) == pytest.approx(V, rel=1e-15, abs=1e-300)
    assert level_of_position_error(0.6) == 0.18
