"""The stall test of IPOPT solves (designer.planning.optimise.stall)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from designer.planning.optimise.stall import HOPELESS_FACTOR, HOPELESS_ITERATIONS, STALL_ITERATIONS, STALL_RTOL, Stall


def _feed(stall, f, g, x=None):
    """One iteration as IPOPT reports it: returns whether the callback asks to stop."""
    x = np.zeros(stall.nx) if x is None else x
    return stall.eval([x, f, np.asarray(g, float), np.zeros(stall.nx), np.zeros(stall.ng), np.zeros(0)])[0] == 1


def test_a_falling_objective_never_stalls():
    stall = Stall("s1", 1, 1, 1e-8)
    stall.arm(np.array([0.0]), np.array([1.0]))
    for k in range(200):
        assert not _feed(stall, 100.0 - 0.01 * k, [0.5])
    assert stall.best.f == pytest.approx(100.0 - 0.01 * 199) and stall.best.iteration == 199


def test_a_flat_objective_stops_on_the_best_feasible_iterate():
    stall = Stall("s2", 1, 1, 1e-8)
    stall.arm(np.array([0.0]), np.array([1.0]))
    for k in range(3 * STALL_ITERATIONS):
        feasible = k % 3 == 0  # the walk is mostly a little infeasible
        f = 50.0 - 1e-3 * STALL_RTOL * k  # moving far less than the margin
        if _feed(stall, f, [0.5 if feasible else 1.0 + 1e-6], x=np.array([float(k)])):
            break
    assert k == STALL_ITERATIONS  # as soon as the window is full
    assert stall.stopped and stall.best.x[0] == 18.0  # the last feasible iterate before the stop


def test_infeasible_iterates_are_never_the_answer():
    stall = Stall("s3", 1, 1, 1e-8)
    stall.arm(np.array([0.0]), np.array([1.0]))
    for _ in range(2 * STALL_ITERATIONS):
        assert not _feed(stall, 1.0, [2.0])  # flat, but no feasible iterate to return
    assert stall.best is None


def test_a_solve_that_makes_no_progress_towards_a_feasible_point_is_given_up():
    stall = Stall("s6", 1, 1, 1e-8)
    stall.arm(np.array([0.0]), np.array([1.0]))
    # The violation falls by 4× per iteration to its best at iteration 8, then wanders above half
    # of that best: the solve is given up a window after it.
    best = 0.25**8
    for k in range(1000):
        g = 1.0 + (0.25**k if k < 9 else best * (HOPELESS_FACTOR + 0.1 + abs(np.sin(k))))
        if _feed(stall, 1.0, [g]):
            break
    assert stall.hopeless and not stall.stopped and k == 8 + HOPELESS_ITERATIONS


def test_slow_progress_or_a_feasible_iterate_is_never_hopeless():
    stall = Stall("s7", 1, 1, 1e-8)
    stall.arm(np.array([0.0]), np.array([1.0]))
    # Halving the violation every 0.9 windows is progress, however slow.
    rate = HOPELESS_FACTOR ** (1.0 / (0.9 * HOPELESS_ITERATIONS))
    assert not any(_feed(stall, 1.0, [1.0 + rate**k]) for k in range(5 * HOPELESS_ITERATIONS))
    # Once a feasible iterate was seen, the solve is the stall test's alone.
    stall.arm(np.array([0.0]), np.array([1.0]))
    _feed(stall, 1.0 - 1e-3, [0.5])
    assert not any(_feed(stall, 1.0 - 1e-3 * k, [2.0]) for k in range(2, 3 * HOPELESS_ITERATIONS))
    assert not stall.hopeless


def test_elastic_solves_prefer_iterates_that_keep_the_relaxed_rows():
    # Row 0 is the relaxed one (strict bound 0, relaxed to -inf): an iterate below 0 is short.
    stall = Stall("s4", 1, 1, 1e-8)
    stall.arm(np.array([-np.inf]), np.array([1.0]), np.array([0.0]))
    _feed(stall, 10.0, [0.0], x=np.array([1.0]))  # covers
    _feed(stall, 5.0, [-1.0], x=np.array([2.0]))  # lower objective, but short
    assert stall.best.x[0] == 1.0 and stall.best.strict
    # A solve whose best falls short, however little, is never stopped: it may be about to cover.
    for shortfall in (1e-9 + 1e-8, 1e-3):
        stall.arm(np.array([-np.inf]), np.array([1.0]), np.array([0.0]))
        assert not any(_feed(stall, 3.0, [-shortfall]) for _ in range(2 * STALL_ITERATIONS))
        assert stall.best.shortfall == pytest.approx(shortfall)


def test_a_solve_that_converges_is_left_alone():
    # Rosenbrock with a constraint: IPOPT converges before any window of flat objective fills.
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    nlp = {"x": ca.vertcat(x, y), "f": (1 - x) ** 2 + 100 * (y - x**2) ** 2, "g": x + y}
    stall = Stall("s5", 2, 1, 1e-8)
    opts = {"ipopt": {"print_level": 0, "sb": "yes"}, "print_time": False}
    plain = ca.nlpsol("plain", "ipopt", nlp, opts)
    watched = ca.nlpsol("watched", "ipopt", nlp, {**opts, "iteration_callback": stall})
    stall.arm(np.array([-np.inf]), np.array([1.5]))
    a = plain(x0=[-1.2, 1.0], lbg=-np.inf, ubg=1.5)
    b = watched(x0=[-1.2, 1.0], lbg=-np.inf, ubg=1.5)
    assert watched.stats()["success"] and not stall.stopped
    assert np.allclose(np.array(a["x"]), np.array(b["x"]), atol=1e-12)
    assert len(stall.objective) == watched.stats()["iter_count"] + 1  # iteration 0 included
