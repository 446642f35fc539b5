"""The IPOPT options a mission may set (``design.solver_options``): an allow-list of options that
change only how IPOPT iterates — tolerances, limits, algorithm choices — each with its type and
range. Anything else is refused before any work, with the option's name: an option that writes a
file (``output_file`` empties the file it names), reads one (``option_file_name``) or loads a
library (``hsllib``) would let a mission file, or a tampered ``summary.json`` rerun by
``designer reproduce``, touch files outside its results folder; an unknown option or a wrongly
typed value would stop IPOPT with an internal error.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

INF = math.inf


@dataclass(frozen=True)
class Real:
    """A real option in ``(low, high)``; ``closed`` makes the lower end allowed (``[low, high)``);
    the upper end is allowed when finite."""

    low: float
    high: float = INF
    closed: bool = False

    def check(self, value) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"must be a number, got {type(value).__name__} {value!r}")
        value = float(value)
        above = value >= self.low if self.closed else value > self.low
        if not (math.isfinite(value) and above and value <= self.high):
            left = "[" if self.closed else "("
            right = ")" if self.high == INF else "]"
            raise ValueError(f"must be a finite number in {left}{self.low:g}, {self.high:g}{right}, got {value!r}")
        return value


@dataclass(frozen=True)
class Integer:
    """An integer option in ``[low, high]``."""

    low: int
    high: int

    def check(self, value) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not self.low <= value <= self.high:
            raise ValueError(f"must be an integer from {self.low} to {self.high}, got {value!r}")
        return value


@dataclass(frozen=True)
class Choice:
    """A string option taking one of ``values``; YAML's true/false read as IPOPT's yes/no."""

    values: tuple[str, ...]

    def check(self, value) -> str:
        if isinstance(value, bool) and set(self.values) == {"yes", "no"}:
            return "yes" if value else "no"
        if not isinstance(value, str) or value not in self.values:
            raise ValueError(f"must be one of {', '.join(self.values)}, got {value!r}")
        return value


YES_NO = Choice(("yes", "no"))
POSITIVE = Real(0.0)
NON_NEGATIVE = Real(0.0, closed=True)
#: Iteration counts: enough for any solve of ours (the default is 400), short of work without end.
ITERATIONS = Integer(0, 100_000)

#: The options a mission may set, by IPOPT's name (IPOPT 3.14 option reference, "Options").
ALLOWED = {
    "tol": POSITIVE, "max_iter": ITERATIONS, "max_wall_time": POSITIVE, "max_cpu_time": POSITIVE,
    "dual_inf_tol": POSITIVE, "constr_viol_tol": POSITIVE, "compl_inf_tol": POSITIVE,
    "acceptable_tol": POSITIVE, "acceptable_iter": ITERATIONS, "acceptable_dual_inf_tol": POSITIVE,
    "acceptable_constr_viol_tol": POSITIVE, "acceptable_compl_inf_tol": POSITIVE,
    "acceptable_obj_change_tol": NON_NEGATIVE, "diverging_iterates_tol": POSITIVE,
    "mu_strategy": Choice(("monotone", "adaptive")), "mu_oracle": Choice(("probing", "loqo", "quality-function")),
    "mu_init": POSITIVE, "mu_min": POSITIVE, "mu_max": POSITIVE, "mu_target": NON_NEGATIVE,
    "mu_linear_decrease_factor": Real(0.0, 1.0), "barrier_tol_factor": POSITIVE,
    "adaptive_mu_globalization": Choice(("kkt-error", "obj-constr-filter", "never-monotone-mode")),
    "bound_push": POSITIVE, "bound_frac": Real(0.0, 0.5), "bound_relax_factor": NON_NEGATIVE,
    "honor_original_bounds": YES_NO, "bound_mult_init_val": POSITIVE,
    "bound_mult_init_method": Choice(("constant", "mu-based")), "constr_mult_init_max": NON_NEGATIVE,
    "nlp_scaling_method": Choice(("none", "gradient-based")),  # equilibration needs HSL
    "nlp_scaling_max_gradient": POSITIVE, "fixed_variable_treatment": Choice(("make_parameter", "make_constraint", "relax_bounds")),
    "warm_start_init_point": YES_NO, "warm_start_bound_push": POSITIVE, "warm_start_bound_frac": Real(0.0, 0.5),
    "warm_start_mult_bound_push": POSITIVE, "hessian_approximation": Choice(("exact", "limited-memory")),
    "limited_memory_max_history": Integer(0, 1000), "line_search_method": Choice(("filter", "cg-penalty", "penalty")),
    "max_soc": Integer(0, 1000), "watchdog_shortened_iter_trigger": Integer(0, 1000),
    "mehrotra_algorithm": YES_NO, "expect_infeasible_problem": YES_NO,
    "check_derivatives_for_naninf": YES_NO, "recalc_y": YES_NO,
    # only MUMPS is built into IPOPT; the others are libraries loaded from files
    "linear_solver": Choice(("mumps",)), "print_level": Integer(0, 12), "sb": YES_NO,
}

#: Options refused for what they do (every other option outside :data:`ALLOWED` is "unknown").
REFUSED = {
    "output_file": "writes a file", "file_print_level": "writes a file", "file_append": "writes a file",
    "option_file_name": "reads a file", "hsllib": "loads a library from a file", "pardisolib": "loads a library from a file",
    "print_options_documentation": "prints IPOPT's whole manual", "derivative_test": "prints every derivative (slow)",
}


def allowed_hint(name: str) -> str:
    """``"allowed: …"``: the allowed names closest to ``name``, else the first few, and how many there are."""
    close = difflib.get_close_matches(name, ALLOWED, n=4, cutoff=0.6)
    shown = close or sorted(ALLOWED)[:6]
    return f"allowed: {', '.join(shown)} and {len(ALLOWED) - len(shown)} more (all listed in README.md, design.solver_options)"


def check_option(name, value):
    """The value of IPOPT option ``name`` as IPOPT takes it (a float, int or string).

    Raises
    ------
    ValueError
        One line saying what is wrong (the caller names the option), for an option outside :data:`ALLOWED` or a value
        of the wrong type or range.
    """
    if not isinstance(name, str):
        raise ValueError(f"option names must be strings, got {type(name).__name__} {name!r}")
    spec = ALLOWED.get(name)
    if spec is None:
        reason = REFUSED.get(name)
        what = f"not allowed ({reason})" if reason else "not an IPOPT option designer allows"
        raise ValueError(f"{what}; {allowed_hint(name)}")
    return spec.check(value)


def checked_options(options: dict) -> dict:
    """``options`` with every value checked by :func:`check_option`.

    Raises
    ------
    ValueError
        ``"solver_options.<name>: <what is wrong>"`` for the first option refused.
    """
    out = {}
    for name, value in options.items():
        try:
            out[name] = check_option(name, value)
        except ValueError as exc:
            raise ValueError(f"solver_options.{str(name)[:60]}: {exc}") from None
    return out
