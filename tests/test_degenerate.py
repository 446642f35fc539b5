"""Degenerate cycles (designer/planning/optimise/degenerate.py): which cycles of a solve are hops,
the start of fewer cycles built without them, and the message of a pinned count made only of such
solves. The search's use of them is tested in tests/test_search.py."""

from types import SimpleNamespace

import numpy as np
import pytest

from designer.planning.optimise.degenerate import MIN_ARC, degenerate_cycles, rebuilt, why_not
from designer.planning.optimise.guesses import Start
from factories import mission


def attempt(deltas, feasible=True, paper_problem=False):
    """A stand-in for a solve: a decision vector whose arcs δ are ``deltas`` (after 3 other entries)."""
    deltas = np.asarray(deltas, float)
    N = len(deltas)
    x = np.concatenate([[9.0, 9.0, 9.0], deltas])
    start = Start(np.tile([1.0, 2.0, 3.0, 4.0], (N, 1)) * np.arange(1, N + 1)[:, None], np.cumsum(deltas) - deltas,
                  deltas, np.zeros((N, 2)), np.ones((N, 2)), "")
    return SimpleNamespace(x=x, problem=SimpleNamespace(variables={"delta": slice(3, 3 + N)}), cycles=N,
                           feasible=feasible, paper_problem=paper_problem, as_start=lambda source: start)


def test_min_arc_is_a_millimetre():
    assert MIN_ARC == 1e-3


def test_degenerate_cycles_are_the_arcs_under_a_millimetre():
    a = attempt([4.97e-11, 63.0, 0.999e-3, 1.001e-3, 7.5])
    assert degenerate_cycles(a).tolist() == [0, 2]
    assert degenerate_cycles(attempt([1.0, 2.0])).size == 0


def test_rebuilt_drops_the_hops_and_keeps_the_other_cycles():
    a = attempt([4.97e-11, 63.0, 7.5, 1e-12])
    start = rebuilt(a)
    assert start.cycles == 2 and start.deltas.tolist() == [63.0, 7.5]
    assert start.durations[:, 0].tolist() == [2.0, 3.0]  # the rows of cycles 1 and 2, as they were
    assert "from 4 cycles, 2 degenerate dropped → 2" in start.source


@pytest.mark.parametrize("deltas", [[1.0, 2.0], [1e-11, 1e-12]])
def test_nothing_is_rebuilt_without_hops_or_with_only_hops(deltas):
    assert rebuilt(attempt(deltas)) is None


def test_a_pinned_count_of_hops_says_which_count_to_pin():
    m = mission()
    message = why_not(m, [attempt([1e-11, 3.0, 4.0]), attempt([2.0, 1e-10, 4.0])], 3)
    assert message == ("design.cycles: 3: every solve that covers the path leaves 1 cycle(s) with a U2 arc under 1 mm "
                       "(a hop that maps nothing); pin 2 cycles")


def test_the_count_to_pin_drops_the_fewest_hops_of_the_pinned_solves():
    # two solves of 5 cycles, with 2 and 3 hops: 5 − 2 = 3 cycles to pin (not 5 − 1)
    m = mission()
    message = why_not(m, [attempt([1e-11, 3.0, 1e-12, 4.0, 5.0]), attempt([1e-11, 1e-12, 1e-10, 4.0, 5.0])], 5)
    assert message.endswith("leaves 2 cycle(s) with a U2 arc under 1 mm (a hop that maps nothing); pin 3 cycles")


def _failed(deltas, violation):
    a = attempt(deltas)
    a.worst_violation, a.worst_group, a.status, a.short, a.coverage = violation, "dwell_u", "Infeasible", False, 0.0
    a.problem.units = {"dwell_u": "ln q"}
    return a


def test_a_pinned_count_with_one_hop_free_solve_is_not_blamed_on_hops():
    # one of the pinned count's feasible solves covers the path without a hop: the hops are not why,
    # so the message is the solve closest to feasible (designer.planning.optimise.solve.failure_message)
    m = mission()
    message = why_not(m, [_failed([1e-11, 3.0, 4.0], 0.5), _failed([2.0, 3.0, 4.0], 0.25)], 3)
    assert message.startswith("no feasible design with 3 cycles") and "violated by 0.25 (in ln q)" in message
    # the same when the hop-free solve is infeasible or solves the paper's problem: only the mission's
    # own feasible solves count as covering the path
    hop, other = _failed([1e-11, 3.0, 4.0], 0.5), _failed([2.0, 3.0, 4.0], 0.25)
    other.feasible = False
    assert why_not(m, [hop, other], 3).endswith("pin 2 cycles")
