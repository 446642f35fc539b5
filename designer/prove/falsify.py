"""Falsification: search for the disturbance that breaks a design (issue 11 §3).

The random draws and the two hand-made worst cases (designer.simulation.montecarlo) sample a few points of
the disturbance set; falsification searches it, as S-TaLiRo and Breach do for hybrid systems. The
disturbance is piecewise constant: the simulated time is cut into ``pieces`` equal intervals and
each holds one vector of the mission's disturbance set, the box ``[low, high]^n`` (which lies in
the ball ``‖g‖ ≤ ḡ`` the theory covers; ``ball=True`` searches the whole ball instead). Two
objectives are maximised, each by ``scipy.optimize.differential_evolution`` with half the budget,
on the closed-loop simulation under the mission's loop:

- ``V/V_u`` after the first exit;
- the dwell overrun: the largest amount (s) by which a real stay in ``X_u`` exceeds its bound
  (eq. 19) or a real stay in ``X_a`` falls short of its own (eq. 18), as judged by
  designer.prove.validation (negative: every stay within its bound).

Every simulated signal is also checked against the certified bound: ``V(t) ≤ V̄(t)`` at every
step of the certificate must hold whatever the signal (for a certified design this is the proof;
for any design it is the soundness of the bound), and the largest ``(V − V̄)/V_u`` seen is reported.

Each generation of the evolution is one batched :func:`designer.simulation.loop.simulate` call (the
population on the runs' axis). The first population holds the constant corners of the set besides
the random candidates, so the search starts no weaker than the constant pushes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import differential_evolution

from designer.mission.model import Mission
from designer.planning.phases import Design
from designer.prove.certificate import certify
from designer.prove.validation import exit_levels, run_summary
from designer.simulation.loop import Run, simulate

#: Default number of constant pieces of the disturbance, and of simulated runs in the search.
PIECES = 24
BUDGET = 2000
#: A dwell overrun above this (s) is a failure, as in designer.prove.validation.
TOLERANCE = 1e-7


@dataclass(frozen=True)
class Falsification:
    """The worst disturbances found.

    t : ndarray, shape (pieces + 1,), s, the ends of the pieces
    V_signal, overrun_signal : ndarray, shape (pieces, n), the signals reaching the worst V/V_u and
        the worst dwell overrun
    V_ratio : float, the largest V/V_u found after the first exit
    overrun : float, s, the largest dwell overrun found (negative: none)
    certified_ratio : float, max V̄/V_u of the design's certificate (above 1: not certified)
    excess : float, the largest (V(t) − V̄(t))/V_u over every simulated signal (≤ 0: the bound held)
    evaluations : int, simulated runs
    space : str, "box" or "ball", where each piece was searched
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

    @property
    def within_certified_bound(self) -> bool:
        """Whether V stayed under the certified bound V̄(t) for every signal tried."""
        return self.excess <= 1e-9

    @property
    def failed(self) -> bool:
        """Whether a signal broke the design: V above V_u, a stay over its bound, or V above the
        certified bound."""
        return self.V_ratio > 1.0 or self.overrun > TOLERANCE or not self.within_certified_bound


def _signals(mission: Mission, x: np.ndarray, pieces: int, ball: bool) -> np.ndarray:
    """Candidates ``x`` (shape (pieces·n, S), each in [0, 1]) as signals, shape (S, pieces, n)."""
    y = np.asarray(x, float).T.reshape(-1, pieces, mission.n)
    if not ball:
        lo, hi = mission.disturbance.low, mission.disturbance.high
        return lo + (hi - lo) * y
    z = 2.0 * y - 1.0  # the cube [−1, 1]^n, pulled radially into the unit ball
    norm = np.linalg.norm(z, axis=2, keepdims=True)
    return mission.disturbance.gbar * z / np.maximum(norm, 1.0)


def scores(mission: Mission, design: Design, signals: np.ndarray, cert=None,
           levels: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """V/V_u after the first exit, the dwell overrun (s) and the largest (V − V̄)/V_u of each
    signal, by one batched simulation.

    signals : ndarray, shape (S, pieces, n)
    cert : the design's designer.prove.certificate.Certificate (computed when not given)
    levels : the design's exit levels (planned when not given)
    """
    cert = certify(mission, design) if cert is None else cert
    levels = exit_levels(mission, design, cert) if levels is None else levels
    run = simulate(mission, design, [mission.simulation.seed], disturbance="signal", signal=signals, record=False)
    ratio, overrun, excess = (np.empty(len(signals)) for _ in range(3))
    for i in range(len(signals)):
        summary = run_summary(mission, run, i, levels)
        ratio[i] = summary["max_V_ratio"]
        overrun[i] = -min((row["margin"] for row in summary["stays"]), default=-np.inf)
        excess[i] = float(np.max(np.interp(cert.t, run.t, run.V[i]) - cert.V_bar)) / mission.V_u
    return ratio, overrun, excess


def _corners(n: int, pieces: int) -> np.ndarray:
    """The constant signals at the corners of the unit cube, as candidates (rows), shape (2^n, pieces·n)."""
    bits = (np.arange(2**n)[:, None] >> np.arange(n)) & 1
    return np.tile(bits.astype(float), (1, pieces))


def falsify(
    mission: Mission,
    design: Design,
    *,
    pieces: int = PIECES,
    budget: int = BUDGET,
    seed: int = 0,
    ball: bool = False,
    assessment=None,
) -> Falsification:
    """Search for the piecewise-constant disturbance that maximises V/V_u, then the dwell overrun.

    Parameters
    ----------
    pieces : int, constant pieces of the signal over the simulated time
    budget : int, simulated runs in all (half per objective; at least two generations each)
    seed : int, seed of the evolution
    ball : search each piece in the ball ‖g‖ ≤ ḡ instead of the mission's box
    assessment : the design's designer.pipeline.Assessment with its certificate (made here when not given)
    """
    if pieces < 1 or budget < 1:
        raise ValueError(f"pieces and budget must be ≥ 1, got {pieces} and {budget}")
    dims = pieces * mission.n
    population = max(2 ** mission.n + 5, min(dims, budget // 8))
    generations = max(1, budget // (2 * population) - 1)
    rng = np.random.default_rng([seed, 2])
    init = np.vstack([_corners(mission.n, pieces), rng.uniform(0.0, 1.0, (population - 2 ** mission.n, dims))])
    if assessment is None:
        from designer.prove.assessment import assess

        assessment = assess(mission, design, certify_any=True)
    cert, levels = assessment.certificate, assessment.exit_levels
    evaluations, excess = 0, -np.inf
    best = {}
    for objective in ("V_ratio", "overrun"):
        def cost(x, objective=objective):
            nonlocal evaluations, excess
            signals = _signals(mission, np.reshape(x, (dims, -1)), pieces, ball)
            ratio, overrun, above = scores(mission, design, signals, cert, levels)
            evaluations += len(signals)
            excess = max(excess, float(above.max()))
            return -(ratio if objective == "V_ratio" else overrun)

        out = differential_evolution(
            cost, [(0.0, 1.0)] * dims, maxiter=generations, popsize=population, init=init, seed=seed,
            vectorized=True, updating="deferred", polish=False, tol=0.0, mutation=(0.5, 1.0), recombination=0.7,
        )
        best[objective] = (-float(out.fun), _signals(mission, out.x[:, None], pieces, ball)[0])
    horizon = design.mission_time + mission.simulation.settle
    return Falsification(
        t=np.linspace(0.0, horizon, pieces + 1),
        V_signal=best["V_ratio"][1],
        overrun_signal=best["overrun"][1],
        V_ratio=best["V_ratio"][0],
        overrun=best["overrun"][0],
        certified_ratio=float(cert.V_bar.max() / mission.V_u),
        excess=excess,
        evaluations=evaluations,
        space="ball" if ball else "box",
    )


def line(result: Falsification) -> str:
    """One line for the command line's table."""
    verdict = "FAILED" if result.failed else "passed"
    return (f"{verdict}: worst of {result.evaluations} signals: V/V_u {result.V_ratio:.3f}, dwell overrun "
            f"{result.overrun:.4g} s, V − V̄ at most {result.excess:.3g} V_u (certified max V̄/V_u {result.certified_ratio:.3f})")


def report(result: Falsification) -> dict:
    """The ``falsification`` entry of ``validation.json``."""
    return {
        "space": result.space,
        "pieces": len(result.V_signal),
        "evaluations": result.evaluations,
        "failed": result.failed,
        "V_ratio": {"worst": result.V_ratio, "certified_max": result.certified_ratio, "signal": result.V_signal.tolist()},
        "certified_bound": {"largest_excess": result.excess, "held": result.within_certified_bound},
        "dwell_overrun": {"worst": result.overrun, "signal": result.overrun_signal.tolist()},
        "t": result.t.tolist(),
    }


def worst_signal_run(mission: Mission, design: Design, result: Falsification) -> Run:
    """The run under the signal that reached the worst V/V_u (V and the GPS flag only)."""
    return simulate(mission, design, [mission.simulation.seed], disturbance="signal", signal=result.V_signal[None], record=False)
