"""The held correction component by component: a floor on ‖e1‖ of order h, not √h.

Under the digital loop (designer.prove.certificate) the observer's correction
``v_r = k1 E + ḡ sgn(E)``, ``E = e1(t_k)``, is held over each control period ``[t_k, t_k + h)``.
The norm argument of the certificate finds a floor ``R`` of order ``ḡ√(h/ℓ)`` for ‖e1‖: it cannot see
that the sign errors of the held term alternate. When ``A = diag(a_i)`` and ``k1 = diag(k_i)`` the
components decouple, and each can be followed exactly.

**One period, flag on.** With ``φ_i(s) = (e^{a_i s} − 1)/a_i`` (``s`` when ``a_i = 0``) and
``β_i(s) = e^{a_i s} − k_i φ_i(s)``, component ``i`` obeys ``ė_i = a_i e_i + g_i − k_i E_i − ḡ sgn(E_i)``,
so ``e_i(t_k + s) = β_i(s) E_i + ∫₀ˢ e^{a_i(s−σ)} (g_i(σ) − ḡ sgn E_i) dσ``. Every component of a
disturbance in the ball is within ``ḡ`` (``|g_i| ≤ ‖g‖ ≤ ḡ``), so for ``E_i > 0`` the integrand lies in
``[−2ḡ, 0]`` and ``e_i ∈ [β_i E_i − 2ḡφ_i, β_i E_i]`` (mirrored for ``E_i < 0``; ``|e_i| ≤ ḡφ_i`` for
``E_i = 0``). ``β_i`` falls from 1 when ``k_i > a_i``; while ``β_i(h) ≥ 0``::

    |e_i(t_k + s)| ≤ max(β_i(s)|E_i|, F_i(s)),     F_i(s) = 2ḡ φ_i(s),   s ∈ [0, h]

**A stretch of periods, flag on.** By induction over the samples, ``|E_i(j)| ≤ max(β^j |E_i(0)|, F_i)``
with ``β = max_i β_i(h)``, ``F_i = F_i(h)``, and within period ``j`` the same bound holds. Summing the
squares, for every moment of period ``j``::

    ‖e1‖ ≤ √(β^{2j} ‖E(0)‖² + R_c²),     R_c = √(Σ_i F_i²) ≈ 2ḡh√n

— the stretch's start is counted once, not once per period (iterating the norm would lose it
again). On the paper's mission ``R_c`` is 0.36 mm at 1 kHz and 7.2 mm at 50 Hz, against the norm
argument's 6.0 mm and 35 mm; its rate ``−ln β / h`` is at least the norm argument's ``ℓ``.

**Periods of either flag.** Where GPS is not certain a period may hold the correction or not.
Without it the growth law holds (``ρ(s) = G_s(ρ)``, the mission's bound of ‖e1‖ without GPS, from
``‖E‖ ≤ ρ``). With it, ``‖e1(t_k + s)‖ ≤ √(‖E‖² + R_c(s)²)``. Let ``r_*`` be the least ``ρ`` with
``ρ² + R_c(s)² ≤ G_s(ρ)²`` for every ``s ∈ (0, h]`` (for the sharp law with μ(A) ≥ 0 it is about
``(4n − 1)ḡh/2``): from ``ρ ≥ r_*`` the growth law bounds a period whatever the flag. A stretch
without certainty therefore grows from ``max(ρ, r_*)`` — and, for the period that began before it
under a sample taken while GPS was certain, from ``√(ρ_w² + R_c²)``, with ``ρ_w`` the bound over the
control period before the stretch (the window that holds that sample).

The law applies where ``A`` and ``k1`` are diagonal, every ``β_i(h)`` lies in ``[0, 1)`` and the growth
rate of the mission's law is not negative (so a period of growth never shrinks the bound); elsewhere
:func:`component_law` is None and the certificate keeps the norm argument alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from designer.mission.model import Mission
from designer.planning.dwell import Rates, rates

#: Points of (0, h] at which the condition defining r_* is imposed (it grows smoothly with s).
ENTRY_SAMPLES = 64


@dataclass(frozen=True)
class ComponentLaw:
    """The component-wise bound on ‖e1‖ of a mission's held correction (module docstring).

    period : float, s, the control period h
    beta : float, the contraction per period, max_i β_i(h), in [0, 1)
    floor : float, m, R_c = √(Σ_i (2ḡ φ_i(h))²)
    entry : float, m, r_*: from it on, a period with the correction held grows ‖e1‖ no more than
        the growth law
    """

    period: float
    beta: float
    floor: float
    entry: float

    @property
    def rate(self) -> float:
        """1/s, the rate ``−ln β / h`` at which the stretch's start term decays."""
        return -math.log(self.beta) / self.period if self.beta > 0.0 else math.inf

    def within(self, start: float, periods) -> np.ndarray | float:
        """The bound on ‖e1‖ (m) in period ``periods`` (≥ 0, whole) of a stretch of certain GPS that
        began with ‖e1‖ ≤ ``start`` (m) at its first sample."""
        return np.sqrt(self.beta ** (2.0 * np.asarray(periods, float)) * start**2 + self.floor**2)

    def entering(self, window: float) -> float:
        """The bound (m) a stretch without certainty grows from, after certain GPS whose last control
        period had ‖e1‖ ≤ ``window`` (m): the held period that straddles the change adds R_c."""
        return max(math.sqrt(window**2 + self.floor**2), self.entry)


def _phi(a: np.ndarray, s) -> np.ndarray:
    """``φ_i(s) = (e^{a_i s} − 1)/a_i`` (``s`` where ``a_i = 0``), shape (n,) or (len(s), n)."""
    s = np.asarray(s, float)[..., None]
    safe = np.where(a == 0.0, 1.0, a)
    return np.where(a == 0.0, s, np.expm1(a * s) / safe)


def _grown(r: Rates, rho: float, s: np.ndarray) -> np.ndarray:
    """The growth law's bound on ‖e1‖ (m) after ``s`` s without GPS from ``rho`` (m)."""
    return np.sqrt(2.0 * np.asarray(r.growth(0.5 * rho**2, s), float))


def _entry(r: Rates, a: np.ndarray, h: float) -> float:
    """r_*: the least ρ with ρ² + R_c(s)² ≤ G_s(ρ)² on (0, h], by bisection (the condition only
    gets easier as ρ grows, for both growth laws with a growth rate ≥ 0)."""
    s = np.linspace(h / ENTRY_SAMPLES, h, ENTRY_SAMPLES)
    Rc2 = (2.0 * r.gbar * _phi(a, s)) ** 2
    Rc2 = Rc2.sum(axis=1)
    holds = lambda rho: bool(np.all(rho**2 + Rc2 <= _grown(r, rho, s) ** 2))  # noqa: E731
    lo, hi = 0.0, math.sqrt(Rc2[-1]) + r.gbar * h
    while not holds(hi):
        lo, hi = hi, 2.0 * hi
    if holds(0.0):
        return 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    return hi


def component_law(mission: Mission) -> ComponentLaw | None:
    """The component-wise law of ``mission``'s digital loop, or None where it does not apply
    (continuous loop, A or k1 not diagonal, β_i(h) outside [0, 1), a negative growth rate)."""
    if mission.simulation.loop != "digital":
        return None
    A, k1 = np.array(mission.A, float), np.array(mission.k1, float)
    if np.any(A != np.diag(np.diag(A))) or np.any(k1 != np.diag(np.diag(k1))):
        return None
    r, h = rates(mission), mission.simulation.control_period
    if r.grow < 0.0:
        return None
    a, k = np.diag(A), np.diag(k1)
    phi = _phi(a, h)
    beta = np.exp(a * h) - k * phi
    if np.any(beta < 0.0) or np.any(beta >= 1.0):
        return None
    floor = float(np.sqrt(np.sum((2.0 * r.gbar * phi) ** 2)))
    return ComponentLaw(h, float(beta.max()), floor, _entry(r, a, h))
