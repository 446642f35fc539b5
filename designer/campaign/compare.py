"""Heuristic against optimised design on one mission: times, speed limits, margins, simulated bounds.

``compare(mission)`` designs both kinds, validates each design from its phase table, simulates each
on the same seeds and reports, per design, the figures the project's claims are about.
``min_feasible_v_max(mission, kind)`` finds the slowest agent a design kind can still plan for:
by bisection on ``v_max`` for the heuristic, and for the optimised design by a secant on how much of
the path its elastic solve covers (designer.planning.optimise.coverage).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

from designer.campaign.weights import best_weights
from designer.escape import md
from designer.mapping.fieldmap import fit_map
from designer.mission.limits import LIMITS
from designer.mission.model import Mission
from designer.mission.settings import DESIGN_KINDS
from designer.pipeline import assessed_design, checked_run
from designer.planning.feasibility import necessary_bounds, optimiser_bounds
from designer.planning.heuristic import heuristic_design
from designer.planning.optimise import coverage
from designer.planning.phases import Design, InfeasibleDesign
from designer.progress import say, stage
from designer.prove.validation import run_summary, validate_design
from designer.simulation.loop import Run

def _with_v_max(mission: Mission, v_max: float) -> Mission:
    return mission.replace("design.v_max", float(v_max))


#: The relative width of the least-v_max bracket ``designer compare`` proves (:func:`least_v_max`).
COMPARE_TOL = 1e-2

#: Speeds without a design (each a solve that came out short or failed) after which ``designer
#: compare``'s least-v_max search of an optimised design stops: near the infeasibility edge each
#: costs a solve of ``max_cycles`` cycles to its end, and the bracket proved so far is reported.
HOPELESS_PROBES = 3


#: IPOPT's iteration limit for one solve of a least-v_max search, and for all the solves of one
#: speed (unless the mission sets its own limit per solve). A solve without a feasible point is
#: given up once its violation stops falling (designer.planning.optimise.stall); one that reaches
#: the limit, or the speed's budget, leaves its speed *undecided*, which the bracket says: it is
#: no proof that the speed has no design. A limit of 100 per solve used to call speeds infeasible
#: that a longer solve certifies: the least v_max of problems/paper_lagged.yaml at 100, 200 and 400
#: iterations was 6.386, 6.168 and 4.049 m/s (its 3 cycles at 6.01 m/s from the design of 10 m/s
#: converge, short, in 260 iterations, and 4 cycles then cover the path in 218).
SOLVE_ITERATIONS = 400
SPEED_ITERATIONS = 1000

#: The heuristic's tolerance in :func:`compare`: its speeds need no solve, so its bracket is narrowed further.
HEURISTIC_TOL = 1e-3


@dataclass(frozen=True)
class Bracket:
    """What a least-v_max search proved.

    feasible : float, m/s, the slowest speed with a feasible design found (NaN: none up to the limit)
    infeasible : float, m/s, the fastest speed below it where none was found (NaN: none probed; the
        necessary bound closed the bracket)
    necessary : float, m/s, the necessary bound (designer.planning.feasibility): no design below it
    probes : int, the speeds tested; warm : int, the counts solved from a neighbouring speed's design
    hopeless : bool, whether the search stopped at :data:`HOPELESS_PROBES` speeds without a design
        before the bracket was narrower than its tolerance
    undecided : int or None, None when ``infeasible`` is a speed whose solves ended without a
        design; else the IPOPT iterations spent there, where a solve reached its iteration limit
        (or a NaN) short of a design, or the speed's budget (:data:`SPEED_ITERATIONS`) ran out: more
        iterations, or another start, might find one
    """

    feasible: float
    infeasible: float
    necessary: float
    probes: int = 0
    warm: int = 0
    hopeless: bool = False
    undecided: int | None = None

    def line(self) -> str:
        """The bracket in words: "feasible at 2.41 m/s, no design found at 2.38 m/s; the necessary
        bound is 2.12 m/s" ("undecided at 2.38 m/s after 1000 iterations" when its solves ran out of iterations)."""
        if not math.isfinite(self.feasible):
            return f"no design found; the necessary bound is {self.necessary:.4g} m/s"
        if not math.isfinite(self.infeasible):
            below = "nothing tried below it"
        elif self.undecided is not None:
            below = f"undecided at {self.infeasible:.4g} m/s after {self.undecided} iterations"
        else:
            below = f"no design found at {self.infeasible:.4g} m/s"
        return f"feasible at {self.feasible:.4g} m/s, {below}; the necessary bound is {self.necessary:.4g} m/s"

    def row(self) -> dict:
        """The bracket's record in compare.json (NaN as None)."""
        def num(x):
            return x if math.isfinite(x) else None

        undecided = self.undecided is not None
        return {"feasible": num(self.feasible), "no_design_found": None if undecided else num(self.infeasible),
                "undecided": num(self.infeasible) if undecided else None, "undecided_iterations": self.undecided,
                "necessary": self.necessary, "probes": self.probes, "warm_starts": self.warm, "hopeless": self.hopeless}


def min_feasible_v_max(mission: Mission, kind: str, *, max_cycles: int = 100, tol: float = 1e-3) -> float:
    """Smallest ``v_max`` (m/s) for which ``kind`` yields a feasible design of ≤ ``max_cycles``
    cycles: the upper end of :func:`least_v_max`'s bracket, narrowed to ``tol`` without a bound
    on the speeds without a design.

    Raises
    ------
    InfeasibleDesign
        As :func:`least_v_max`.
    """
    return least_v_max(mission, kind, max_cycles=max_cycles, tol=tol, hopeless=None).feasible


def least_v_max(mission: Mission, kind: str, *, max_cycles: int = 100, tol: float = COMPARE_TOL,
                hopeless: int | None = HOPELESS_PROBES, start: Design | None = None) -> Bracket:
    """The bracket of the smallest ``v_max`` (m/s) at which ``kind`` yields a feasible design of ≤
    ``max_cycles`` cycles, every other setting as in ``mission``.

    The speed is bracketed between the necessary bounds (designer.planning.feasibility: no design is
    feasible below the round trip's with an arc of ``L / max_cycles``, nor below the farthest point's) and a feasible speed: the mission's own when ``start`` (a feasible design of
    it with ≤ ``max_cycles`` cycles) says so without a solve, else the mission's tested and doubled
    until feasible. The bracket is narrowed until it is narrower than ``tol`` relative to its upper
    end, or (optimised designs) until ``hopeless`` speeds came out without a design (None: no such
    bound). The heuristic's bracket is bisected. The optimised design's count is pinned at
    ``max_cycles`` (feasibility grows with the count: an extra cycle with an empty arc is always
    possible once one round trip is), and each speed's elastic solve says how much of the path
    that speed covers: the next speed is where the line through the two fastest short speeds
    reaches the path's length (or, from one, where its coverage scaled with the speed would),
    probed just above or below so the bracket closes around it; a bisection step wherever that
    falls outside the bracket. A speed is asked first at the count of the last feasible design,
    then (when that count comes out short) at the count its coverage per cycle asks for, and only
    then at ``max_cycles`` (a long solve); a feasible design of fewer cycles answers "≤
    max_cycles" too. Each solve starts from the design of the nearest feasible speed above (slowed
    to the new v_max) when it has the count asked, within the speed's iteration budget
    (:data:`SOLVE_ITERATIONS`, :data:`SPEED_ITERATIONS`); a speed whose solves ran out of it is
    *undecided*, not without a design, and closes the bracket as such (:attr:`Bracket.undecided`).
    Prints one progress line per step
    (designer.progress).

    Raises
    ------
    InfeasibleDesign
        When no speed up to 2¹⁰ times the mission's ``v_max`` (and within designer's limit on
        ``design.v_max``) is feasible (the limit is elsewhere: the dwell bounds, a_max or u_max).
    """
    if kind not in DESIGN_KINDS:
        raise ValueError(f"kind must be one of {', '.join(DESIGN_KINDS)}, got {kind!r}")
    step = _Speeds(mission, kind, max_cycles)
    hi, top = mission.design.v_max, min(mission.design.v_max * 2.0**10, LIMITS["design.v_max"][1])
    known = start is not None and start.feasible and start.cycles <= max_cycles
    if known:
        step.warm = start if kind == "optimised" else None
    below = math.nan  # the fastest speed the doubling found without a design
    while not (known or step(hi)):
        if hi >= top:
            raise InfeasibleDesign(f"{kind} design infeasible with ≤ {max_cycles} cycles for every v_max up to {hi:g} m/s")
        below, hi = hi, min(2.0 * hi, top)
    step.failures = 0  # the bound on speeds without a design holds inside the bracket
    bound = optimiser_bounds if kind == "optimised" else necessary_bounds
    if max_cycles <= LIMITS["design.max_cycles"][1]:
        necessary = bound(mission.replace("design.max_cycles", max_cycles)).v_max_least
    else:  # more cycles than a mission file may ask for: the bounds for any count
        b = bound(mission)
        necessary = max(b.v_max_any, b.v_max_far)
    lo, infeasible = min(necessary, hi), math.nan
    if below > lo:  # math.nan > lo is False
        lo = infeasible = below
    undecided = step.undecided.get(infeasible)
    last_feasible, bounded = True, hopeless is not None and kind == "optimised"
    while hi - lo > tol * hi:
        if bounded and step.failures >= hopeless:
            break
        x = step.estimate(lo, hi, tol, last_feasible) if kind == "optimised" else None
        x = 0.5 * (lo + hi) if x is None else x
        last_feasible = step(x)
        if last_feasible:
            hi = x
        else:  # an undecided speed closes the bracket too: the bracket says it was undecided
            lo = infeasible = x
            undecided = step.undecided.get(x)
    stopped = bounded and step.failures >= hopeless and hi - lo > tol * hi
    bracket = Bracket(hi, infeasible, necessary, step.probes, step.warm_starts, stopped, undecided)
    say(f"compare: {kind} least v_max: {bracket.line()}" + (f" (stopped after {hopeless} speeds without a design)" if stopped else ""))
    return bracket


def more_cycles(cycles: int, covered: float, length: float) -> int:
    """The count that would cover the path of ``length`` m at the coverage per cycle of ``cycles``
    cycles that covered ``covered`` m (one more cycle at least; a large number when none covered)."""
    if not covered > 0.0:
        return 2**62
    return max(cycles + 1, math.ceil(cycles * length / covered - 1e-9))


class _Speeds:
    """The feasibility test of one speed for :func:`least_v_max`, with what it learnt: the
    coverage of each short speed, the last covering design (the next solve's start), the speeds
    left undecided (v_max → IPOPT iterations spent there), and counts."""

    def __init__(self, mission: Mission, kind: str, max_cycles: int):
        self.mission, self.kind, self.max_cycles = mission, kind, max_cycles
        self.short: dict[float, float] = {}  # v_max → m of the path covered
        self.undecided: dict[float, int] = {}
        self.warm: Design | None = None
        self.probes = self.warm_starts = self.failures = 0
        self.spent, self.capped = 0, False  # of the speed being tested: iterations, a solve at its limit

    def __call__(self, v: float) -> bool:
        m = _with_v_max(self.mission, v)
        self.probes += 1
        self.spent, self.capped = 0, False
        if self.kind == "heuristic":
            design = heuristic_design(m)
            ok = design.feasible and design.cycles <= self.max_cycles
        else:
            design = None
            if self.warm is not None and self.warm.cycles < self.max_cycles:
                # The count the last feasible speed used (fewer cycles once its degenerate ones were
                # dropped): a design of it is one of ≤ max_cycles, and its solve, from that design, is small.
                k = self.warm.cycles
                design, covered = self._cover(m, k, first_only=True)  # from the design of k only: a "no" goes on up
                # When it comes out short, the count its coverage per cycle asks for: often enough,
                # and small beside max_cycles (when the bounds rule k out, max_cycles is asked at once:
                # its designs, slowed, are feasible starts far down, where a small count's are not).
                n = more_cycles(k, covered, self.mission.path.length)
                if design is None and n < self.max_cycles:
                    design, _ = self._cover(m, n)
            if design is None:
                design, covered = self._cover(m, self.max_cycles)
                if design is None and covered > 0.0:
                    self.short[v] = covered
            ok = design is not None
            if ok:
                self.warm = design
            elif self.capped:
                self.undecided[v] = self.spent
        self.failures += not ok
        verdict = ("feasible" if ok else f"undecided after {self.spent} iterations" if v in self.undecided
                   else "infeasible")
        say(f"compare: {self.kind} v_max {v:.6g} m/s {verdict} with ≤ {self.max_cycles} cycles"
            + (f" (covers {self.short[v]:.6g} of {self.mission.path.length:.6g} m)" if v in self.short else ""))
        return ok

    def _cover(self, m: Mission, cycles: int, first_only: bool = False) -> tuple[Design | None, float]:
        """designer.planning.optimise.coverage of ``cycles`` at ``m``'s speed, from the last feasible
        design, each solve capped at :data:`SOLVE_ITERATIONS` and at what is left of the speed's
        :data:`SPEED_ITERATIONS` (none left: undecided)."""
        own = dict(m.design.solver_options)
        if "max_iter" not in own:
            if self.spent >= SPEED_ITERATIONS:
                self.capped = True
                return None, 0.0
            m = m.replace("design.solver_options", {**own, "max_iter": min(SOLVE_ITERATIONS, SPEED_ITERATIONS - self.spent)})
        self.warm_starts += self.warm is not None and self.warm.cycles == cycles  # the start coverage takes first
        try:
            cover = coverage(m, cycles, self.warm, first_only=first_only)
        except InfeasibleDesign:
            return None, 0.0
        self.spent += cover.iterations
        self.capped |= cover.capped
        found = cover.design is not None and cover.design.feasible
        return (cover.design, cover.covered) if found else (None, cover.covered)

    def estimate(self, lo: float, hi: float, tol: float, last_feasible: bool) -> float | None:
        """The next speed to try inside (lo, hi), from the short speeds' coverage (None: bisect)."""
        length = self.mission.path.length
        known = sorted(self.short.items())[-2:]
        if len(known) == 2 and known[1][1] > known[0][1]:
            (v1, c1), (v2, c2) = known
            root = v2 + (length - c2) * (v2 - v1) / (c2 - c1)
        elif known and known[-1][1] > 0.0:
            root = known[-1][0] * length / known[-1][1]
        else:
            return None
        x = root + (-0.4 if last_feasible else 0.4) * tol * hi
        margin = 0.05 * (hi - lo)
        return x if lo + margin < x < hi - margin else None


def _variants(mission: Mission) -> list[tuple[str, Mission, str]]:
    """(label, mission, kind) of every design compared: the heuristic with the mission's weights and
    with the fastest weights of the simplex (designer.campaign.weights), the optimised design as the
    mission asks for it, — when that one is certified — the uncertified optimum beside it, so
    the price of the certificate shows, and the optimum under the other dwell bound (the sharp one
    of docs/design.md §2b against the paper's eq. 24), so what the bound buys shows. Below the necessary
    bounds (designer.planning.feasibility) no weights are tried: no design of any kind exists there."""
    rows = [("heuristic", mission, "heuristic")]
    try:
        if necessary_bounds(mission).problems(mission):  # no design of any kind at this v_max: no weights either
            raise InfeasibleDesign("below the necessary bounds")
        with stage("compare: the heuristic's best weights (every point of the simplex)"):
            weights, _ = best_weights(mission)
        rows.append(("heuristic_best", mission.replace("design.weights", list(weights)), "heuristic"))
    except InfeasibleDesign:
        pass  # no weights make the heuristic feasible: its own row says what v_max it needs
    rows.append(("optimised", mission, "optimised"))
    if mission.design.certified:
        rows.append(("optimised_uncertified", mission.replace("design.certified", False), "optimised"))
    other = "paper" if mission.dwell_bound == "sharp" else "sharp"
    rows.append((f"optimised_{other}_bound", mission.replace("dwell.bound", other), "optimised"))
    return rows


def _least_v_max(mission: Mission, kind: str, max_cycles: int, tol: float, start: Design | None = None) -> Bracket:
    """:func:`least_v_max` (the heuristic's to :data:`HEURISTIC_TOL` at most), a bracket of NaNs but
    the necessary bound when no speed is feasible."""
    try:
        return least_v_max(mission, kind, max_cycles=max_cycles, tol=min(tol, HEURISTIC_TOL) if kind == "heuristic" else tol,
                           start=start)
    except InfeasibleDesign:
        bound = optimiser_bounds if kind == "optimised" else necessary_bounds
        b = bound(mission.replace("design.max_cycles", min(max_cycles, LIMITS["design.max_cycles"][1])))
        return Bracket(math.nan, math.nan, b.v_max_least)


def _map_metrics(mission: Mission, design: Design, run: Run) -> dict:
    fmap = fit_map(mission, run.measurements[0])
    return {name: {"nrmse": m.metrics.nrmse, "nrmse_band": m.metrics.nrmse_band} for name, m in fmap.models.items()}


def compare(
    mission: Mission,
    *,
    seeds: Sequence[int] = (0, 1, 2),
    max_cycles: int = 100,
    tol: float = COMPARE_TOL,
    map_metrics: Callable[[Mission, Design, Run], dict] | None = _map_metrics,
) -> dict:
    """Design, validate, simulate and map every compared design of ``mission`` on the same seeds.

    Parameters
    ----------
    seeds : the disturbance seeds, the same for every design
    max_cycles, tol : passed to :func:`least_v_max` (with its bound on speeds without a design)
    map_metrics : ``(mission, design, run) -> dict`` stored under "map" (default: nRMSE on the grid
        and on the band of the GP map of the first seed's run); None skips the map

    Returns
    -------
    dict, one entry per design ("heuristic", "heuristic_best" — the heuristic with the fastest
    weights of the simplex, when some are feasible —, "optimised", and "optimised_uncertified" when
    the mission certifies), each with mission_time (s), cycles, peak_speed (m/s), min_feasible_v_max
    (m/s, the upper end of the bracket proved), least_v_max (:meth:`Bracket.row`), worst_V_ratio (max V/V_u after the first exit over the seeds), dwell_a_margin and
    dwell_u_margin (s, from validate_design), certified_margin, passed (all design and run checks),
    failed_checks (names, with the seed for run checks), "weights" (heuristic rows), and "map"; plus "ratio" (optimised /
    heuristic mission time) when both exist. A design that cannot be made at the mission's v_max
    has "error" instead, with the least v_max at which it could ("min_feasible_v_max"). The
    heuristic with the best weights is the heuristic's row again when those are the mission's own.
    Progress on stderr (designer.progress): a line per design and stage, and while one is silent.
    """
    out: dict = {"seeds": list(seeds), "max_cycles": max_cycles}
    for label, m, kind in _variants(mission):
        if label == "heuristic_best" and m.design.weights == mission.design.weights and "heuristic" in out:
            out[label] = dict(out["heuristic"])  # the same design, runs and map: computed once
            continue
        with stage(f"compare: {label} design and its least v_max"):
            try:
                assessment = assessed_design(m, kind, certify_any=True)
            except InfeasibleDesign as exc:
                # It cannot fly the mission at its v_max: say so, and what v_max it would need.
                least = _least_v_max(m, kind, max_cycles, tol)
                out[label] = {"kind": kind, "error": str(exc), "passed": False, "min_feasible_v_max": least.feasible,
                              "least_v_max": least.row()}
                continue
            # design.objective: map's choice flies a mission of its own (its lines, its speed): judged on it
            m, d = assessment.mission, assessment.design
            least = _least_v_max(m, kind, max_cycles, tol, d)
        checks = {c.name: c for c in validate_design(m, d, assessment.certificate)}
        failed = [name for name, c in checks.items() if not c.passed]
        with stage(f"compare: {label} simulated on {len(seeds)} seeds"):
            run, run_checks = checked_run(assessment, seeds)
        for seed, mine in zip(run.seeds, run_checks):
            failed += [f"{c.name}[seed {seed}]" for c in mine if not c.passed]
        levels = assessment.exit_levels
        entry = {
            "kind": kind,
            "certified_accounting": d.certified,
            "mission_time": d.mission_time,
            "cycles": d.cycles,
            "peak_speed": d.peak_speed,
            "min_feasible_v_max": least.feasible,
            "least_v_max": least.row(),
            "worst_V_ratio": max(run_summary(m, run, k, levels, assessment.claim)["max_V_ratio"] for k in range(len(run.seeds))),
            "dwell_a_margin": checks["dwell_a"].margin,
            "dwell_u_margin": checks["dwell_u"].margin,
            "certified_margin": assessment.certified_margin,
            "feasible": d.feasible,
            **({"weights": list(m.design.weights)} if kind == "heuristic" else {}),
            "passed": not failed,
            "failed_checks": failed,
        }
        if map_metrics is not None:
            with stage(f"compare: {label} mapped"):
                entry["map"] = map_metrics(m, d, run)
        out[label] = entry
    out["dwell_bound"] = mission.dwell_bound
    if "mission_time" in out["heuristic"] and "mission_time" in out["optimised"]:
        out["ratio"] = out["optimised"]["mission_time"] / out["heuristic"]["mission_time"]
    return out


#: The compared designs, in the order they are shown.
LABELS = ("heuristic", "heuristic_best", "optimised", "optimised_uncertified", "optimised_paper_bound", "optimised_sharp_bound")


def best_label(table: dict) -> str:
    """The winning weights of the "heuristic, best weights" row, as w0/w1/w2 ("" without that row)."""
    return "/".join(f"{w:g}" for w in table.get("heuristic_best", {}).get("weights", ()))


def bracket_line(row: dict) -> str:
    """:meth:`Bracket.line` of a bracket's record in compare.json (:meth:`Bracket.row`)."""
    def num(x):
        return math.nan if x is None else float(x)

    undecided = row.get("undecided")  # absent from a compare.json written before undecided speeds
    below = row["no_design_found"] if undecided is None else undecided
    b = Bracket(num(row["feasible"]), num(below), float(row["necessary"]), row["probes"], row["warm_starts"],
                row["hopeless"], None if undecided is None else row["undecided_iterations"])
    return (b.line() + f" ({b.probes} speeds tested, {b.warm} solved from a neighbouring speed's design"
            + ("; stopped at the bound on speeds without a design)" if b.hopeless else ")"))


def _cell(fmt: str, value) -> str:
    """A number of the table, or "none found" where a search found none (NaN, or None once read
    back from compare.json)."""
    return "none found" if value is None or (isinstance(value, float) and math.isnan(value)) else fmt.format(value)


def markdown(table: dict) -> str:
    """The comparison as a Markdown table, one column per design."""
    labels = [k for k in LABELS if k in table]
    head = {"heuristic": "heuristic", "heuristic_best": f"heuristic, best weights ({best_label(table)})", "optimised": "optimised" + (" (certified)" if table["optimised"].get("certified_accounting") else ""),
            "optimised_uncertified": "optimised (uncertified)",
            "optimised_paper_bound": "optimised, paper's bound (24)", "optimised_sharp_bound": "optimised, sharp bound"}
    rows = [
        ("mission time (s)", "mission_time", "{:.3f}"),
        ("cycles", "cycles", "{}"),
        ("peak speed (m/s)", "peak_speed", "{:.2f}"),
        (f"least feasible v_max (m/s, ≤ {table.get('max_cycles', 100)} cycles)", "min_feasible_v_max", "{:.3f}"),
        ("worst V/V_u in simulation", "worst_V_ratio", "{:.3f}"),
        ("dwell (18) margin (s)", "dwell_a_margin", "{:.3g}"),
        ("dwell (19) margin (s)", "dwell_u_margin", "{:.3g}"),
        ("certified margin V_u − max V̄_c", "certified_margin", "{:.3g}"),
    ]
    lines = ["| | " + " | ".join(head[k] for k in labels) + " |", "|---|" + "---|" * len(labels)]
    for title, key, fmt in rows:
        cells = [_cell(fmt, table[k][key]) if key in table[k] else "—" for k in labels]
        lines.append(f"| {title} | " + " | ".join(cells) + " |")
    for model in ("true_positions", "estimated_positions"):
        cells = []
        for k in labels:
            mm = table[k].get("map", {}).get(model)
            cells.append(f"{mm['nrmse']:.3f} / {mm['nrmse_band']:.3f}" if mm else "—")
        lines.append(f"| map nRMSE grid / band, GP on {model.replace('_', ' ')} | " + " | ".join(cells) + " |")
    def verdict(entry: dict) -> str:
        if entry["passed"]:
            return "yes"
        if "error" in entry:
            return "infeasible at the mission's v_max (below)"
        return "no: " + ", ".join(sorted({f.split("[")[0] for f in entry["failed_checks"]}))

    lines.append("| passes validation (design + runs) | " + " | ".join(verdict(table[k]) for k in labels) + " |")
    for k in labels:
        if "error" in table[k]:
            first = table[k]["error"].split(": ", 1)[-1].split("; ")[0]
            lines.append(f"\n{head[k]}: {md(first)}.")
    for k in labels:
        if "least_v_max" in table[k]:
            lines.append(f"\n{head[k]}, least v_max: {bracket_line(table[k]['least_v_max'])}.")
    return "\n".join(lines) + "\n"
