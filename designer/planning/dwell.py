"""Dwell-time theory (docs/design.md §2 and §2b; paper §VI, eqs. 18–26).

``V`` is the Lyapunov function ½‖e1‖² + ½‖e2‖². With GPS its bound decays at rate ``λ_a``;
without, it grows. Two growth bounds are offered (``dwell.bound`` in the mission file):

- ``paper``: eq. (24), ``V̄(t) = (V̄ + c)·exp(λ_u t) − c`` with ``λ_u = 2 L_f + 1`` and
  ``c = ḡ² / (2 λ_u)``. Young's inequality makes it loose.
- ``sharp`` (the default): the comparison lemma on the error norm (docs/design.md §2b),
  ``r1(t) = e^{μ t} r1 + ḡ (e^{μ t} − 1)/μ`` with ``μ = μ(A)`` the logarithmic 2-norm, and
  ``V̄ = ½ r1²`` (``e2 ≡ 0``: the reference starts at ``x̂(0)`` and eq. (17) gives ``ė2 = −k2 e2``).
  It is attained by the adversary ``g = ḡ e1/‖e1‖`` when ``A = a·I``.

Both are written as one law on a carried quantity ``q = (scale·V̄)^power`` (``q = V̄`` for the
paper, ``q = r1 = √(2V̄)`` for the sharp bound)::

    q(t) = q0·e^{grow·t} + push·t·φ(grow·t),   φ(x) = (e^x − 1)/x,  φ(0) = 1

so that ``grow`` may be zero or negative (a stable drift). These bounds decide how long the agent
must stay in the GPS region and how long it may stay out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
import numpy as np

from designer.mission.model import Mission
from designer.mission.quantities import least_eigenvalue


def log_norm(matrix) -> float:
    """Logarithmic 2-norm ``μ(M) = λ_max((M + Mᵀ)/2)``, 1/s: ``D⁺‖e‖ ≤ μ(M)‖e‖`` along ``ė = M e``."""
    m = np.asarray(matrix, float)
    return float(np.max(np.linalg.eigvalsh(0.5 * (m + m.T))))


def expm1_ratio(x):
    """``φ(x) = (e^x − 1)/x`` with ``φ(0) = 1``, accurate near 0; works on floats and arrays."""
    x = np.asarray(x, float)
    small = np.abs(x) < 1e-8
    safe = np.where(small, 1.0, x)
    out = np.where(small, 1.0 + 0.5 * x, np.expm1(safe) / safe)
    return out if out.ndim else float(out)


@dataclass(frozen=True)
class Rates:
    """The constants of the dwell-time bounds.

    bound : "sharp" or "paper", which growth bound without GPS
    lambda_a : float, 1/s, decay rate of the bound on V with GPS: ``V̄(t) = V̄·exp(−λ_a t)``
    lambda_u : float, 1/s, the paper's growth rate ``2 L_f + 1`` of eq. (24) (reported for both)
    c : float, ḡ² / (2 λ_u), the offset of eq. (24) (reported for both)
    gbar : float, state units/s, bound on ‖g‖
    V_u, V_l : float, the user's upper and lower bounds on V
    scale, power : float, the carried quantity is ``q = (scale·V̄)^power``
    grow : float, 1/s, growth rate of ``q`` without GPS (paper λ_u; sharp μ(A))
    push : float, drive of ``q`` without GPS, units of q per s (paper ḡ²/2; sharp ḡ)
    """

    bound: str
    lambda_a: float
    lambda_u: float
    c: float
    gbar: float
    V_u: float
    V_l: float
    scale: float
    power: float
    grow: float
    push: float

    def carried(self, V):
        """The carried quantity ``q`` of a bound ``V`` (V itself, or the error radius √(2V))."""
        return (self.scale * np.asarray(V, float)) ** self.power

    def level(self, q):
        """The bound ``V`` of a carried quantity ``q`` (inverse of :meth:`carried`)."""
        return np.asarray(q, float) ** (1.0 / self.power) / self.scale

    def decay(self, V: float | np.ndarray, dt: float | np.ndarray) -> float | np.ndarray:
        """Bound on V after ``dt`` s with GPS, eq. (22)."""
        return V * np.exp(-self.lambda_a * dt)

    def growth(self, V: float | np.ndarray, dt: float | np.ndarray) -> float | np.ndarray:
        """Bound on V after ``dt`` s without GPS: eq. (24) (paper) or the comparison lemma (sharp)."""
        dt = np.asarray(dt, float)
        with np.errstate(over="ignore"):  # a bound past any float is +inf, as it should read
            q = self.carried(V) * np.exp(self.grow * dt) + self.push * dt * expm1_ratio(self.grow * dt)
            out = self.level(q)
        return out if np.ndim(out) else float(out)

    def dt_a_min(self, V_entry: float, V_exit: float | None = None) -> float:
        """Least time with GPS for the bound to fall from ``V_entry`` to ``V_exit`` (default V_l), eq. (18)."""
        target = self.V_l if V_exit is None else V_exit
        return math.log(max(V_entry / target, 1.0)) / self.lambda_a

    def dt_u_max(self, V_exit: float, V_limit: float | None = None) -> float:
        """Most time without GPS for the bound to grow from ``V_exit`` to ``V_limit`` (default V_u), eq. (19).

        ``math.inf`` when the bound never reaches ``V_limit`` (the sharp bound of a stable drift,
        ``μ(A) < 0``, saturates at ``r1 = ḡ/|μ|``).
        """
        limit = self.V_u if V_limit is None else V_limit
        q0, q1 = float(self.carried(V_exit)), float(self.carried(limit))
        if q1 <= q0:
            return 0.0
        if self.grow == 0.0:
            return (q1 - q0) / self.push if self.push > 0 else math.inf
        offset = self.push / self.grow  # q + offset grows as exp(grow·t)
        ratio = (q1 + offset) / (q0 + offset)
        if ratio <= 0.0:  # grow < 0: the limit lies beyond the saturation level −offset
            return math.inf
        t = math.log(ratio) / self.grow
        return t if t > 0.0 else math.inf


def rates(mission: Mission) -> Rates:
    """The dwell-time constants of a mission (docs/design.md §2, §2b) under its ``dwell.bound``."""
    lambda_u = 2.0 * mission.L_f + 1.0
    gbar = mission.disturbance.gbar
    c = gbar**2 / (2.0 * lambda_u)
    A = np.array(mission.A, float)
    if mission.dwell_bound == "paper":
        lam1, lam2 = least_eigenvalue(mission.k1), least_eigenvalue(mission.k2)
        lambda_a = 2.0 * min(lam1 - mission.L_f, lam2)
        return Rates("paper", lambda_a, lambda_u, c, gbar, mission.V_u, mission.V_l, 1.0, 1.0, lambda_u, 0.5 * gbar**2)
    # With GPS the sliding term cancels g (ḡ‖e1‖₁ ≥ e1ᵀg), so ‖e1‖ decays at −μ(A − k1) and V = ½‖e1‖²
    # at twice that; e2 ≡ 0 needs no rate of its own.
    lambda_a = -2.0 * log_norm(A - np.array(mission.k1, float))
    return Rates("sharp", lambda_a, lambda_u, c, gbar, mission.V_u, mission.V_l, 2.0, 0.5, log_norm(A), gbar)
