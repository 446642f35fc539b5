"""What a lagged vehicle adds to the certified bound (``vehicle:``, designer.simulation.loop).

The vehicle's velocity ``v`` follows the held command ``u_k`` through a first-order loop,
``τ v̇ = sat(u_k − v)`` (the saturation keeps ``‖v̇‖ ≤ a_max``), from ``v(0) = u(0)``; the plant is
``ẋ = A x + v + g``. The observer integrates the same vehicle model from the same command,
``x̂̇ = A x̂ + v + v_r`` (the model is exact, so its velocity is the plant's).

**1. e1 is the paper's.** ``ė1 = ẋ − x̂̇ = A e1 + g − v_r``: v cancels, saturated or not. The dwell
bounds, the floor R and rate ℓ of the hold, the sliding gain ``ḡ`` (the mission's, as before) and
the growth without GPS are unchanged. Treating the lag as an extra disturbance ``ḡ' = ḡ + sup‖v − u‖``
instead would not do: when GPS returns the command jumps by ``v_r = k1 e1 + ḡ sgn(e1)``, up to
``κ1 √(2V_u) + ḡ√n`` (2.09 m/s on paper.yaml, twenty times its ḡ = 0.104 m/s), and ``sgn(e1)`` makes
``u̇`` unbounded, so ``sup‖v − u‖ ≤ τ sup‖u̇‖`` is infinite and ``ḡ'`` with it.

**2. The lag shows in e2 = x̂ − x̄_d.** The command carries a feed-forward of the known lag,
``u_k = c_k − A x̂_k − k2 e2_k − v_r,k + τ φ_k`` with the chord ``c_k = (x̄_d(t_{k+1}) − x̄_d(t_k))/h``
(the digital loop's feed-forward, designer.simulation.loop) and ``φ_k = (c_{k+1} − c_k)/h − A c_k``
(``Δc/h − A Δx̄_d/h`` over the coming period). Let ``x̂ⁱ`` be the ideal vehicle's estimate (``v = u``,
no feed-forward) under the same sequence ``v_r,k``; its ``e2ⁱ`` is the hold's (designer.prove.certificate:
it does not depend on ``v_r``, and ``‖e2ⁱ‖ ≤ E`` there). With ``δ = x̂ − x̂ⁱ`` (``e2 = e2ⁱ + δ``,
``δ_0 = 0``) and ``ρ_k = c_k − A x̂ⁱ_k − k2 e2ⁱ_k`` (so ``uⁱ_k = ρ_k − v_r,k`` and
``u_k = uⁱ_k − (A + k2)δ_k + τφ_k``), let ``m = v − ρ_k`` on ``[t_k, t_{k+1})``. While the
saturation does not bind::

    δ̇ = A δ + m + v_r,k,     τ ṁ = −m − v_r,k − (A + k2) δ_k + τ φ_k,     m(t_k⁺) = m(t_k⁻) − Δρ_k

and ``Δρ_{k+1} = h φ_k + ε_k`` exactly, ``ε_k = −(A + k2)Δe2ⁱ_k`` (``x̂ⁱ = x̄_d + e2ⁱ``). The sliding
term enters as a bounded level ``v_r,k``, not through its derivative: no boundary layer is needed
(with ``z = δ + τ m``, ``ż = A δ − (A + k2)δ_k``: v_r cancels in z, and ``δ = z − τ m`` is of
order ``τ‖v_r‖``). Without the feed-forward the reference's acceleration would drive δ as
``τ/λ(k2)·(a + αv)`` (0.17 m at 10 m/s²); with it, φ's drive cancels to first order in h.

The start ``v(0) = u(0)`` gives ``m(0) = u_0 − ρ_0 = −v_r,0 + τφ_0``. For ``φ_0 = 0`` (a
reference that starts at rest) that is the rest point of the system under the constant input
``v_r,0`` (``δ = 0, m = −v_r,0``: ``δ̇ = ṁ = 0``), so the run is the response to the input sequence
extended by ``v_r,j = v_r,0`` for ``j < 0`` (and ``φ = ε = 0``); the uniform bound below takes it so
(``B ≥ ‖v_r,0‖``). designer.prove.lagtrack counts the ``τφ_0`` part as an initial state as well.

**3. One period exactly.** On ``ξ = (δ, m)`` with the held ``(δ_k, v_r,k, φ_k)`` as constant states,
the ODE is linear, ``d/dt (ξ, δ_k, v_r, φ) = N (ξ, δ_k, v_r, φ)``; ``e^{Nh}`` gives
``ξ_{k+1}⁻ = Φ ξ_k⁺ + Γ v_r,k + Γ_φ φ_k`` and ``ξ_{k+1}⁺ = ξ_{k+1}⁻ + J Δρ_{k+1}``, ``J = (0, −I)``,
that is ``ξ_{k+1}⁺ = Φ ξ_k⁺ + Γ v_r,k + (Γ_φ + hJ) φ_k + J ε_k``. For any output ``X ξ``::

    ‖X ξ_k⁺‖ ≤ G_X B + K_X Q + H_X D,    G_X = Σ_i ‖X Φ^i Γ‖,  K_X = Σ_i ‖X Φ^i (Γ_φ + hJ)‖,  H_X = Σ_i ‖X Φ^i J‖

(peak-to-peak gains over ``i ≥ 0``, summed until ``‖Φ^N‖ = q ≤`` :data:`TAIL`, the tail bounded by
``‖X‖ q/(1 − q) Σ_{l<N} ‖Φ^l Y‖``; infinite when Φ has an eigenvalue of modulus ≥ 1), with
``B ≥ ‖v_r,k‖``, ``Q ≥ ‖φ_k‖``, ``D ≥ ‖ε_k‖``:

- ``B = max(κ1 √(2V_u) + ḡ√n, ‖v_r,0‖)``: ``‖sgn(e1)‖ ≤ √n``, and ``‖e1‖ ≤ √(2V_u)`` while the
  certificate holds (``V̄ ≤ V_u``; at the first moment it would fail the bound still held, so it never fails).
- ``Q = a + α v`` (α = ‖A‖, v and a the reference's peak speed and acceleration: ``c_{k+1} − c_k`` is the
  mean over a period of ``ẋ̄_d(t + h) − ẋ̄_d(t)``, at most ``a h``, and ``‖c_k‖ ≤ v``).
- ``D = ‖A + k2‖ (h‖k2‖E + (h²/2)(αγ(v + ‖k2‖E) + a))``: ``Δe2ⁱ_k`` integrates the hold's
  ``ė2ⁱ = A w + c_k − ẋ̄_d − k2 e2ⁱ_k`` (``‖w(s)‖ ≤ sγ(v + ‖k2‖E)``, γ = e^{αh}) over a period, where
  the chord's term integrates to 0 (the ``a`` term is kept: a bound that the chord only tightens).

Outputs: ``δ_k = [I 0] ξ_k⁺`` (``Δ_s``), ``m_k⁺ = [0 I] ξ_k⁺`` (``M_s``) and the command gap at a
sample ``u_k − v(t_k) = [−(A + k2)  −I] ξ_k⁺ − v_r,k + τφ_k`` (``W = … + B + τQ``).

**4. Between samples.** ``u_k − v`` decays as ``e^{−s/τ}``, so ``‖u − v‖ ≤ W`` at all times; ``m`` runs
from ``m_k⁺`` towards ``−v_r,k − (A + k2)δ_k + τφ_k``, so ``‖m‖ ≤ M = max(M_s, B + ‖A + k2‖Δ_s + τQ)``;
and by Grönwall ``‖δ(t_k + s)‖ ≤ γ Δ_s + hγ(M + B) = Δ``.

**5. Saturation.** ``‖v̇‖ = ‖u − v‖/τ ≤ W/τ``. When ``W ≤ τ a_max`` the saturation never binds
(at the first moment it would, ``‖u − v‖ ≤ W`` still held), the system is the linear one above,
and ``‖e2‖ ≤ E + Δ`` at all times. When ``W > τ a_max`` nothing is certified (:meth:`Lag.e2`
is infinite): the vehicle cannot follow the command's jumps within the model. The certificate
carries ``E + Δ`` wherever it carried the hold's ``E`` (the error radius ``r̄1 + ‖e2‖`` and
``V̄ = ½r̄1² + ½‖e2‖²``).

**6. Followed in time.** ``B`` is the GPS return's jump, but ``v_r,k = 0`` wherever the flag surely
says no GPS, and ``‖v_r,k‖ ≤ κ1 r̄1(t_k) + ḡ√n`` with the certificate's own ``r̄1`` elsewhere. The
same sums taken as a convolution over the mission's samples give ``Δ_k`` and ``W_k`` per control
period (designer.prove.lagtrack, which also proves the loop between ``r̄1`` and ``Δ_k``); the
certificate uses them where they verify, this uniform ``Δ`` (a valid bound whenever ``V̄ ≤ V_u``)
otherwise, and the certified NLP a smooth envelope of ``Δ_k`` in ``X_a`` (lagtrack.Envelope).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from designer.mission.model import Mission

#: ‖Φ^N‖ at which the gains' sums stop (the rest is bounded, module docstring §3), and the most terms.
TAIL = 1e-9
MAX_TERMS = 2_000_000


@dataclass(frozen=True)
class Gains:
    """Peak-to-peak gains of one output ``X`` of the lag's sampled system (module docstring §3).

    level : float, G_X, per m/s of ``B ≥ ‖v_r,k‖``
    feed : float, K_X, per m/s² of ``Q ≥ ‖φ_k‖``
    jump : float, H_X, per m/s of ``D ≥ ‖ε_k‖``
    """

    level: float
    feed: float
    jump: float

    def bound(self, level: float, feed: float, jump: float) -> float:
        """The bound ``G level + K feed + H jump`` on the output (m or m/s)."""
        return self.level * level + self.feed * feed + self.jump * jump


@dataclass(frozen=True)
class Lag:
    """The lagged vehicle's constants for a mission's digital loop (module docstring).

    tau : float, s, the velocity loop's time constant
    a_max : float, m/s², the vehicle's acceleration bound
    period : float, s, the control period h
    delta, m, gap : Gains of δ_k (m), m_k⁺ (m/s) and the command gap u_k − v(t_k) less v_r,k (m/s)
    level : float, m/s, B ≥ ‖v_r,k‖ (and ≥ ‖v_r,0‖, the mission's initial error)
    alpha, gamma, k2_norm, closed : ‖A‖ (1/s), e^{‖A‖h}, ‖k2‖ (1/s), ‖A + k2‖ (1/s)
    """

    tau: float
    a_max: float
    period: float
    delta: Gains
    m: Gains
    gap: Gains
    level: float
    alpha: float
    gamma: float
    k2_norm: float
    closed: float

    def jump(self, speed: float, accel: float, e2_hold: float) -> float:
        """D ≥ ‖ε_k‖ = ‖(A + k2)Δe2ⁱ_k‖ (m/s) for a reference within ``speed`` (m/s) and ``accel``
        (m/s²) and the hold's ``‖e2ⁱ‖ ≤ e2_hold`` (m)."""
        h = self.period
        de2 = h * self.k2_norm * e2_hold + 0.5 * h * h * (self.alpha * self.gamma * (speed + self.k2_norm * e2_hold) + accel)
        return self.closed * de2

    def inputs(self, speed: float, accel: float, e2_hold: float) -> tuple[float, float, float]:
        """The bounds (B, Q, D) the gains multiply; ``Q = a + α v ≥ ‖φ_k‖``."""
        return self.level, accel + self.alpha * speed, self.jump(speed, accel, e2_hold)

    def command_gap(self, speed: float, accel: float, e2_hold: float) -> float:
        """W ≥ ‖u − v‖ (m/s) at every moment while the saturation does not bind."""
        inputs = self.inputs(speed, accel, e2_hold)
        return self.gap.bound(*inputs) + self.level + self.tau * inputs[1]

    def e2(self, speed: float, accel: float, e2_hold: float, saturation: bool = True) -> float:
        """Δ ≥ ‖δ‖ (m), what the lag adds to the hold's bound on ‖e2‖; infinite when the vehicle's
        ``a_max`` is below ``W/τ`` (the saturation could bind), unless ``saturation`` is False (the
        figure the bound would have without the saturation: a starting guess, designer.prove.lagtrack)."""
        if saturation and self.command_gap(speed, accel, e2_hold) > self.tau * self.a_max:
            return math.inf
        inputs = self.inputs(speed, accel, e2_hold)
        d_s = self.delta.bound(*inputs)
        M = max(self.m.bound(*inputs), self.level + self.closed * d_s + self.tau * inputs[1])
        h = self.period
        return self.gamma * d_s + h * self.gamma * (M + self.level)

    def a_needed(self, speed: float, accel: float, e2_hold: float) -> float:
        """The least vehicle ``a_max`` (m/s²) under which the saturation never binds, W/τ."""
        return self.command_gap(speed, accel, e2_hold) / self.tau


def period_maps(A: np.ndarray, k2: np.ndarray, tau: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Φ, Γ, Γ_φ of one control period (module docstring §3):
    ``ξ_{k+1}⁻ = Φ ξ_k⁺ + Γ v_r,k + Γ_φ φ_k``, shapes (2n, 2n), (2n, n), (2n, n), from the
    exponential of the augmented linear ODE (held δ_k, v_r,k, φ_k as constant states)."""
    n = A.shape[0]
    I, Z = np.eye(n), np.zeros((n, n))
    N = np.block([
        [A, I, Z, I, Z],
        [Z, -I / tau, -(A + k2) / tau, -I / tau, I],
        [Z, Z, Z, Z, Z],
        [Z, Z, Z, Z, Z],
        [Z, Z, Z, Z, Z],
    ])
    E = expm(N * h)[: 2 * n]
    Phi = E[:, : 2 * n].copy()
    Phi[:, :n] += E[:, 2 * n : 3 * n]  # the held δ_k starts equal to δ
    return Phi, E[:, 3 * n : 4 * n].copy(), E[:, 4 * n :].copy()


def powers(Phi: np.ndarray) -> tuple[np.ndarray, float] | None:
    """``Φ^i`` for ``i < N``, stacked (shape (N, 2n, 2n)), with ``N`` the first multiple of 256 at
    which ``q = ‖Φ^N‖ ≤`` :data:`TAIL`, and ``q``; None when Φ is not stable (the powers would not decay)."""
    if not np.max(np.abs(np.linalg.eigvals(Phi))) < 1.0:
        return None
    out, P = [], np.eye(Phi.shape[0])
    for i in range(MAX_TERMS):
        if i % 256 == 0 and np.linalg.norm(P, 2) <= TAIL:
            break
        out.append(P)
        P = Phi @ P
    q = float(np.linalg.norm(P, 2))
    return (np.array(out), q) if q < 1.0 else None


def _norms(M: np.ndarray) -> np.ndarray:
    return np.linalg.norm(M, 2, axis=(1, 2))


def gains(Phi: np.ndarray, inputs: tuple[np.ndarray, np.ndarray, np.ndarray],
          outputs: tuple[np.ndarray, ...]) -> tuple[Gains, ...]:
    """The :class:`Gains` of each output matrix ``X`` for the inputs ``(Γ, K, J)``: the sums of
    ``‖X Φ^i Γ‖``, ``‖X Φ^i K‖`` and ``‖X Φ^i J‖`` over ``i ≥ 0`` (tails bounded); all infinite
    when Φ is not stable."""
    stacked = powers(Phi)
    if stacked is None:
        return tuple(Gains(math.inf, math.inf, math.inf) for _ in outputs)
    stack, q = stacked  # Φ^i, i < N
    own = [_norms(stack @ Y) for Y in inputs]
    tail = q / (1.0 - q)
    out = []
    for X in outputs:
        g, f, j = (_norms(X @ stack @ Y) for Y in inputs)
        x = float(np.linalg.norm(X, 2))
        out.append(Gains(float(g.sum() + x * tail * own[0].sum()), float(f.sum() + x * tail * own[1].sum()),
                         float(j.sum() + x * tail * own[2].sum())))
    return tuple(out)


@functools.lru_cache(maxsize=32)
def _cached(A: tuple, k2: tuple, tau: float, h: float) -> tuple[Gains, Gains, Gains]:
    A_, k2_ = np.array(A, float), np.array(k2, float)
    n = A_.shape[0]
    Phi, Gamma, Gamma_phi = period_maps(A_, k2_, tau, h)
    J = np.vstack([np.zeros((n, n)), -np.eye(n)])
    outputs = (np.hstack([np.eye(n), np.zeros((n, n))]), np.hstack([np.zeros((n, n)), np.eye(n)]),
               np.hstack([-(A_ + k2_), -np.eye(n)]))
    return gains(Phi, (Gamma, Gamma_phi + h * J, J), outputs)


def lag_constants(mission: Mission) -> Lag | None:
    """The :class:`Lag` of ``mission``'s vehicle (None for the ideal agent)."""
    vehicle = mission.vehicle
    if vehicle is None:
        return None
    h, n = mission.simulation.control_period, mission.n
    A, k1, k2 = (np.array(x, float) for x in (mission.A, mission.k1, mission.k2))
    delta, m, gap = _cached(mission.A, mission.k2, vehicle.velocity_lag, h)
    gbar = mission.disturbance.gbar
    start = lag_start(mission)
    level = float(np.linalg.norm(k1, 2)) * math.sqrt(2.0 * mission.V_u) + gbar * math.sqrt(n)
    alpha = float(np.linalg.norm(A, 2))
    return Lag(vehicle.velocity_lag, vehicle.a_max, h, delta, m, gap, max(level, start), alpha,
               math.exp(alpha * h), float(np.linalg.norm(k2, 2)), float(np.linalg.norm(A + k2, 2)))


def lag_start(mission: Mission) -> float:
    """``‖v_r,0‖`` (m/s), the first sample's correction from the mission's initial error (taken as
    with GPS: without it v_r,0 = 0, which this bounds too)."""
    e1 = np.subtract(mission.x0, mission.x_hat0)
    k1 = np.array(mission.k1, float)
    return float(np.linalg.norm(k1 @ e1 + mission.disturbance.gbar * np.sign(e1)))
