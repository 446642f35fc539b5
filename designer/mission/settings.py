"""The settings of a mission, one frozen dataclass per section of the file (the disturbance, the
design, the sensor, the simulation, the map), and the words each setting may take.

The tuples of words are the one list of each: the file's reader checks against them, and the
command line, the pipeline and the sweeps offer them.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from designer.mapping.hyperparameters import HyperparameterBounds, Hyperparameters, Prior
from designer.simulation.processes import Process

#: How a switching trajectory may be designed (``design.kind``): the paper's fixed weights, or the NLP.
DESIGN_KINDS = ("heuristic", "optimised")
#: The level at which the agent may leave X_a (``design.exit_level``), the objectives of the NLP
#: (``design.objective``) and the error radii of the certificate (``design.certificate``).
EXIT_LEVELS = ("fixed", "below_V_l", "free")
OBJECTIVES = ("time", "time_energy", "map")
#: What ``design.objective: map`` judges a design's predicted posterior std by (``design.map_objective.measure``:
#: its mean or its max over the map's grid of field.domain), and what its outer search may vary
#: (``design.map_objective.vary``, designer.planning.mapdesign): the lawn mower's line spacing and angle
#: (its direction for a rectangle site), a speed scale ≤ 1 on design.v_max, and cycles beyond the least-time count.
MEASURES = ("mean", "max")
MAP_VARIABLES = ("spacing", "angle", "speed", "cycles")
#: The variables that move the lawn mower's lines (only a ``path.shape: lawnmower`` has them).
PATH_VARIABLES = ("spacing", "angle")
CERTIFICATES = ("tracked", "worst_case")
#: How segments meet (``design.junctions``): at rest (the paper's smoother steps) or moving
#: (quintic blends whose junction speeds the NLP chooses, designer.planning.optimise.junctions).
JUNCTIONS = ("rest", "free")
#: How the observer and controller run in simulation (designer.simulation.loop).
LOOPS = ("digital", "continuous")
#: The GP's prior means (``map.mean``); the GP hyperparameters a mission may fix or bound in
#: ``map:`` (the fields of designer.mapping.gp.Hyperparameters), and the position-error variances
#: ``map.input_noise`` may give the noisy-input model.
MEANS = ("zero", "constant")
HYPERPARAMETERS = tuple(f.name for f in fields(Hyperparameters))
#: The keys of ``map.prior`` (the fields of designer.mapping.hyperparameters.Prior).
PRIOR_KEYS = tuple(f.name for f in fields(Prior))
INPUT_NOISES = ("observed", "corrected", "design")
#: Growth bounds of V̄ without GPS (designer.planning.dwell): the comparison lemma, or the paper's eq. (24).
DWELL_BOUNDS = ("sharp", "paper")


@dataclass(frozen=True)
class Disturbance:
    """Unmodelled dynamics ``g``, every sample in the box ``[low, high]ⁿ``.

    gbar : float, the bound on ``‖g‖`` used by the theory (derived from the box unless set larger)
    process : designer.simulation.processes.Process, how a random run's ``g`` moves in the box
        (white noise, a new draw each step, unless the file names another)
    process_named : bool, whether the file names ``disturbance.process`` (else ``designer validate``
        simulates its default mixture, with the file's correlation time, switch rate and weights)
    """

    low: float
    high: float
    gbar: float
    process: Process = Process()
    process_named: bool = False


@dataclass(frozen=True)
class MapObjective:
    """``design.map_objective``: what ``design.objective: map`` asks of a design (designer.planning.mapdesign).

    measure : one of :data:`MEASURES`, the mean or the max of the predicted posterior std over the
        map's grid of ``field.domain`` (field units)
    time_budget : float or None, s: the least ``measure`` of a design no longer than this
    target_std : float or None, field units: the least mission time whose ``measure`` is at most this
        (exactly one of ``time_budget`` and ``target_std`` is set)
    vary : tuple of :data:`MAP_VARIABLES`, what the outer search may change
    """

    measure: str
    time_budget: float | None
    target_std: float | None
    vary: tuple[str, ...]


@dataclass(frozen=True)
class DesignSettings:
    """How the switching trajectory is designed.

    kind : "heuristic" (the paper's fixed weights) or "optimised" (the multi-phase NLP)
    weights : (w0, w1, w2), fractions of the GPS-denied dwell for U1, U2, U3 (heuristic)
    v_max : float, m/s, peak speed allowed on every segment
    cushion_depth : float, metres, depth of the cushion point inside ``X_a`` (≥ 2√V_u)
    a_max : float or None, m/s², peak acceleration of the reference (optimised designs)
    u_max : float or None, bound on the nominal control ‖ẋ̄_d − A x̄_d‖ (optimised designs)
    exit_level : "fixed" (leave X_a when V̄ reaches V_l, as the paper), "below_V_l" (any level in
        (0, V_l]) or "free" (any level up to V_u): the level V̄ at which the agent leaves X_a
    free_points : bool, let the NLP move exit and cushion points inside X_a instead of projecting
    objective : "time", "time_energy" (time + energy_weight · ∫‖ẋ̄_d‖² dt) or "map" (the least
        predicted map uncertainty for a time budget, or the least time for a target std:
        ``map_objective``, designer.planning.mapdesign; optimised designs)
    energy_weight : float, s³/m², weight of the energy term
    max_cycles : int, the most cycles the NLP's cycle search tries
    certified : bool, count every moment the reference is within the error radius of X_u as without GPS
    certificate : "tracked" (error radius √(2V̄): the reference starts at x̂(0), so e2 ≡ 0 by
        eq. 17 and ‖x − x̄_d‖ = ‖e1‖ ≤ √(2V)) or "worst_case" (radius 2√V̄ for any e2, docs/design.md §5)
    cycles : int or None, pin the NLP's cycle count (None: search it, up to ``max_cycles``)
    solver_options : tuple of (name, value), IPOPT options overriding the optimiser's defaults
    junctions : "rest" (every segment starts and ends at rest, the smoother step) or "free" (the NLP
        chooses the speeds at U1 → U2 and U2 → U3; optimised designs; the heuristic stays rest)
    map_objective : MapObjective or None, what ``objective: map`` asks (None for the other objectives)
    """

    kind: str
    weights: tuple[float, float, float]
    v_max: float
    cushion_depth: float
    a_max: float | None = None
    u_max: float | None = None
    exit_level: str = "fixed"
    free_points: bool = True
    objective: str = "time"
    energy_weight: float = 0.0
    max_cycles: int = 100
    certified: bool = False
    certificate: str = "tracked"
    cycles: int | None = None
    solver_options: tuple[tuple[str, str | float | int | bool], ...] = ()
    junctions: str = "rest"
    map_objective: MapObjective | None = None


@dataclass(frozen=True)
class Vehicle:
    """The vehicle that flies the design (``vehicle:``; absent, the paper's ideal agent ``v = u``).

    Its velocity ``v`` follows the command ``u`` through a first-order loop whose acceleration
    saturates (designer.simulation.loop, designer.prove.lag)::

        ẋ = A x + v + g,    v̇ = sat_{a_max}((u − v)/τ),    v(0) = u(0)

    velocity_lag : float, s, the loop's time constant τ
    a_max : float, m/s², the bound on ‖v̇‖ (the saturation keeps the direction of ``(u − v)/τ``)
    """

    velocity_lag: float
    a_max: float


@dataclass(frozen=True)
class Sensor:
    """Field sensor: samples ``z = h(x) + N(0, sigma²)`` at ``rate`` Hz while on the path."""

    sigma: float
    rate: float


@dataclass(frozen=True)
class SimulationSettings:
    """Closed-loop simulation (designer.simulation.loop).

    dt : float, s, the plant's integration step (RK4), over which the disturbance is held
    seed : int, the disturbance seed of the first run
    settle : float, s simulated past the mission end
    control_rate : float, Hz, rate of the digital observer and controller; its period
        ``1/control_rate`` is a whole multiple of ``dt`` (the plant takes that many steps per period)
    loop : "digital" (observer and controller sampled at ``control_rate``, their outputs u and v_r
        and the GPS flag held between samples) or "continuous" (re-evaluated at every RK4 stage)
    """

    dt: float
    seed: int
    settle: float
    control_rate: float = 1000.0
    loop: str = "digital"

    @property
    def control_period(self) -> float:
        """The hold ``h = 1/control_rate``, s."""
        return 1.0 / self.control_rate

    @property
    def substeps(self) -> int:
        """Plant steps per control period, ``h/dt`` (a whole number)."""
        return max(1, round(self.control_period / self.dt))


@dataclass(frozen=True)
class MapSettings:
    """GP map of the field.

    restarts : int, extra random starts of the marginal-likelihood optimiser (unused when the
        hyperparameters are fixed)
    mean : "zero" or "constant" prior mean
    grid : int, test points per axis over the domain
    band : float, metres, half-width of the band around the path where the map is judged
    bounds : HyperparameterBounds, the box ``(lo, hi)`` the marginal-likelihood search stays in:
        amplitude in field units, length scale in metres, noise (standard deviation) in field units
    hyperparameters : Hyperparameters or None, when given the GP hyperparameters of every model
        (amplitude, field units; length scale, metres; noise standard deviation, field units), used
        as they are without a marginal-likelihood fit; then ``restarts`` and ``bounds`` are unused
    input_noise : what the noisy-input model is given (see designer.mapping.fieldmap.input_noise):
        "observed" (the estimated positions, with the observer's estimate of its position error's
        second moment), "corrected" (the positions the observer predicts, with the covariance of
        their error) or "design" (the estimated positions, with the design's guaranteed bound read
        as two standard deviations)
    prior : Prior or None, the hyperparameters a design's map is predicted with before flight
        (designer.mapping.prediction); None: a run predicts with those fitted on its own map
    """

    restarts: int
    mean: str
    grid: int
    band: float
    bounds: HyperparameterBounds = HyperparameterBounds()
    hyperparameters: Hyperparameters | None = None
    input_noise: str = "observed"
    prior: Prior | None = None
