"""designer's limits on a mission: the ranges of its numbers, the most of each list, the memory a
run may take, and what may name its results folder (README, "Limits").

Beyond these the arithmetic overflows, the simulation diverges or the machine runs out of memory
long before the physics means anything; a mission outside them is refused with the limit named.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from designer.mission.errors import MissionError, show
from designer.progress import duration
from designer.mission.settings import HYPERPARAMETERS

#: Every number of a mission lies within ±MAGNITUDE (coordinates in metres, rates, gains, …)
#: unless :data:`LIMITS` gives its own range: beyond it the arithmetic overflows long before the
#: physics means anything.
MAGNITUDE = 1e7
#: Sensible ranges of single numbers, key → (least, most), both included; outside them ``check``
#: refuses the mission with the range (README, "Limits"). Further limits: ``sensor.rate`` ≤
#: 1/``simulation.dt`` (one sample per step at most); the path at least :data:`MIN_PATH_LENGTH`
#: long; polygons at most :data:`designer.geometry.MAX_VERTICES` vertices; a mission name a
#: folder name (:func:`folder_name`); the simulation and the map within :data:`MEMORY_BUDGET`.
LIMITS = {
    "gps.radius": (1e-6, MAGNITUDE),
    "path.radius": (1e-6, MAGNITUDE),
    "path.spacing": (1e-6, MAGNITUDE),
    "field.gamma": (1e-12, 1e12),
    "bounds.V_u": (1e-12, 1e6),
    "bounds.V_l": (1e-12, 1e6),
    "bounds.max_position_error": (1.5e-6, 1.4e3),  # inside √(2·V_u)'s range: V_u = max_position_error²/2
    "disturbance.low": (-1e6, 1e6),
    "disturbance.high": (-1e6, 1e6),
    "disturbance.gbar": (0.0, 1e6),
    "disturbance.correlation_time": (1e-6, 1e6),
    "disturbance.switch_rate": (1e-6, 1e4),  # a gust at most every 0.1 ms: a few per plant step
    "design.v_max": (1e-6, 1e4),
    "design.a_max": (1e-6, 1e6),
    "design.u_max": (1e-6, 1e6),
    "design.cushion_depth": (1e-6, MAGNITUDE),
    "design.energy_weight": (0.0, 1e6),
    "design.max_cycles": (1, 1000),
    "sensor.sigma": (1e-9, 1e6),
    "sensor.rate": (1e-6, 1e6),
    "simulation.dt": (1e-5, 1.0),
    "simulation.seed": (0, 2**32 - 1),
    "simulation.settle": (0.0, 1e4),
    "vehicle.velocity_lag": (1e-6, 1e3),
    "vehicle.a_max": (1e-6, 1e6),
    "map.restarts": (0, 100),
    "map.grid": (2, 1000),
    "map.band": (1e-6, MAGNITUDE),
    **{f"map.hyperparameters.{k}": (1e-6, 1e6) for k in HYPERPARAMETERS},
    # The prior's variances are the squares of the hyperparameters' standard deviations.
    "map.prior.length_scale": (1e-6, 1e6),
    "map.prior.signal_variance": (1e-12, 1e12),
    "map.prior.noise_variance": (1e-12, 1e12),
}
#: The shortest path, m.
MIN_PATH_LENGTH = 1e-3
#: Most state components and field sources (the most members of a GPS union: designer.geometry.MAX_MEMBERS).
MAX_STATE, MAX_SOURCES = 50, 1000
#: Most ``simulation.dt`` times the fastest rate of the closed loop (RK4 is stable up to 2.78).
MAX_STEP_RATE = 2.5
#: Most memory the simulation or the map may need, bytes; a mission needing more is refused with the figure.
MEMORY_BUDGET = 4 * 2**30
#: Most characters of a mission name (it names the results folder).
MAX_NAME = 100
#: Most characters of ``field.units`` (a label of the figures: a unit, not a text).
MAX_UNITS = 40


@dataclass(frozen=True)
class Work:
    """One kind of work a command does, its most and its speed (for the time estimate).

    unit : what is counted ("plant steps", "rows")
    most : the most one command may do; more is refused with the estimate
    per_second : how many a second one core does, measured (paper.yaml, n = 3, on the 2-core CI
        machine while busy: the estimate errs long)
    advice : what to change to do less
    """

    unit: str
    most: float
    per_second: float
    advice: str


#: The work of every command, estimated before it starts and refused beyond ``most`` (README,
#: "Limits"), with the speed of one core: one run's plant steps (0.17 ms a step of one run alone;
#: 1,400 steps/s measured on the busy 2-core CI machine), the runs of a campaign (validate,
#: sweep --validate: 100 runs vectorised, 95,000 run-steps/s on the busy machine), the
#: falsification's (its runs are vectorised as a campaign's), the random runs of ``validate`` in
#: the batched loop (designer.simulation.batch: 1.6 million run-steps a CPU-second measured on
#: the 2-core machine at load 14, 600,000 for the whole of ``validate --seeds 2500`` with its
#: design, worst cases and figures; 10⁶ runs of paper.yaml's design are 6.8e9), the runs of ``map --seeds`` (each
#: simulated and mapped: about 0.4 s on paper.yaml) and a sweep's rows (a heuristic row of
#: paper.yaml in 2–10 s; the optimised design's take longer). The optimiser's work is counted in
#: cycle-solves, the cycles of every NLP solve summed (:func:`design_work`): problems/perimeter_loop.yaml's
#: search (summary.json at db9a73e) made 10 solves of 87–101 cycles, 935 cycle-solves in 223 s of
#: IPOPT and 9 s of building on the busy 2-core machine, 4.0 a second; its ``most`` lets a search up
#: to the 1000 cycles design.max_cycles allows (at most 72,000) and a pinned count of up to 25,000
#: cycles through on time, the memory (:data:`NLP_BYTES_PER_CYCLE`) refusing far fewer.
WORK = {
    "run": Work("plant steps", 5_000_000, 6_000.0, "raise simulation.dt or lower simulation.settle"),
    "campaign": Work("run-steps (runs × plant steps)", 2e9, 100_000.0, "lower --seeds (or raise simulation.dt)"),
    "validate": Work("run-steps (runs × plant steps)", 8e9, 600_000.0, "lower --seeds (or raise simulation.dt)"),
    "falsify": Work("run-steps (budget × plant steps)", 2e9, 100_000.0, "lower --budget (or raise simulation.dt)"),
    "map": Work("mapped runs", 100_000, 2.5, "lower --seeds"),
    "sweep": Work("rows (points × designs)", 100_000, 0.2, "narrow the --vary ranges or coarsen their steps"),
    "design": Work("cycle-solves (cycles × NLP solves)", 200_000, 4.0, "lower design.max_cycles or design.cycles"),
}
#: Decision variables of one cycle of the optimiser's NLP (designer.planning.optimise.builder: 13 on
#: problems/perimeter_loop.yaml, a certified disk plan, 1,300 for 100 cycles), for the estimate's message.
NLP_VARIABLES_PER_CYCLE = 13
#: Memory of one NLP and its IPOPT solve per cycle, bytes: pinned designs of problems/perimeter_loop.yaml
#: (solver_options max_iter 3, every start tried) peaked at 314 MiB of resident memory at 100 cycles
#: and at 400 alike, 188 MiB above the process before the design: at most 0.47 MiB a cycle.
NLP_BYTES_PER_CYCLE = 2**19
#: Solves of a pinned count (designer.planning.optimise.search: its starts, a retry with the other
#: barrier update, the count above it, the hold's re-solves).
PINNED_SOLVES = 8
#: Work expected to take longer than this, s, shows progress with the time left.
PROGRESS_AFTER = 10.0


def check_work(where: str, kind: str, amount: float, what: str, advice: str | None = None) -> float:
    """Refuse ``amount`` of the work ``kind`` of :data:`WORK` when more than its ``most``; else
    return its estimated time on one core, s.

    what : how the amount is made up, for the message (``"10000000 seeds × 8826 steps"``)
    advice : what to change, when not the work's own advice

    Raises
    ------
    MissionError
        ``"<where>: <what> = <amount> <unit>, about <time> (designer allows <most>): <advice>"``.
    """
    work = WORK[kind]
    amount = float(amount) if amount < 1e300 else math.inf  # an integer past any float (simplex:1e-300)
    seconds = amount / work.per_second
    if amount > work.most:
        raise MissionError(f"{where + ': ' if where else ''}{what} = {amount:.3g} {work.unit}, about {duration(seconds)} on one core "
                           f"(designer allows {work.most:.3g}): {advice or work.advice}")
    return seconds
_NAME_FORBIDDEN = re.compile(r'[/\\:*?"<>|\x00-\x1f\x7f]')


def check_memory(source: str, what: str, needed: float, advice: str) -> None:
    """Refuse before allocating when ``what`` needs more than :data:`MEMORY_BUDGET` bytes."""
    if needed > MEMORY_BUDGET:
        raise MissionError(f"{source}: {what} needs {needed / 2**30:.1f} GiB (designer allows "
                           f"{MEMORY_BUDGET / 2**30:.0f} GiB): {advice}")


def folder_name(name: Any) -> str | None:
    """What is wrong with ``name`` as the name of a results folder, or None if nothing."""
    if not isinstance(name, str) or not name.strip():
        return "must be a non-empty string"
    if len(name) > MAX_NAME:
        return f"must be at most {MAX_NAME} characters (it names the results folder), got {len(name)}"
    if name.startswith(".") or name != name.strip() or name.endswith("."):
        return f"names the results folder: must not start with '.', nor start or end with a space or end with '.', got {show(name)}"
    if _NAME_FORBIDDEN.search(name):
        return f"names the results folder: must not hold / \\ : * ? \" < > | or control characters, got {show(name)}"
    return None


def design_solves(cycles: int, pinned: bool) -> int:
    """The most NLP solves the optimiser's cycle search may make (designer.planning.optimise.search):
    a pinned count tried from each of its :data:`PINNED_SOLVES` starts; a search up to ``cycles``
    visits at most three counts per doubling of the range (the jumps to the least covering count,
    the steps up, the bisection) and four more (the neighbours confirmed), each solved at most
    twice (a retry), and re-solves the winner up to four times for the hold's allowance."""
    if pinned:
        return PINNED_SOLVES
    return 2 * (3 * max(1, math.ceil(math.log2(max(cycles, 2)))) + 4) + 4


def design_work(where: str, cycles: int, pinned: bool) -> float:
    """The optimiser's work before any NLP is built: ``cycles`` (the pinned count, else the most
    the search may try, design.max_cycles) times :data:`NLP_VARIABLES_PER_CYCLE` variables, in at
    most :func:`design_solves` solves of at most ``cycles`` cycles each; refused beyond
    ``WORK["design"]`` (:func:`check_work`) or when one NLP needs more than :data:`MEMORY_BUDGET`
    (:func:`check_memory`). Returns the estimated seconds on one core (an upper bound: a search
    mostly solves counts near its least).

    Raises
    ------
    MissionError
        Naming the NLP's size, the solves, the estimate and the key to change.
    """
    key = "design.cycles" if pinned else "design.max_cycles"
    solves = design_solves(cycles, pinned)
    size = f"{key} {cycles}: an NLP of {cycles} cycles × {NLP_VARIABLES_PER_CYCLE} variables"
    check_memory(where, size, cycles * NLP_BYTES_PER_CYCLE, f"lower {key}")
    return check_work(where, "design", solves * cycles, f"{size}, up to {solves} solves", f"lower {key}")


def campaign_work(where: str, runs: int, steps: int, budget: int = 0, kind: str = "campaign") -> float:
    """The estimated seconds of ``runs`` runs of ``steps`` plant steps each and a falsification of
    ``budget`` runs, refused beyond :data:`WORK` by :func:`check_work` (a command checks first
    with the least steps the settling alone takes, before its design is made, then with the design's).

    kind : the runs' work in :data:`WORK`: "campaign", or "validate" (the batched loop)
    """
    seconds = check_work(where, kind, runs * steps, f"{runs} runs × {steps} plant steps")
    if budget:
        seconds += check_work(where, "falsify", budget * steps, f"--budget {budget} runs × {steps} plant steps")
    return seconds
