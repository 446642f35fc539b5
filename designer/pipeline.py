"""The pipeline, assembled once: mission → design → its assessment → simulation → checks → map.

Each stage is a pure function of the ones before it. What every later stage reads about a design —
its certificate and the exit level of each stay in X_a — is computed once, by :func:`assess`,
into an :class:`Assessment` (both defined in designer.prove.assessment, and named here too). The
commands (run, validate, compare, a sweep's point) and the report writers take it instead of
computing it again; a writer only writes what the pipeline made.

The pipeline computes; it imports no writer (designer.report), no campaign (designer.campaign):
those import it. Writing a Result is the API's (designer.api) and the commands' business.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

from designer.mapping.fieldmap import MIN_MEASUREMENTS, FieldMap, InputNoise, check_map, fit_map, input_noise
from designer.mapping.prediction import Prediction, predict_map, run_hyperparameters
from designer.mission.limits import NLP_BYTES_PER_CYCLE, NLP_VARIABLES_PER_CYCLE, PROGRESS_AFTER, WORK, design_solves, design_work
from designer.mission.model import Mission, MissionError
from designer.mission.settings import DESIGN_KINDS
from designer.planning.dwell import Rates, rates
from designer.planning.heuristic import explain, heuristic_design
from designer.planning.mapdesign import MAX_EVALUATIONS, MapChoice, map_design
from designer.planning.phases import Design, InfeasibleDesign
from designer.prove.assessment import Assessment, assess
from designer.progress import duration, say, stage
from designer.prove.validation import Check, validate_design, validate_run
from designer.simulation.loop import Run, checked_steps, sample_times, settle_steps, simulate


def optimiser_work(mission: Mission) -> float:
    """The optimiser's work estimated before any NLP is built (designer.mission.limits.design_work:
    the pinned ``design.cycles``, else a search up to ``design.max_cycles``), s on one core.

    Raises
    ------
    MissionError
        When it could not finish, naming the NLP's size, the solves and the key to change.
    """
    cycles, pinned = _largest_count(mission)
    return design_work(mission.source, cycles, pinned)


def _largest_count(mission: Mission) -> tuple[int, bool]:
    """The count the optimiser's work and necessary bounds are judged at, and whether it is pinned:
    ``design.cycles`` when given, else the search's largest, ``design.max_cycles``."""
    d = mission.design
    return (d.cycles, True) if d.cycles is not None else (d.max_cycles, False)


def settle_work(mission: Mission) -> None:
    """Refuse, before any design, a run whose settling alone (``simulation.settle / simulation.dt``
    steps, designer.simulation.loop.settle_steps) is more than one run may simulate (the work
    table's "run"), as :func:`preflight` would once the design is made.

    Raises
    ------
    MissionError
        Naming the steps, the estimate and the keys to change.
    """
    steps, run = settle_steps(mission), WORK["run"]
    if steps > run.most:  # worded as designer.simulation.loop.checked_steps words it after the design
        raise MissionError(f"{mission.source}: simulation.dt: {steps} steps to simulate simulation.settle "
                           f"{mission.simulation.settle:g} s alone, more than designer allows ({run.most:.0f}; about "
                           f"{duration(steps / run.per_second)} on one core): {run.advice}")


def optimiser_line(mission: Mission) -> str:
    """:func:`optimiser_work` for ``designer check``: the NLP's size, its solves, time and memory."""
    cycles, pinned = _largest_count(mission)
    line = (f"{'design.cycles' if pinned else 'up to design.max_cycles ='} {cycles} cycles × {NLP_VARIABLES_PER_CYCLE} "
            f"variables, at most {design_solves(cycles, pinned)} solves, at most about {duration(optimiser_work(mission))} "
            f"on one core, {cycles * NLP_BYTES_PER_CYCLE / 2**20:.0f} MiB")
    if mission.design.objective == "map":  # each candidate is one such design (designer.planning.mapdesign)
        line += f"; design.objective: map designs up to {MAX_EVALUATIONS} candidates, each one such search"
    return line


def _design(mission: Mission, kind: str) -> Design:
    """The design of ``kind``, not yet assessed."""
    if kind not in DESIGN_KINDS:
        raise ValueError(f"design kind must be one of {', '.join(DESIGN_KINDS)}, got {kind!r}")
    if kind == "optimised":
        seconds = optimiser_work(mission)
        _raise_if_hopeless(mission)  # a design refused by its necessary bounds is not worth an estimate
        if seconds > PROGRESS_AFTER:
            say(f"  optimised design: up to {_largest_count(mission)[0]} cycles, at most about {duration(seconds)} on one core (estimated)")
        from designer.planning.optimise import optimised_design  # CasADi is loaded only when an NLP is solved

        return optimised_design(mission)
    design = heuristic_design(mission)
    if not design.feasible:
        raise InfeasibleDesign(f"{mission.source}: the heuristic design is infeasible: {explain(mission, design)}")
    return design


def _raise_if_hopeless(mission: Mission) -> None:
    """The necessary bounds the optimiser checks before its first solve, at the pinned or largest
    count (designer.planning.optimise.bounds.raise_if_hopeless; InfeasibleDesign when one fails)."""
    from designer.planning.optimise.bounds import necessary_bounds, raise_if_hopeless

    raise_if_hopeless(mission, necessary_bounds(mission), _largest_count(mission)[0])


def _refuse_unheld(assessment: Assessment) -> None:
    """Refuse a certified design that the full certificate finds short.

    The NLP's certified accounting is that of the continuous loop. Under the digital loop the hold
    decays ‖e1‖ only down to a floor, adds a tracking error e2 and samples the GPS flag
    (designer.prove.certificate); the NLP does not model them yet, so its design is checked here, and a
    design the certificate finds short is refused rather than reported as certified.

    Raises
    ------
    InfeasibleDesign
        Naming the certified margin and what would fix it (a faster control loop).
    """
    mission, design, cert = assessment.mission, assessment.design, assessment.certificate
    if cert.certified:
        return
    raise InfeasibleDesign(
        f"{mission.source}: the optimised design ({design.cycles} cycles, {design.mission_time:.4g} s) is certified "
        f"by the NLP's accounting of the continuous loop but not under the digital loop's hold at "
        f"{1.0 / mission.simulation.control_period:g} Hz: certified margin V_u − max V̄_c = {cert.margin:.3g}; "
        "raise simulation.control_rate (lowering simulation.dt with it) or set simulation.loop: continuous"
    )


def assessed_design(mission: Mission, kind: str | None = None, *, certify_any: bool = False) -> Assessment:
    """Design the switching trajectory of ``kind`` (default: the mission's ``design.kind``) and
    assess it (:func:`assess`).

    Raises
    ------
    InfeasibleDesign
        When no design of that kind meets the mission's constraints (the message says which), or
        an optimised certified design fails the full certificate.
    """
    return designed(mission, kind, certify_any=certify_any)[0]


def designed(mission: Mission, kind: str | None = None, *, certify_any: bool = False) -> tuple[Assessment, MapChoice | None]:
    """:func:`assessed_design`, and for ``design.objective: map`` the outer search's choice
    (designer.planning.mapdesign; its assessment is the chosen candidate's, each candidate designed
    and assessed as :func:`assessed_design` designs the time-optimal one); None otherwise."""
    kind = kind or mission.design.kind
    if kind == "optimised" and mission.design.objective == "map":
        choice = map_design(mission, lambda candidate: candidate_design(candidate, kind, certify_any))
        return choice.assessment, choice
    design = _design(mission, kind)
    assessment = assess(mission, design, certify_any=certify_any)
    if kind == "optimised" and design.certified:
        _refuse_unheld(assessment)
    return assessment, None


def candidate_design(mission: Mission, kind: str = "optimised", certify_any: bool = False) -> Assessment:
    """One candidate of ``objective: map``: :func:`assessed_design`, refused (InfeasibleDesign) unless
    every check of designer.prove.validation.validate_design passes, so the search chooses only
    designs the run's validation will pass."""
    assessment = assessed_design(mission, kind, certify_any=certify_any)
    design = assessment.design
    failed = [c for c in validate_design(mission, design, assessment.certificate) if not c.passed]
    if failed:
        raise InfeasibleDesign(f"{mission.source}: the candidate's design ({design.cycles} cycles, {design.mission_time:.4g} s) fails "
                               f"the design check {failed[0].name} ({failed[0].detail}; margin {failed[0].margin:.3g})")
    return assessment


def preflight(mission: Mission, design: Design) -> None:
    """Refuse, before any run, what a run of ``design`` could not finish: too many plant steps or
    too much memory for the simulation (designer.simulation.loop.checked_steps), and a map it
    could not make from the design's samples (designer.mapping.fieldmap.check_map). ``designer
    check`` and :func:`run_mission` share it.

    Raises
    ------
    MissionError
        Naming the key to change.
    """
    checked_steps(mission, design)
    check_map(mission, len(sample_times(mission, design)))


def sample_work(mission: Mission) -> None:
    """Refuse, before any design, a mission whose sensor cannot take a map's fewest samples
    (MIN_MEASUREMENTS) in any run designer may simulate: samples fall on the multiples of
    ``1 / sensor.rate`` within the mission (designer.simulation.loop.sample_times), and a run lasts
    at most the work table's "run" steps of ``simulation.dt``, so it takes at most
    ``⌊most · dt · rate⌋ + 1`` of them, whatever the design.

    Raises
    ------
    MissionError
        Naming sensor.rate, the ceiling and the horizon it comes from.
    """
    run, dt, rate = WORK["run"], mission.simulation.dt, mission.sensor.rate
    horizon = run.most * dt
    most = math.floor(horizon * rate) + 1
    if most < MIN_MEASUREMENTS:
        raise MissionError(f"{mission.source}: sensor.rate: at most {most} measurement at {rate:g} Hz in any run designer "
                           f"may simulate (at most {horizon:g} s: {run.most:.0f} steps of simulation.dt {dt:g} s); a map "
                           f"needs at least {MIN_MEASUREMENTS}: raise sensor.rate")


def check_runnable(mission: Mission) -> None:
    """What ``designer check`` can know of a run before any: for the heuristic design (made in
    well under a second) the whole :func:`preflight`; for the optimised one, whose design is the
    run's slow part, what needs no design (the map's band and field, its memory at the fewest
    samples, the steps of the settling, :func:`settle_work`) and the optimiser's own work
    (:func:`optimiser_work`) — its steps and samples are checked by ``run`` as soon as it is made.

    Raises
    ------
    MissionError
        What ``designer run`` would refuse, naming the key to change.
    """
    if mission.design.kind == "heuristic":
        design = heuristic_design(mission)
        if design.feasible:
            preflight(mission, design)
            return
    else:
        settle_work(mission)
        sample_work(mission)
        optimiser_work(mission)
    check_map(mission, MIN_MEASUREMENTS)


def refusal(mission: Mission, kind: str | None = None) -> str | None:
    """Why :func:`run_mission` would refuse the design of ``kind`` (default the mission's) before
    any NLP is solved, or None: for the optimised design every necessary bound the optimiser
    checks first (designer.planning.optimise.bounds.raise_if_hopeless: the round trip with an arc
    of ``L / N`` at the pinned or largest count ``N`` — the coverage per cycle —, the path's
    farthest point, a_max with the path's sharpest corner, u_max at rest); for the heuristic its
    design itself (made in well under a second). ``designer check`` reports it."""
    kind = kind or mission.design.kind
    try:
        if kind == "optimised":
            _raise_if_hopeless(mission)
        else:
            _design(mission, kind)
    except InfeasibleDesign as exc:
        return str(exc)
    return None


def make_design(mission: Mission, kind: str | None = None) -> Design:
    """The design of :func:`assessed_design`, without its assessment.

    Raises
    ------
    MissionError
        For ``design.objective: map`` when the search chose other lines than the file's: that
        design flies the chosen mission's path, so it is no design of ``mission`` alone (take the
        pair from :func:`designed`, or the assessment's ``mission``).
    """
    assessment = assessed_design(mission, kind)
    if assessment.mission.path != mission.path:
        raise MissionError(f"{mission.source}: design.objective: map chose other lines than path's (its spacing or angle): "
                           "the design flies the chosen mission's path; take the mission with it (designer.pipeline.designed)")
    return assessment.design


class _OfAssessment:
    """The mission and design of a dataclass holding an ``assessment``."""

    @property
    def mission(self) -> Mission:
        return self.assessment.mission

    @property
    def design(self) -> Design:
        return self.assessment.design

    @property
    def path_coverage(self) -> float:
        """Fraction (0…1) of the mission's path the design follows in its U2 phases (a property, like
        the design's ``cycles`` and ``mission_time``: the mission knows its path)."""
        return self.design.path_coverage(self.mission.path.length, self.mission.path.closed)


@dataclass(frozen=True)
class Result(_OfAssessment):
    """Everything one run of the pipeline produced.

    assessment : Assessment, the design (s, m, V̄ in m²) with its certificate and exit levels
    rates : designer.planning.dwell.Rates (λ_a, growth rate in 1/s)
    run : Run, the simulated run (t in s, states in state units, V in m²)
    design_checks, run_checks : list of Check, each with its margin in the unit its detail names
    fieldmap : FieldMap, the GP maps (field units on a grid in m)
    input_noises : dict of kind → InputNoise, every kind :func:`designer.mapping.fieldmap.input_noise` gives,
        so a saved run can be refitted with any
    timing : dict of stage name → wall-clock seconds (never changed after the run)
    prediction : designer.mapping.prediction.Prediction, the design's map uncertainty as predicted
        before flight (with ``map.prior``, else with the hyperparameters of this run's map)
    map_choice : designer.planning.mapdesign.MapChoice or None, how ``design.objective: map`` chose
        the design (then ``mission`` is the chosen candidate's and ``map_choice.given`` the file's)
    """

    assessment: Assessment
    rates: Rates
    run: Run
    design_checks: list[Check]
    run_checks: list[Check]
    fieldmap: FieldMap
    input_noises: dict[str, InputNoise]
    timing: dict[str, float]
    prediction: Prediction
    map_choice: MapChoice | None = None

    @property
    def input_noise(self) -> InputNoise:
        """What the noisy-input model was given: the kind ``map.input_noise`` names."""
        return self.input_noises[self.mission.map.input_noise]

    @property
    def passed(self) -> bool:
        """Whether every design check and every check of the run passed."""
        return all(c.passed for c in self.design_checks + self.run_checks)


def checked_run(assessment: Assessment, seeds: Sequence[int] | None = None) -> tuple[Run, list[list[Check]]]:
    """Simulate the assessed design on ``seeds`` (default the mission's seed) and check each run
    against its exit levels; returns the run and the checks of each of its seeds."""
    mission = assessment.mission
    run = simulate(mission, assessment.design, seeds)
    return run, [validate_run(mission, run, k, assessment.exit_levels, assessment.claim) for k in range(len(run.seeds))]


def run_mission(mission: Mission, kind: str | None = None) -> Result:
    """Design, simulate, validate and map ``mission``; returns every stage's output and timings.
    Each stage says on stderr when it starts and while it runs (designer.progress.stage)."""
    timing: dict[str, float] = {}

    def timed(stage, fn, *args, **kw):
        start = time.perf_counter()
        out = fn(*args, **kw)
        timing[stage] = time.perf_counter() - start
        return out

    settle_work(mission)  # known before the design, which may take minutes
    sample_work(mission)
    with stage(f"{mission.name}: {kind or mission.design.kind} design"):
        assessment, choice = timed("design", designed, mission, kind)
    mission = assessment.mission  # objective: map's choice is a mission of its own (its lines, its speed)
    design, cert = assessment.design, assessment.certificate
    preflight(mission, design)
    with stage(f"{mission.name}: simulation of {design.cycles} cycles, {design.mission_time:.4g} s"):
        run = timed("simulation", simulate, mission, design, meter=True)
    with stage(f"{mission.name}: validation of the design and the run"):
        design_checks = timed("validate_design", validate_design, mission, design, cert)
        run_checks = timed("validate_run", validate_run, mission, run, 0, assessment.exit_levels, assessment.claim)
    with stage(f"{mission.name}: map from {len(run.measurements[0].t)} samples"):
        noises = input_noise(mission, design, run, certificate=cert)
        fmap = timed("map", fit_map, mission, run.measurements[0], noises[mission.map.input_noise])
        hyperparameters, source = run_hyperparameters(mission, fmap)
        prediction = timed("prediction", predict_map, mission, design, hyperparameters, source=source, certificate=cert)
    return Result(assessment, rates(mission), run, design_checks, run_checks, fmap, noises, timing, prediction, choice)


@dataclass(frozen=True)
class Validation(_OfAssessment):
    """The proof of a design under many disturbances (what ``designer validate`` writes).

    assessment : Assessment, the design with its certificate
    campaign : designer.simulation.montecarlo.Campaign, every run with its checks
    worst_run : Run, the campaign's worst run simulated again in full, for its figure
    falsification : designer.prove.falsify.Falsification or None (without the search)
    falsified_run : Run or None, the run under the falsification's worst signal, for its figure
    """

    assessment: Assessment
    campaign: object
    worst_run: Run
    falsification: object | None = None
    falsified_run: Run | None = None

    @property
    def passed(self) -> bool:
        """Whether every run passed every check."""
        return self.campaign.passed

    @property
    def certified_margin(self) -> float:
        """``V_u − max V̄_c`` of the certified bound (m²; ≥ 0: the bound is proven)."""
        return self.campaign.certified_margin

    def summary(self) -> dict:
        """The content of ``validation.json`` (see ``designer/schemas/validation.schema.json``)."""
        from designer.simulation.montecarlo import report

        return report(self.mission, self.design, self.campaign)


def validate(assessment: Assessment, seeds: Sequence[int], *, pool=None, budget: int | None = None,
             progress: Callable[[int, int], None] | None = None, space: str = "both",
             directions: int | None = None, confidence: float = 0.95, target: float | None = None) -> Validation:
    """Simulate the assessed design (its certificate computed) under the random disturbances
    ``seeds`` and the worst cases (designer.simulation.montecarlo.campaign), on ``pool`` (default this
    process); simulate the worst run again in full; with ``budget``, also search for the
    disturbance that breaks it (designer.prove.falsify: in ``space``, "ball", "box" or "both", after
    ``directions`` constants on the ḡ-sphere) and simulate the worst signal found.
    ``confidence`` and ``target`` are the campaign's (its failure bound, and stopping early)."""
    from designer.simulation.montecarlo import campaign

    mission, design = assessment.mission, assessment.design
    result = campaign(mission, design, seeds, pool=pool, progress=progress, assessment=assessment,
                      confidence=confidence, target=target)
    disturbance, seed, _ = result.worst
    worst = simulate(mission, design, [seed], disturbance=disturbance)
    if budget is None:
        return Validation(assessment, result, worst)
    from designer.prove import falsify

    found = falsify.falsify(mission, design, budget=budget, space=space, directions=directions, assessment=assessment)
    return Validation(assessment, result, worst, found, falsify.worst_signal_run(mission, design, found))
