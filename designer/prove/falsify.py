"""Falsification: search the disturbance set the certificate claims for the signal that breaks a design
(issue 11 §3, issue 21 §2).

The random draws and the two hand-made worst cases (designer.simulation.montecarlo) sample a few points of
the disturbance set; falsification searches it, as S-TaLiRo and Breach do for hybrid systems. The set is
the ball ``‖g‖ ≤ ḡ`` the certificate's ``ḡ`` bounds and, as well, the box ``[low, high]^n`` of the
mission's uniform model (``space``: "ball", "box" or "both", the default). The search runs in two stages,
each simulated by batched :func:`designer.simulation.loop.simulate` calls (the candidates on the runs'
axis):

1. **Constants** (:func:`sweep`): the constant vectors on the ``ḡ``-sphere, 360 directions 1° apart in
   2-D, a Fibonacci sphere in 3-D (:func:`directions`), and the box's ``2^n`` corners. They are cheap (one
   batch) and, on the designs of issue 21, the worst: a constant push keeps the error growing the same
   way through a whole GPS-denied stay and then makes the agent reach the pad early.
2. **Aligned pieces** (:func:`falsify`): piecewise-constant signals whose pieces start and end at the
   design's planned exits and entries of ``X_a`` (:func:`crossings`: the phase table's switches between
   ``A`` and the GPS-denied phases and the reference's own crossings of ``∂X_a``), the longest pieces
   halved until there are at least ``pieces``, so that a signal can switch exactly where the agent
   crosses the boundary. A differential evolution (best/1/bin, dithered mutation) per space and
   objective searches them; its first populations hold the worst constants of stage 1, so the search
   ends no weaker than the sweep. The objectives, maximised:

   - ``V/V_u`` after the first exit;
   - the dwell overrun: the largest amount (s) by which a real stay in ``X_u`` exceeds its bound
     (eq. 19) or a real stay in ``X_a`` falls short of its own (eq. 18), as judged by
     designer.prove.validation (negative: every stay within its bound).

Every simulated signal is also checked against the certified bound: ``V(t) ≤ V̄(t)`` at every step of
the certificate must hold whatever the signal (for a certified design this is the proof; for any design
it is the soundness of the bound), and the largest ``(V − V̄)/V_u`` seen is reported.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from designer.mission.model import Mission
from designer.planning.phases import Design
from designer.planning.trajectory import reference
from designer.prove.certificate import certify
from designer.prove.validation import exit_levels, run_summary
from designer.mission.limits import WORK
from designer.progress import Meter
from designer.simulation.loop import Run, plant_steps, simulate

#: The least number of pieces of an aligned signal, and the simulated runs of the evolution.
PIECES = 24
BUDGET = 2000
#: Where the search runs: the certificate's ball, the mission's box, or both (the default).
SPACES = ("ball", "box", "both")
#: Constant directions on the ḡ-sphere by default: 1° apart on the circle; in 3-D a Fibonacci sphere of
#: 1000 points (neighbours about 6.5° apart; 1° would take 41 000 runs, and the evolution refines the
#: worst of them); in other dimensions random directions besides the ± axes.
DIRECTIONS = {1: 2, 2: 360}
DIRECTIONS_OTHER = 1000
#: A dwell overrun above this (s) is a failure, as in designer.prove.validation.
TOLERANCE = 1e-7
#: Generations of the evolution a budget is spread over (the first one is the initial population).
GENERATIONS = 8
#: Bytes of per-step disturbance one simulate call may hold: larger batches are cut into chunks.
CHUNK_BYTES = 2**28


@dataclass(frozen=True)
class Sweep:
    """The constant disturbances tried and what each did (stage 1).

    g : ndarray, shape (C, n), state units/s, the constants (sphere directions first, then box corners)
    V_ratio, overrun, excess : ndarray, shape (C,), as in :func:`scores`
    """

    g: np.ndarray
    V_ratio: np.ndarray
    overrun: np.ndarray
    excess: np.ndarray

    @property
    def failures(self) -> np.ndarray:
        """Which constants broke the design (V above V_u, a stay over its bound, V above V̄), shape (C,)."""
        return (self.V_ratio > 1.0) | (self.overrun > TOLERANCE) | (self.excess > 1e-9)

    @property
    def worst(self) -> int:
        """Index of the constant of the largest dwell overrun."""
        return int(np.argmax(self.overrun))


@dataclass(frozen=True)
class Falsification:
    """The worst disturbances found.

    t : ndarray, shape (pieces + 1,), s, the ends of the pieces (aligned with the planned crossings)
    V_signal, overrun_signal : ndarray, shape (pieces, n), the signals reaching the worst V/V_u and
        the worst dwell overrun
    V_ratio : float, the largest V/V_u found after the first exit
    overrun : float, s, the largest dwell overrun found (negative: none)
    certified_ratio : float, max V̄/V_u of the design's certificate (above 1: not certified)
    excess : float, the largest (V(t) − V̄(t))/V_u over every simulated signal (≤ 0: the bound held)
    evaluations : int, simulated runs (the constants and the evolution)
    space : str, "ball", "box" or "both", where the signals were searched
    sweep : Sweep, the constants of stage 1
    """

    t: np.ndarray
    V_signal: np.ndarray
    overrun_signal: np.ndarray
    V_ratio: float
    overrun: float
    certified_ratio: float
    excess: float
    evaluations: int
    space: str
    sweep: Sweep

    @property
    def within_certified_bound(self) -> bool:
        """Whether V stayed under the certified bound V̄(t) for every signal tried."""
        return self.excess <= 1e-9

    @property
    def failed(self) -> bool:
        """Whether a signal broke the design: V above V_u, a stay over its bound, or V above the
        certified bound."""
        return self.V_ratio > 1.0 or self.overrun > TOLERANCE or not self.within_certified_bound


def _spaces(space: str) -> tuple[str, ...]:
    if space not in SPACES:
        raise ValueError(f"space must be one of {', '.join(SPACES)}, got {space!r}")
    return ("ball", "box") if space == "both" else (space,)


def directions(n: int, count: int, seed: int = 0) -> np.ndarray:
    """``count`` unit vectors spread over the sphere of ``R^n``, shape (count, n).

    1-D: ±1 (``count`` ignored); 2-D: angles ``2πk/count``; 3-D: the Fibonacci sphere (golden-angle
    spiral, equal-area bands in z); otherwise the ± axes and then normalised Gaussian draws of ``seed``.
    """
    if count < 1:
        raise ValueError(f"count must be ≥ 1, got {count}")
    if n == 1:
        return np.array([[1.0], [-1.0]])
    k = np.arange(count)
    if n == 2:
        angle = 2.0 * np.pi * k / count
        return np.column_stack([np.cos(angle), np.sin(angle)])
    if n == 3:
        z = 1.0 - (2.0 * k + 1.0) / count
        r, phi = np.sqrt(1.0 - z**2), np.pi * (3.0 - np.sqrt(5.0)) * k
        return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    axes = np.vstack([np.eye(n), -np.eye(n)])[:count]
    draws = np.random.default_rng([seed, 3]).standard_normal((max(count - len(axes), 0), n))
    return np.vstack([axes, draws / np.linalg.norm(draws, axis=1, keepdims=True)])


def constants(mission: Mission, space: str = "both", count: int | None = None) -> np.ndarray:
    """The constant disturbances of the sweep, shape (C, n): ``ḡ`` times :func:`directions` (``count``,
    default :data:`DIRECTIONS`) for the ball, the box's ``2^n`` corners for the box."""
    n, dist = mission.n, mission.disturbance
    rows = []
    if "ball" in _spaces(space):
        rows.append(dist.gbar * directions(n, DIRECTIONS.get(n, DIRECTIONS_OTHER) if count is None else count))
    if "box" in _spaces(space):
        bits = (np.arange(2**n)[:, None] >> np.arange(n)) & 1
        rows.append(np.where(bits == 1, dist.high, dist.low).astype(float))
    return np.vstack(rows)


def horizon(mission: Mission, design: Design) -> float:
    """The simulated time, s: the mission and the settling time after it."""
    return design.mission_time + mission.simulation.settle


def crossings(mission: Mission, design: Design) -> np.ndarray:
    """The planned exits and entries of ``X_a``, s, sorted: the phase table's switches between A and
    the GPS-denied phases, and the steps at which the reference itself crosses ``∂X_a``."""
    phases = design.phases
    table = [b.t0 for a, b in zip(phases[:-1], phases[1:]) if a.with_gps != b.with_gps]
    dt = mission.simulation.dt
    t = np.arange(int(np.ceil(horizon(mission, design) / dt)) + 1) * dt
    inside = mission.gps.contains(reference(design, mission.path, t)[0][:, : mission.p])
    own = t[1:][np.diff(inside.astype(np.int8)) != 0]
    return np.unique(np.concatenate([table, own]))


def breakpoints(mission: Mission, design: Design, pieces: int = PIECES) -> np.ndarray:
    """The ends of the pieces of an aligned signal, s, shape (P + 1,), from 0 to the horizon: every
    planned crossing (:func:`crossings`, merged when closer than a step), then the longest piece halved
    until there are at least ``pieces``."""
    end, dt = horizon(mission, design), mission.simulation.dt
    inner = [c for c in crossings(mission, design) if dt <= c <= end - dt]
    t = [0.0]
    for c in inner:
        if c - t[-1] >= dt:
            t.append(float(c))
    t.append(end)
    t = np.array(t)
    while len(t) - 1 < pieces:
        k = int(np.argmax(np.diff(t)))
        t = np.insert(t, k + 1, 0.5 * (t[k] + t[k + 1]))
    return t


def per_step(mission: Mission, design: Design, t: np.ndarray, signals: np.ndarray) -> np.ndarray:
    """Signals on the pieces ``[t_i, t_{i+1})`` as the disturbance of every plant step, shape (S, steps, n)
    (steps as :func:`designer.simulation.loop.simulate` counts them, so that its pieces are its steps)."""
    dt = mission.simulation.dt
    steps = int(np.ceil(horizon(mission, design) / dt))
    piece = np.clip(np.searchsorted(t, np.arange(steps) * dt, side="right") - 1, 0, len(t) - 2)
    return np.asarray(signals, float)[:, piece]


def scores(mission: Mission, design: Design, signals: np.ndarray, cert=None,
           levels: Sequence[float] | None = None, t: np.ndarray | None = None,
           claim=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """V/V_u after the first exit, the dwell overrun (s) and the largest (V − V̄)/V_u of each
    signal, by batched simulations.

    signals : ndarray, shape (S, pieces, n), over equal pieces of the simulated time, or over the
        pieces ``t`` (s, shape (pieces + 1,)) when given
    cert : the design's designer.prove.certificate.Certificate (computed when not given)
    levels : the design's exit levels (planned when not given)
    claim : the certificate the design claims (designer.prove.assessment.Assessment.claim): its stays are then
        judged as designer.prove.validation.validate_run judges a certified design's
    """
    cert = certify(mission, design) if cert is None else cert
    levels = exit_levels(mission, design, cert) if levels is None else levels
    signals = np.asarray(signals, float)
    steps = int(np.ceil(horizon(mission, design) / mission.simulation.dt))
    chunk = max(1, CHUNK_BYTES // (16 * steps * mission.n))
    out = [np.empty(len(signals)) for _ in range(3)]
    for a in range(0, len(signals), chunk):
        part = signals[a : a + chunk] if t is None else per_step(mission, design, t, signals[a : a + chunk])
        run = simulate(mission, design, [mission.simulation.seed], disturbance="signal", signal=part, record=False)
        for i in range(len(part)):
            summary = run_summary(mission, run, i, levels, claim)
            out[0][a + i] = summary["max_V_ratio"]
            out[1][a + i] = -min((row["margin"] for row in summary["stays"]), default=-np.inf)
            out[2][a + i] = float(np.max(np.interp(cert.t, run.t, run.V[i]) - cert.V_bar)) / mission.V_u
    return out[0], out[1], out[2]


def sweep(mission: Mission, design: Design, space: str = "both", count: int | None = None,
          assessment=None) -> Sweep:
    """Stage 1: every constant of :func:`constants` simulated and scored (one batch).

    assessment : the design's designer.prove.assessment.Assessment with its certificate (made here when not given)
    """
    assessment = _assessment(mission, design, assessment)
    g = constants(mission, space, count)
    ratio, overrun, excess = scores(mission, design, g[:, None, :], assessment.certificate, assessment.exit_levels,
                                    claim=assessment.claim)
    return Sweep(g, ratio, overrun, excess)


def _assessment(mission: Mission, design: Design, assessment):
    if assessment is not None:
        return assessment
    from designer.prove.assessment import assess

    return assess(mission, design, certify_any=True)


def decode(mission: Mission, y: np.ndarray, space: str) -> np.ndarray:
    """Candidates ``y`` (shape (S, pieces, n), each in [0, 1]) as signals of the same shape: the box
    ``low + (high − low) y``, or the ball (the cube ``2y − 1`` pulled radially into the unit ball, times ḡ)."""
    y = np.asarray(y, float)
    dist = mission.disturbance
    if space == "box":
        return dist.low + (dist.high - dist.low) * y
    z = 2.0 * y - 1.0
    return dist.gbar * z / np.maximum(np.linalg.norm(z, axis=-1, keepdims=True), 1.0)


def encode(mission: Mission, g: np.ndarray, space: str) -> np.ndarray:
    """The candidates in [0, 1] (same shape as ``g``) that :func:`decode` maps to ``g`` when ``g`` lies in
    ``space`` (clipped into the cube otherwise)."""
    dist = mission.disturbance
    if space == "box":
        width = dist.high - dist.low
        y = (np.asarray(g, float) - dist.low) / width if width > 0 else np.full(np.shape(g), 0.5)
    else:
        y = 0.5 * (np.asarray(g, float) / dist.gbar + 1.0) if dist.gbar > 0 else np.full(np.shape(g), 0.5)
    return np.clip(y, 0.0, 1.0)


def _evolve(groups: list[dict], evaluate, generations: int, rng: np.random.Generator) -> None:
    """Differential evolution (best/1/bin, mutation dithered in [0.5, 1), crossover 0.7) of every group
    at once, maximising each group's ``objective``; one ``evaluate`` call per generation for all groups.

    groups : dicts with ``space``, ``objective`` (0: V/V_u, 1: overrun) and ``y`` (population, shape
        (N, pieces, n), in [0, 1]); each gets ``f`` (its population's objective values)
    evaluate : maps a list of (space, candidates) to the (V/V_u, overrun) arrays of each list item
    """
    for group, values in zip(groups, evaluate([(g["space"], g["y"]) for g in groups])):
        group["f"] = values[group["objective"]]
    for _ in range(generations):
        trials = []
        for g in groups:
            y, N = g["y"], len(g["y"])
            r = np.array([rng.choice(np.delete(np.arange(N), i), 2, replace=False) for i in range(N)])
            mutant = np.clip(y[np.argmax(g["f"])] + rng.uniform(0.5, 1.0) * (y[r[:, 0]] - y[r[:, 1]]), 0.0, 1.0)
            cross = rng.uniform(size=y.shape) < 0.7
            cross.reshape(N, -1)[np.arange(N), rng.integers(0, cross[0].size, N)] = True
            trials.append(np.where(cross, mutant, y))
        for g, trial, values in zip(groups, trials, evaluate([(g["space"], y) for g, y in zip(groups, trials)])):
            better = values[g["objective"]] > g["f"]
            g["y"][better], g["f"][better] = trial[better], values[g["objective"]][better]


def in_space(mission: Mission, g: np.ndarray, space: str) -> np.ndarray:
    """Which vectors ``g`` (shape (C, n)) lie in the ball ``‖g‖ ≤ ḡ`` or the box, shape (C,)."""
    dist, slack = mission.disturbance, 1e-12
    if space == "box":
        return np.all((g >= dist.low - slack) & (g <= dist.high + slack), axis=1)
    return np.linalg.norm(g, axis=1) <= dist.gbar * (1.0 + 1e-9) + slack


def _first_population(mission: Mission, found: Sweep, space: str, objective: int, size: int, shape,
                      rng: np.random.Generator) -> np.ndarray:
    """Up to half the population the worst constants of the sweep lying in ``space`` (by ``objective``),
    the rest uniform draws; shape (size, *shape)."""
    inside = in_space(mission, found.g, space)
    g, values = found.g[inside], (found.V_ratio, found.overrun)[objective][inside]
    worst = g[np.argsort(-values)[: max(1, size // 2)]]
    seeds = encode(mission, np.broadcast_to(worst[:, None, :], (len(worst), *shape)), space)
    return np.concatenate([seeds, rng.uniform(0.0, 1.0, (size - len(seeds), *shape))])


def falsify(
    mission: Mission,
    design: Design,
    *,
    pieces: int = PIECES,
    budget: int = BUDGET,
    seed: int = 0,
    space: str = "both",
    directions: int | None = None,
    assessment=None,
) -> Falsification:
    """Search ``space`` for the disturbance that maximises V/V_u, and the one that maximises the dwell
    overrun: the constants of :func:`sweep`, then the evolution over aligned pieces.

    Parameters
    ----------
    pieces : int, the least number of pieces of an aligned signal (:func:`breakpoints`)
    budget : int, the least number of simulated runs of the evolution (besides the constants), spread
        over one population per space and objective and :data:`GENERATIONS` generations (at least two)
    seed : int, seed of the evolution
    space : "ball" (‖g‖ ≤ ḡ, what the certificate covers), "box" (the mission's ``[low, high]^n``) or
        "both"
    directions : int, constant directions on the ḡ-sphere (default :data:`DIRECTIONS`)
    assessment : the design's designer.prove.assessment.Assessment with its certificate (made here when not given)
    """
    if pieces < 1 or budget < 1:
        raise ValueError(f"pieces and budget must be ≥ 1, got {pieces} and {budget}")
    spaces = _spaces(space)
    assessment = _assessment(mission, design, assessment)
    cert, levels = assessment.certificate, assessment.exit_levels
    found = sweep(mission, design, space, directions, assessment)
    t = breakpoints(mission, design, pieces)
    shape = (len(t) - 1, mission.n)
    groups = [{"space": s, "objective": o} for s in spaces for o in (0, 1)]
    size = max(8, -(-budget // (len(groups) * GENERATIONS)))
    rng = np.random.default_rng([seed, 2])
    for g in groups:
        g["y"] = _first_population(mission, found, g["space"], g["objective"], size, shape, rng)
    tally = {"evaluations": len(found.g), "excess": float(found.excess.max())}
    meter = Meter("falsification", budget, "runs", budget * plant_steps(mission, design) / WORK["falsify"].per_second)

    def evaluate(batch):
        signals = np.concatenate([decode(mission, y, s) for s, y in batch])
        ratio, overrun, excess = scores(mission, design, signals, cert, levels, t, assessment.claim)
        tally["evaluations"] += len(signals)
        meter.update(tally["evaluations"] - len(found.g))
        tally["excess"] = max(tally["excess"], float(excess.max()))
        cuts = np.cumsum([len(y) for _, y in batch])[:-1]
        return list(zip(np.split(ratio, cuts), np.split(overrun, cuts)))

    _evolve(groups, evaluate, max(1, -(-budget // (len(groups) * size)) - 1), rng)
    best = []
    for objective in (0, 1):
        own = [g for g in groups if g["objective"] == objective]
        top = max(own, key=lambda g: g["f"].max())
        k = int(np.argmax(top["f"]))
        best.append((float(top["f"][k]), decode(mission, top["y"][k], top["space"])))
    return Falsification(
        t=t, V_signal=best[0][1], overrun_signal=best[1][1], V_ratio=best[0][0], overrun=best[1][0],
        certified_ratio=float(cert.V_bar.max() / mission.V_u), excess=tally["excess"],
        evaluations=tally["evaluations"], space=space, sweep=found,
    )


def line(result: Falsification) -> str:
    """One line for the command line's table."""
    verdict = "FAILED" if result.failed else "passed"
    found = result.sweep
    return (f"{verdict}: worst of {result.evaluations} signals in the {result.space}: V/V_u {result.V_ratio:.3f}, dwell overrun "
            f"{result.overrun:.4g} s, V − V̄ at most {result.excess:.3g} V_u (certified max V̄/V_u {result.certified_ratio:.3f}); "
            f"{int(found.failures.sum())}/{len(found.g)} constants fail")


def report(result: Falsification) -> dict:
    """The ``falsification`` entry of ``validation.json``."""
    found, k = result.sweep, result.sweep.worst
    return {
        "space": result.space,
        "pieces": len(result.V_signal),
        "evaluations": result.evaluations,
        "failed": result.failed,
        "V_ratio": {"worst": result.V_ratio, "certified_max": result.certified_ratio, "signal": result.V_signal.tolist()},
        "certified_bound": {"largest_excess": result.excess, "held": result.within_certified_bound},
        "dwell_overrun": {"worst": result.overrun, "signal": result.overrun_signal.tolist()},
        "constants": {"count": len(found.g), "failures": int(found.failures.sum()),
                      "worst": {"g": found.g[k].tolist(), "dwell_overrun": float(found.overrun[k]),
                                "V_ratio": float(found.V_ratio[k])}},
        "t": result.t.tolist(),
    }


def worst_signal_run(mission: Mission, design: Design, result: Falsification) -> Run:
    """The run under the signal that reached the worst V/V_u (V and the GPS flag only)."""
    signal = per_step(mission, design, result.t, result.V_signal[None])
    return simulate(mission, design, [mission.simulation.seed], disturbance="signal", signal=signal, record=False)
