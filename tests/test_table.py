"""The phase table of a solve and the rows of the counts tried (designer/planning/optimise/table.py):
the table against the NLP's own mission time, arcs and path points, and continuous in time,
position and V̄; the rows against counts made by hand."""

from types import SimpleNamespace

import numpy as np
import pytest

from designer.planning.optimise.search import _Search
from designer.planning.optimise.table import candidate_rows, phase_table
from factories import mission


def test_phase_table_is_the_solution_back_to_back():
    m = mission()
    a = _Search(m, None).count(4)
    phases = phase_table(m, a)
    assert [ph.kind for ph in phases] == ["A", "U1", "U2", "U3"] * 4
    assert phases[0].t0 == 0.0 and phases[0].V_start == m.V0
    assert phases[0].start == pytest.approx(m.x_hat0[: m.p])
    for before, after in zip(phases, phases[1:]):
        assert after.t0 == pytest.approx(before.t1, abs=1e-12)
        assert after.V_start == before.V_end
        assert np.allclose(after.start, before.end, atol=1e-9)
    assert phases[-1].t1 == pytest.approx(a.mission_time, rel=1e-9)  # the NLP's own objective term
    deltas = a.x[a.problem.variables["delta"]]
    for ph, d in zip([ph for ph in phases if ph.kind == "U2"], deltas):
        assert ph.arc_length == d
        assert np.allclose(ph.start, m.path.point(ph.arc_start), atol=1e-9)
        assert np.allclose(ph.end, m.path.point(ph.arc_start + d), atol=1e-9)


def test_candidate_rows_count_each_counts_solves():
    def solve(n, status, iterations):
        return SimpleNamespace(cycles=n, status=status, iterations=iterations, solve_time=0.5, build_time=0.25,
                               mission_time=10.0 * n)

    solves = [solve(3, "Solve_Succeeded", 7), solve(2, "Infeasible", 5), solve(3, "Solve_Succeeded", 4)]
    rows = candidate_rows({3: solves[2], 2: None}, solves)
    assert [r["cycles"] for r in rows] == [2, 3]
    assert rows[0] == {"cycles": 2, "feasible": False, "mission_time": None, "status": "Infeasible",
                       "iterations": 5, "solve_time": 0.5, "build_time": 0.25, "solves": 1}
    assert rows[1] == {"cycles": 3, "feasible": True, "mission_time": 30.0, "status": "Solve_Succeeded",
                       "iterations": 11, "solve_time": 1.0, "build_time": 0.5, "solves": 2}
