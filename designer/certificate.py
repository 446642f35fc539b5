"""The certified accounting of a design (DESIGN.md §5).

The paper counts segment A as time with GPS, yet its reference ends on the boundary of ``X_a``,
and the real agent — up to ``‖x − x̄_d‖ ≤ ‖e1‖ + ‖e2‖`` away from it — may already be outside.
The certified accounting counts every moment at which ``x̄_d`` is within the error radius ``r(V̄)``
of ``X_u`` as possibly without GPS, where the bound grows by the mission's growth bound (eq. 24 or
the sharp one of DESIGN.md §2b; either also bounds the decay with GPS from above); only the rest
decays by eq. (22). By induction ``V(t) ≤ V̄(t)`` for every
disturbance within ``ḡ``, so ``V̄ ≤ V_u`` throughout proves the error bound: a design is certified
when its certified margin ``V_u − max V̄`` is not negative.

The radius: for unknown ``e2``, ``‖e1‖ + ‖e2‖ ≤ 2√V`` (DESIGN.md §5, ``certificate: worst_case``).
But ``e2`` is not unknown: eq. (17) gives ``ė2 = −k2 e2`` with or without GPS, whatever the
disturbance, and the reference starts at ``x̂(0)``, so ``e2 ≡ 0`` and ``‖x − x̄_d‖ = ‖e1‖ ≤ √(2V)``
(``certificate: tracked``, the default). The difference matters at the start: the paper's
``x̂(0)`` lies 0.64 m inside the GPS disk, within ``2√V(0) = 0.77`` m but outside ``√(2V(0)) = 0.54`` m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from designer.dwell import expm1_ratio, rates
from designer.mission import Mission
from designer.phases import Design
from designer.trajectory import reference


@dataclass(frozen=True)
class Certificate:
    """The certified bound along a design.

    t : ndarray, shape (k,), s, from 0 to the mission time
    V_bar : ndarray, shape (k,), the certified bound on V
    with_gps : ndarray of bool, shape (k - 1,), steps on which GPS is certain
    margin : float, V_u − max V̄ (negative: the design is not certified)
    """

    t: np.ndarray
    V_bar: np.ndarray
    with_gps: np.ndarray
    margin: float

    @property
    def certified(self) -> bool:
        return self.margin >= 0.0


def error_radius(mission: Mission, V: float) -> float:
    """Largest distance ``‖x − x̄_d‖`` (m) between agent and reference when the bound is ``V``."""
    return math.sqrt(2.0 * V) if mission.design.certificate == "tracked" else 2.0 * math.sqrt(V)


def certify(mission: Mission, design: Design, dt: float | None = None) -> Certificate:
    """Propagate the certified bound along the design's reference with step ``dt`` (default the simulation step).

    A step counts as with GPS only if the reference is at least the error radius of V̄ deep inside
    ``X_a`` at both of its ends (V̄ taken at the step's start, where it is largest on a step that decays).
    """
    r = rates(mission)
    dt = mission.simulation.dt if dt is None else dt
    steps = max(1, math.ceil(design.mission_time / dt))
    t = np.linspace(0.0, design.mission_time, steps + 1)
    h = t[1] - t[0]
    depth = -mission.gps.signed_distance(reference(design, mission.path, t)[0][:, : mission.p])
    shallow = np.minimum(depth[:-1], depth[1:])
    down = math.exp(-r.lambda_a * h)
    up, push = math.exp(r.grow * h), r.push * h * expm1_ratio(r.grow * h)  # one step of growth, on q
    V_bar = np.empty(steps + 1)
    with_gps = np.empty(steps, bool)
    V = V_bar[0] = mission.V0
    for k in range(steps):
        safe = shallow[k] >= error_radius(mission, V)
        V = V * down if safe else float(r.level(r.carried(V) * up + push))
        with_gps[k] = safe
        V_bar[k + 1] = V
    return Certificate(t, V_bar, with_gps, float(mission.V_u - V_bar.max()))
