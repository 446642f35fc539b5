"""The Clopper–Pearson bound (designer/prove/confidence.py) against its closed form for k = 0 and
against the binomial tail it inverts, computed independently (scipy.stats.binom and by hand)."""

from __future__ import annotations

import math
from argparse import ArgumentTypeError

import pytest
from scipy.stats import binom

from designer.prove.confidence import probability, runs_needed, upper_bound


def test_zero_failures_in_a_million_runs_give_three_in_a_million():
    assert upper_bound(0, 10**6, 0.95) == pytest.approx(3.0e-6, rel=2e-3)  # the 3.0·10⁻⁶


@pytest.mark.parametrize("n", [1, 2, 10, 200, 10**6])
@pytest.mark.parametrize("c", [0.5, 0.9, 0.95, 0.999])
def test_zero_failures_match_the_closed_form(n, c):
    assert upper_bound(0, n, c) == pytest.approx(1 - (1 - c) ** (1 / n), rel=1e-9)


@pytest.mark.parametrize("k, n, c", [(1, 10, 0.95), (3, 200, 0.95), (5, 1000, 0.99), (9, 10, 0.9), (50, 100, 0.8)])
def test_the_bound_inverts_the_binomial_tail(k, n, c):
    p = upper_bound(k, n, c)
    assert binom.cdf(k, n, p) == pytest.approx(1 - c, rel=1e-7)
    # ... and by hand, the sum of the binomial terms
    tail = sum(math.comb(n, i) * p**i * (1 - p) ** (n - i) for i in range(k + 1))
    assert tail == pytest.approx(1 - c, rel=1e-7)


def test_every_run_failed_bounds_nothing():
    assert upper_bound(7, 7) == 1.0


@pytest.mark.parametrize("target, c", [(1e-2, 0.95), (3e-6, 0.95), (0.5, 0.99)])
def test_runs_needed_is_the_fewest_that_reach_the_target(target, c):
    n = runs_needed(target, c)
    assert upper_bound(0, n, c) < target <= upper_bound(0, n - 1, c) if n > 1 else upper_bound(0, 1, c) < target


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.1, 1.5, float("nan"), float("inf"), "0.9"])
def test_a_confidence_or_target_outside_the_open_unit_interval_is_refused(bad):
    with pytest.raises(ValueError, match="must lie in \\(0, 1\\)"):
        upper_bound(0, 10, bad)
    with pytest.raises(ValueError, match="must lie in \\(0, 1\\)"):
        runs_needed(bad)


@pytest.mark.parametrize("k, n", [(-1, 10), (11, 10), (0, 0)])
def test_impossible_counts_are_refused(k, n):
    with pytest.raises(ValueError, match="0 ≤ failures ≤ runs"):
        upper_bound(k, n)


@pytest.mark.parametrize("text, value", [("0.95", 0.95), ("1e-6", 1e-6), ("0.999999", 0.999999)])
def test_a_probability_is_read_from_the_command_line(text, value):
    assert probability(text) == value


@pytest.mark.parametrize("text, message", [("0", "must lie in \\(0, 1\\), got 0"), ("1", "must lie in \\(0, 1\\), got 1"),
                                           ("1.0", "got 1.0"), ("-0.5", "got -0.5"), ("nan", "got nan"),
                                           ("inf", "got inf"), ("ninety", "must be a probability in \\(0, 1\\), got 'ninety'"),
                                           ("", "got ''")])
def test_a_probability_outside_the_open_unit_interval_is_refused_on_one_line(text, message):
    with pytest.raises(ArgumentTypeError, match=message):
        probability(text)
