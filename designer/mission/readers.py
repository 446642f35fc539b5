"""One reader per section of a mission file (``field``, ``initial``, ``dynamics``, ``gains``,
``disturbance``, ``bounds``, ``design``, ``sensor``, ``simulation``, ``map``, ``dwell``): each takes
the section's :class:`~designer.mission.section.Section`, checks every rule of its keys (and those it
shares with the sections read before it, given as arguments), and returns what it read.

The GPS region and the path, which fix the position dimension, are read first by
designer.mission.model; :func:`designer.mission.model.parse_mission` calls these readers in the file's order.
"""

from __future__ import annotations

import math

import numpy as np

from designer.mission.keys import misspelling
from designer.mission.quantities import least_eigenvalue, level_of_position_error, lipschitz_constant
from designer.mission.errors import kind, show
from designer.mission.ipopt import check_option
from designer.geometry import Union, union_members
from designer.mapping.hyperparameters import HyperparameterBounds, Hyperparameters, Prior
from designer.mission.limits import LIMITS, MAX_SOURCES, MAX_STATE, MAX_STEP_RATE, MAX_UNITS
from designer.mission.scalarfield import Field
from designer.mission.section import Section, number
from designer.simulation.processes import COMPONENTS, PROCESSES, VALIDATE_WEIGHTS, Process, ProcessError
from designer.mission.settings import (
    CERTIFICATES, DESIGN_KINDS, DWELL_BOUNDS, EXIT_LEVELS, JUNCTIONS, HYPERPARAMETERS, INPUT_NOISES, LOOPS, MAP_VARIABLES, MEANS,
    MEASURES, OBJECTIVES, PATH_VARIABLES, PRIOR_KEYS, DesignSettings, Disturbance, MapObjective, MapSettings, Sensor,
    SimulationSettings, Vehicle,
)

Matrix = tuple[tuple[float, ...], ...]


def read_field(fs: Section, p: int) -> Field:
    """``field``: the Gaussian sources of a ``p``-D field, their decay, the domain and the units."""
    sources = fs.raw("sources")
    coords = "[x, y, intensity]" if p == 2 else "[x, y, z, intensity]"
    if not isinstance(sources, list) or not sources:
        fs.fail(f"must be a non-empty list of {coords}", "sources")
    if len(sources) > MAX_SOURCES:
        fs.fail(f"{len(sources)} sources, more than designer allows ({MAX_SOURCES})", "sources")
    parsed_sources = []
    for i, s in enumerate(sources):
        if not isinstance(s, list) or len(s) != p + 1:
            fs.fail(f"item {i}: must be {coords} for a {p}-D mission, got {show(s)}", "sources")
        parsed_sources.append(tuple(number(v, lambda m, i=i: fs.fail(f"item {i}: {m}", "sources")) for v in s))
    gamma = fs.number("gamma", positive=True)
    domain = _domain(fs, p)
    units = fs.raw("units", "")
    if not isinstance(units, str):
        fs.fail(f"must be a string (a unit for the figures' labels, e.g. \"µg/m³\"), got {show(units)}", "units")
    if len(units.strip()) > MAX_UNITS:
        fs.fail(f"must be at most {MAX_UNITS} characters (a unit for the figures' labels), got {len(units.strip())}", "units")
    fs.done()
    return Field(tuple(parsed_sources), gamma, domain, units.strip())


def _domain(fs: Section, p: int) -> tuple[tuple[float, float], ...]:
    """``field.domain``: one ``[min, max]`` per axis, min < max (default ±5 m)."""
    domain = fs.raw("domain", [[-5.0, 5.0]] * p)
    axes = "xyz"[:p]
    shape = ", ".join(f"[{a}_min, {a}_max]" for a in axes)
    if not isinstance(domain, list) or len(domain) != p or not all(isinstance(r, list) and len(r) == 2 for r in domain):
        fs.fail(f"must be [{shape}]", "domain")
    dom = tuple(tuple(number(v, lambda m: fs.fail(m, "domain")) for v in r) for r in domain)
    for axis, (lo, hi) in zip(axes, dom):
        if not lo < hi:
            fs.fail(f"{axis}: min must be < max, got [{lo:g}, {hi:g}]", "domain")
    return dom


def read_initial(ins: Section, gps) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``initial``: the state ``x`` (its length fixes n) and the estimate ``x_hat``, both in the GPS region."""
    x0 = ins.vector("x")
    if len(x0) < gps.dim:
        ins.fail(f"must have at least the {gps.dim} position components, got {len(x0)}", "x")
    n = len(x0)
    if n > MAX_STATE:
        ins.fail(f"{n} state components, more than designer allows ({MAX_STATE})", "x")
    x_hat0 = ins.vector("x_hat", n)
    for key, value in (("x", x0), ("x_hat", x_hat0)):
        if not gps.contains(np.array(value[: gps.dim])):
            ins.fail(f"position {list(value[:gps.dim])} lies outside the GPS region; the agent starts in X_a", key)
    ins.done()
    return x0, x_hat0


def read_dynamics(ds: Section, n: int) -> Matrix:
    """``dynamics``: the n×n drift ``A`` of ``ẋ = A x + u + g``."""
    A = ds.matrix("A", n)
    ds.done()
    return A


def read_gains(gn: Section, A: Matrix) -> tuple[Matrix, Matrix]:
    """``gains``: ``k1`` with ``λ_min(k1) > L_f`` (so that λ_a > 0) and ``k2`` positive definite."""
    n = len(A)
    k1, k2 = gn.matrix("k1", n), gn.matrix("k2", n)
    gn.done()
    L_f, lam1, lam2 = lipschitz_constant(A), least_eigenvalue(k1), least_eigenvalue(k2)
    if lam1 <= L_f:
        gn.fail(f"λ_min(k1) = {lam1:g} must exceed L_f = ‖A‖₂ = {L_f:g} so that λ_a > 0", "k1")
    if lam2 <= 0:
        gn.fail(f"must be positive definite, got λ_min = {lam2:g}", "k2")
    return k1, k2


def read_disturbance(dist: Section, n: int) -> tuple[Disturbance, tuple[str, ...]]:
    """``disturbance``: the uniform box ``[low, high]ⁿ`` and ``ḡ`` (derived, ``√n·max(|low|, |high|)``,
    unless given); a ``gbar`` below the derived bound is used, with a warning (also returned)."""
    dist.choice("kind", ("uniform",), "uniform")
    low, high = dist.number("low"), dist.number("high")
    if not low <= high:
        dist.fail(f"must be ≥ low = {low:g}, got {high:g}", "high")
    derived = math.sqrt(n) * max(abs(low), abs(high))
    gbar, warnings = derived, ()
    if dist.has("gbar"):
        user = dist.number("gbar", at_least=0.0)
        if user < derived:
            warnings = (
                f"{dist.source}: disturbance.gbar: {user:g} is below the bound {derived:g} of the uniform model; "
                "the dwell-time guarantees then rest on your value",
            )
        gbar = user
    else:
        dist.raw("gbar", None)
    process = _process(dist)
    dist.done()
    return Disturbance(low, high, gbar, process, dist.has("process")), warnings


def _process(dist: Section) -> Process:
    """``disturbance.process`` (designer.simulation.processes, default white) with its
    ``correlation_time`` (s), ``switch_rate`` (1/s) and mixture ``weights`` (a mapping of
    processes to probabilities)."""
    kind_ = dist.choice("process", PROCESSES, "white")
    tau = dist.number("correlation_time", 1.0, positive=True)
    rate = dist.number("switch_rate", 1.0, positive=True)
    weights = dist.raw("weights", dict(VALIDATE_WEIGHTS))
    if not isinstance(weights, dict) or not weights:
        dist.fail(f"must be a mapping of processes ({', '.join(COMPONENTS)}) to probabilities, got {kind(weights)}", "weights")
    for name, w in weights.items():
        if name not in COMPONENTS:
            dist.fail(f"unknown process {show(name)}; valid: {', '.join(COMPONENTS)}", "weights")
        number(w, lambda m, name=name: dist.fail(f"{name}: {m}", "weights"))
    try:
        return Process(kind_, tau, rate, tuple((name, float(w)) for name, w in weights.items()))
    except ProcessError as exc:  # the weights' sum: the other fields were checked above
        field_name, message = str(exc).split(": ", 1)
        dist.fail(message, field_name)


def read_bounds(bs: Section) -> tuple[float, float]:
    """``bounds``: ``0 < V_l < V_u``, m²; ``max_position_error`` (m) may stand for ``V_u``, as the
    level ``V_u = max_position_error²/2`` whose bound √(2·V_u) on ‖x − x̂‖ it is (exact both ways)."""
    if bs.has("max_position_error"):
        if bs.has("V_u"):
            bs.fail("give bounds.V_u or bounds.max_position_error, not both (V_u = max_position_error²/2)",
                    "max_position_error")
        V_u = level_of_position_error(bs.number("max_position_error", positive=True))
        bs.raw("V_u", None)
        named = f"V_u = max_position_error²/2 = {V_u:g}"
    else:
        bs.raw("max_position_error", None)
        if not bs.has("V_u") and misspelling("V_u", bs.data) is None:
            bs.fail("is required (or give bounds.max_position_error, m, for V_u = max_position_error²/2)", "V_u")
        V_u = bs.number("V_u", positive=True)
        named = f"V_u = {V_u:g}"
    V_l = bs.number("V_l", positive=True)
    if V_l >= V_u:
        bs.fail(f"must be < {named}, got {V_l:g}", "V_l")
    bs.done()
    return V_u, V_l


def read_design(dg: Section, gps, V_u: float, path_shape: str | None = None) -> DesignSettings:
    """``design``: how the switching trajectory is designed (:class:`DesignSettings`); ``path_shape``
    (the file's ``path.shape``) says whether ``map_objective`` may vary the lawn mower's lines."""
    kind_ = dg.choice("kind", DESIGN_KINDS, "optimised")
    weights = _weights(dg)
    v_max = dg.number("v_max", positive=True)
    depth = _cushion_depth(dg, gps, V_u)
    optional = lambda key: dg.number(key, positive=True) if dg.has(key) else dg.raw(key, None)  # noqa: E731
    a_max, u_max = optional("a_max"), optional("u_max")
    exit_level = dg.choice("exit_level", EXIT_LEVELS, "fixed")
    free_points = dg.boolean("free_points", True)
    objective = dg.choice("objective", OBJECTIVES, "time")
    energy_weight = dg.number("energy_weight", 0.0, at_least=0.0)
    if objective == "time_energy" and energy_weight == 0.0:
        dg.fail("must be > 0 when objective is time_energy", "energy_weight")
    max_cycles = dg.integer("max_cycles", 100, at_least=1)
    certified = dg.boolean("certified", kind_ == "optimised")
    certificate = dg.choice("certificate", CERTIFICATES, "tracked")
    cycles = dg.integer("cycles", at_least=1) if dg.has("cycles") else dg.raw("cycles", None)
    solver_options = _solver_options(dg)
    junctions = dg.choice("junctions", JUNCTIONS, "rest")
    if junctions == "free" and u_max is not None:
        dg.fail("free junctions do not take u_max yet (its rows are written for rest-to-rest segments): "
                "remove design.u_max or set junctions: rest", "junctions")
    map_objective = _map_objective(dg, objective, path_shape, cycles)
    dg.done()
    return DesignSettings(
        kind_, weights, v_max, depth, a_max, u_max, exit_level, free_points, objective, energy_weight, max_cycles,
        certified, certificate, cycles, solver_options, junctions, map_objective,
    )


def _map_objective(dg: Section, objective: str, path_shape: str | None, cycles: int | None) -> MapObjective | None:
    """``design.map_objective`` (required by ``objective: map``, refused by the others): the
    ``measure``, exactly one of ``time_budget`` (s) and ``target_std`` (field units), both > 0, and
    what the search may ``vary`` (default: every variable the mission has — the lines of a lawn
    mower, the speed, and the cycles unless ``design.cycles`` pins them)."""
    if objective != "map":
        if dg.has("map_objective"):
            dg.fail(f"applies to objective: map, got objective: {objective}", "map_objective")
        dg.raw("map_objective", None)
        return None
    if not dg.has("map_objective"):
        dg.fail("is required by objective: map: give {time_budget: s} (the least map uncertainty within it) "
                "or {target_std: field units} (the least time that reaches it)", "map_objective")
    mo = dg.section("map_objective")
    if mo.has("time_budget") == mo.has("target_std"):
        mo.fail("give exactly one of time_budget (s) and target_std (field units), got "
                f"{'both' if mo.has('time_budget') else 'neither'}")
    budget = mo.number("time_budget", positive=True) if mo.has("time_budget") else mo.raw("time_budget", None)
    target = mo.number("target_std", positive=True) if mo.has("target_std") else mo.raw("target_std", None)
    measure = mo.choice("measure", MEASURES, "mean" if budget is not None else "max")
    lawnmower = path_shape == "lawnmower"
    default = [v for v in MAP_VARIABLES if (lawnmower or v not in PATH_VARIABLES) and (cycles is None or v != "cycles")]
    vary = mo.raw("vary", default)
    if not isinstance(vary, list) or not vary or any(v not in MAP_VARIABLES for v in vary) or len(set(vary)) < len(vary):
        mo.fail(f"must be a non-empty list of distinct variables from {', '.join(MAP_VARIABLES)}, got {show(vary)}", "vary")
    if not lawnmower and set(vary) & set(PATH_VARIABLES):
        named = [v for v in PATH_VARIABLES if v in vary]
        mo.fail(f"{' and '.join(named)} {'move' if len(named) > 1 else 'moves'} the lines of a path.shape: lawnmower, "
                f"this path is {path_shape}: vary only {', '.join(v for v in MAP_VARIABLES if v not in PATH_VARIABLES)}",
                "vary")
    if cycles is not None and "cycles" in vary:
        mo.fail(f"cycles cannot vary: design.cycles pins them to {cycles}", "vary")
    mo.done()
    return MapObjective(measure, budget, target, tuple(vary))


def _weights(dg: Section) -> tuple[float, float, float]:
    """``design.weights``: three fractions in (0, 1) summing to 1 (default the paper's 0.2/0.6/0.2)."""
    weights = dg.vector("weights", 3, [0.2, 0.6, 0.2])
    if any(not 0.0 < w < 1.0 for w in weights):
        dg.fail(f"each weight must lie in (0, 1), got {list(weights)}", "weights")
    if abs(sum(weights) - 1.0) > 1e-9:
        dg.fail(f"must sum to 1, got {sum(weights):.12g}", "weights")
    return weights


def _cushion_depth(dg: Section, gps, V_u: float) -> float:
    """``design.cushion_depth``: at least ``2√V_u`` (the default), and less than every GPS region's
    inradius; a default that does not fit says what it is derived from and which keys change it."""
    min_depth = 2.0 * math.sqrt(V_u)
    given = dg.has("cushion_depth")
    depth = dg.number("cushion_depth", min_depth, positive=True)
    if depth < min_depth * (1 - 1e-12):
        dg.fail(f"must be ≥ 2√V_u = {min_depth:g} m so the agent is surely back in X_a, got {depth:g}", "cushion_depth")
    members = union_members(gps)  # every cushion lies in one simple member
    nested = isinstance(gps, Union) and len(members) > len(gps.regions)
    for k, member in enumerate(members):
        if depth >= member.inradius:
            item = "counting the members of nested unions in order" if nested else f"gps.regions item {k}"
            which = "the GPS region" if len(members) == 1 else f"GPS region {k} ({item})"
            fit = f"{depth:g} m does not fit inside {which} (depth available {member.inradius:g} m)"
            if given:
                dg.fail(f"{fit}: set it below {member.inradius:g} m or make the GPS region larger (gps)", "cushion_depth")
            # the default 2√V_u fits when V_u < (inradius/2)², i.e. max_position_error < inradius/√2
            V_u_fits, error_fits = (member.inradius / 2.0) ** 2, member.inradius / math.sqrt(2.0)
            dg.fail(f"{fit}; not set in the file, it is derived as 2√V_u from V_u = {V_u:g} m² (max position error "
                    f"√(2·V_u) = {math.sqrt(2.0 * V_u):g} m): make the GPS region larger (gps) or bounds.V_u smaller "
                    f"(< {V_u_fits:.6g} m², i.e. bounds.max_position_error < {error_fits:.6g} m)", "cushion_depth")
    return depth


def _solver_options(dg: Section) -> tuple:
    """``design.solver_options``: a mapping of IPOPT option names to values, each checked against
    the allow-list of designer.mission.ipopt (no option that touches a file or a process)."""
    options = dg.raw("solver_options", {})
    if not isinstance(options, dict):
        dg.fail(f"must be a mapping of IPOPT option names to values, got {kind(options)}", "solver_options")
    checked = {}
    for name, value in options.items():
        if not isinstance(name, str):
            dg.fail(f"option names must be strings, got {kind(name)} {str(name)[:60]!r}", "solver_options")
        try:
            checked[name] = check_option(name, value)
        except ValueError as exc:
            dg.fail(str(exc), f"solver_options.{name[:60]}")
    return tuple(sorted(checked.items()))


def read_sensor(ss: Section) -> Sensor:
    """``sensor``: the noise ``sigma`` and the sampling ``rate``, both > 0."""
    sensor = Sensor(ss.number("sigma", positive=True), ss.number("rate", positive=True))
    ss.done()
    return sensor


def read_simulation(sim: Section, A: Matrix, k1: Matrix, k2: Matrix) -> SimulationSettings:
    """``simulation``: the step (short enough for the closed loop's fastest rate), the seed, the
    settling time, the control rate (its period a whole number of steps) and the loop."""
    dt = sim.number("dt", 1e-3, positive=True)
    control_rate = sim.number("control_rate", 1.0 / dt, positive=True)
    ratio = 1.0 / (control_rate * dt)
    if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
        sim.fail(f"the control period 1/control_rate = {1.0 / control_rate:.6g} s must be a whole multiple of "
                 f"simulation.dt = {dt:g} s (got {ratio:.6g} steps); set control_rate to 1/(k·dt)", "control_rate")
    simulation = SimulationSettings(
        dt, sim.integer("seed", 0), sim.number("settle", 0.5, at_least=0.0), control_rate,
        sim.choice("loop", LOOPS, "digital"),
    )
    sim.done()
    fastest = max(float(np.linalg.norm(np.subtract(A, k1), 2)), float(np.linalg.norm(np.array(k2), 2)), lipschitz_constant(A))
    if fastest * simulation.dt > MAX_STEP_RATE:
        sim.fail(f"{simulation.dt:g} s is too long a step for the closed loop's fastest rate {fastest:g} 1/s "
                 f"(‖A − k1‖₂, ‖k2‖₂, ‖A‖₂): the simulation would diverge; use at most {MAX_STEP_RATE / fastest:.3g} s", "dt")
    return simulation


def read_vehicle(vs: Section | None, simulation: SimulationSettings) -> Vehicle | None:
    """``vehicle`` (optional; None: the paper's ideal agent): the velocity loop's time constant
    ``velocity_lag`` (s) and its acceleration bound ``a_max`` (m/s²). The lag needs the digital loop
    (its certificate, designer.prove.lag, is of the sampled loop) and a step short enough for RK4."""
    if vs is None:
        return None
    lag = vs.number("velocity_lag", positive=True)
    a_max = vs.number("a_max", positive=True)
    vs.done()
    if simulation.loop != "digital":
        vs.fail("needs simulation.loop: digital (the lagged vehicle's certificate is of the sampled loop), "
                f"got {simulation.loop}")
    if simulation.dt / lag > MAX_STEP_RATE:
        vs.fail(f"{lag:g} s is too short a lag for simulation.dt = {simulation.dt:g} s (RK4 would diverge): "
                f"use at least {simulation.dt / MAX_STEP_RATE:.3g} s or a shorter step", "velocity_lag")
    return Vehicle(lag, a_max)


def read_map(ms: Section, objective: str = "time") -> MapSettings:
    """``map`` (optional): the GP's restarts, mean, grid, band, search bounds or fixed
    hyperparameters (not both), the noisy-input model's input noise, and the prior of the
    prediction before flight (required by ``design.objective: map``, whose designs it judges)."""
    restarts, mean = ms.integer("restarts", 3), ms.choice("mean", MEANS, "zero")
    map_grid, band = ms.integer("grid", 50, at_least=2), ms.number("band", 0.5, positive=True)
    hyper_bounds = _hyperparameter_bounds(ms.section("bounds", required=False))
    hyperparameters = None
    if ms.has("hyperparameters"):
        if ms.has("bounds"):
            ms.fail(f"cannot be combined with {ms.name('bounds')}", "hyperparameters")
        hs = ms.section("hyperparameters")
        hyperparameters = Hyperparameters(*(hs.number(key, positive=True) for key in HYPERPARAMETERS))
        hs.done()
    else:
        ms.raw("hyperparameters", None)
    input_noise = ms.choice("input_noise", INPUT_NOISES, "observed")
    prior = _prior(ms.section("prior")) if ms.has("prior") else ms.raw("prior", None)
    if objective == "map" and prior is None:
        ms.fail("is required by design.objective: map, which judges designs by the map they are predicted to give: "
                "add map.prior with length_scale (m), signal_variance and noise_variance (field units²)", "prior")
    ms.done()
    return MapSettings(restarts, mean, map_grid, band, hyper_bounds, hyperparameters, input_noise, prior)


def _prior(section: Section) -> Prior:
    """``map.prior``: the length scale (m), signal variance and noise variance (field units²) a
    design's map is predicted with, each required, > 0 and within its limits."""
    prior = Prior(*(section.number(key, positive=True) for key in PRIOR_KEYS))
    section.done()
    return prior


def _hyperparameter_bounds(section: Section) -> HyperparameterBounds:
    """``map.bounds``: an optional ``[lo, hi]`` with ``0 < lo < hi`` per hyperparameter; the ones not
    given keep the defaults of :class:`designer.mapping.gp.HyperparameterBounds`."""
    pairs = {}
    for key in HYPERPARAMETERS:
        if not section.has(key):
            section.raw(key, None)
            continue
        pair = section.vector(key)
        if len(pair) != 2 or not 0.0 < pair[0] < pair[1]:
            section.fail(f"must be [lo, hi] with 0 < lo < hi, got [{', '.join(f'{v:g}' for v in pair[:4])}]", key)
        least, most = LIMITS[f"map.hyperparameters.{key}"]
        if not least <= pair[0] < pair[1] <= most:
            section.fail(f"must lie in [{least:g}, {most:g}] (designer's limits), got [{pair[0]:g}, {pair[1]:g}]", key)
        pairs[key] = pair
    section.done()
    return HyperparameterBounds(**pairs)  # finite (number) with 0 < lo < hi: valid by construction


def read_dwell(dw: Section) -> str:
    """``dwell`` (optional): the growth bound without GPS, ``sharp`` (default) or ``paper``."""
    bound = dw.choice("bound", DWELL_BOUNDS, "sharp")
    dw.done()
    return bound
