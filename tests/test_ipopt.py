"""The allow-list of IPOPT options (designer.mission.ipopt): what a mission may set, and the one-line
refusals of everything that touches a file or a process, unknown names and wrong values."""

from __future__ import annotations

import math
import re

import casadi as ca
import pytest

from designer.mission.ipopt import ALLOWED, REFUSED, Choice, Integer, Real, check_option, checked_options


def _valid(spec):
    """A value inside ``spec``'s range (every choice of a Choice)."""
    if isinstance(spec, Real):
        return [spec.high if spec.high < 1 else 0.01]
    if isinstance(spec, Integer):
        return [min(spec.high, 5)]
    return list(spec.values)


def test_every_allowed_option_is_one_ipopt_takes():
    """IPOPT itself is the oracle: each allowed option at a value of its range solves a small problem."""
    x = ca.SX.sym("x")
    nlp = {"x": x, "f": (x - 1) ** 2, "g": x}
    for name, spec in ALLOWED.items():
        for value in _valid(spec):
            value = check_option(name, value)
            solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt": {name: value, "print_level": 0, "sb": "yes"}, "print_time": False})
            solver(x0=0.5, lbg=-10, ubg=10)
            assert solver.stats()["return_status"] != "Invalid_Option", (name, value)


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_options_that_touch_files_or_print_manuals_are_refused_with_their_reason(name):
    with pytest.raises(ValueError, match=rf"^not allowed \({re.escape(REFUSED[name])}\); allowed: .* more \(all listed in README.md"):
        check_option(name, "x")


@pytest.mark.parametrize("name, value, message", [
    ("no_such_option", 1, "not an IPOPT option designer allows; allowed: "),
    ("max_iters", 1, "allowed: max_iter"),  # the closest names first
    ("tol", "small", r"must be a number, got str 'small'"),
    ("tol", True, "must be a number, got bool"),
    ("tol", 0.0, r"must be a finite number in \(0, inf\), got 0.0"),
    ("tol", math.nan, "got nan"),
    ("tol", math.inf, "got inf"),
    ("bound_frac", 0.6, r"in \(0, 0.5\], got 0.6"),
    ("max_iter", 2.5, "must be an integer from 0 to 100000, got 2.5"),
    ("max_iter", 10**9, "got 1000000000"),
    ("max_iter", -1, "got -1"),
    ("mu_strategy", "fast", "must be one of monotone, adaptive, got 'fast'"),
    ("linear_solver", "ma27", "must be one of mumps, got 'ma27'"),
    ("mu_strategy", True, "got True"),
    (3, 1, "option names must be strings, got int 3"),
])
def test_wrong_names_and_values_say_what_is_wrong(name, value, message):
    with pytest.raises(ValueError, match=message):
        check_option(name, value)


def test_values_come_back_as_ipopt_takes_them():
    assert check_option("tol", 1) == 1.0 and isinstance(check_option("tol", 1), float)
    assert check_option("warm_start_init_point", True) == "yes"  # YAML 1.1 reads yes as true
    assert check_option("sb", False) == "no"
    assert check_option("acceptable_obj_change_tol", 0) == 0.0  # a closed lower end
    assert checked_options({"max_iter": 3, "mu_strategy": "monotone"}) == {"max_iter": 3, "mu_strategy": "monotone"}
    with pytest.raises(ValueError, match=r"^solver_options.output_file: not allowed \(writes a file\)"):
        checked_options({"max_iter": 3, "output_file": "report.tex"})


def test_choice_without_yes_no_refuses_booleans():
    assert Choice(("a", "b")).check("a") == "a"
    with pytest.raises(ValueError):
        Choice(("a", "b")).check(True)
