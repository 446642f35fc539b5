"""The lag's bound followed in time: ``Δ_k`` per control period instead of one ``Δ`` (designer.prove.lag).

designer.prove.lag bounds ``δ = x̂ − x̂ⁱ`` (what the lagged vehicle adds to e2) by peak-to-peak gains
times one level ``B ≥ ‖v_r,k‖`` for the whole mission, and ``B = κ1 √(2V_u) + ḡ√n`` is the GPS return's
jump: about 2 m/s on paper.yaml, so ``Δ ≈ 0.17`` m everywhere, deep in ``X_a`` and at the end of a stay
in ``X_u`` alike. But the input ``v_r,k = k1 e1(t_k) + ḡ sgn(e1(t_k))`` is known far better than that,
sample by sample:

- ``v_r,k = 0`` when the flag read at ``t_k`` says no GPS, which it surely does when the reference
  lies outside ``X_a`` by more than ``r̄1(t_k) + ‖e2(t_k)‖``'s bound (the agent is within that of it);
- else ``‖v_r,k‖ ≤ B_k = κ1 r̄1(t_k) + ḡ√n``, with ``r̄1`` the certificate's own bound on ``‖e1‖``
  (``e1`` does not depend on the lag, designer.prove.lag §1).

**The bound.** From lag.py §3, ``ξ_k⁺ = Φ^k ξ_0⁺ + Σ_{i<k} Φ^i (Γ v_r,k−1−i + (Γ_φ + hJ) φ + J ε)`` with
``ξ_0⁺ = (0, −v_r,0 + τφ_0)`` (``v(0) = u(0)``, the feed-forward included; lag.py's rest point
at the start holds for ``φ_0 = 0`` only). For each output ``X``::

    ‖X ξ_k⁺‖ ≤ z_k + Σ_{i<min(k,N)} g_i B_{k−1−i} + g_tail B̂ + K_X Q + H_X D
    z_k = min(s_k (‖v_r,0‖ + τ‖φ_0‖),  (Σ_{i≥k} g_i) ‖v_r,0‖ + s_k τ‖φ_0‖)

with ``g_i = ‖X Φ^i Γ‖``, ``s_k = ‖X Φ^k [0; I]‖`` (for ``k ≥ N``, ``‖X‖ q max_{l<N} ‖Φ^l [0; I]‖``,
since ``Φ^k = Φ^{k−N} Φ^N``, ``‖Φ^N‖ = q``, and each ``‖Φ^{k−N}[0;I]‖`` is again bounded this way);
the second form of ``z_k`` writes ``ξ_0⁺ = ξ* + (0, τφ_0)`` with ``ξ* = (0, −v_r,0) = Σ_{i≥0} Φ^i Γ v_r,0``
(lag.py §2: the rest point under the constant input ``v_r,0``), so that ``Φ^k ξ* = Σ_{i≥k} Φ^i Γ v_r,0``;
``g_tail = ‖X‖ q/(1 − q) Σ_{l<N} ‖Φ^l Γ‖ ≥ Σ_{i≥N} g_i``, ``B̂ = max_j B_j``, and the feed and jump
terms as in lag.py (``Q``, ``D`` uniform: their share is below a millimetre). The sum is a discrete
convolution, done by FFT (scipy.signal.fftconvolve); its rounding error (of order ``10⁻¹⁶ Σg·B̂``) is
covered by adding :data:`ROUNDING` ``· Σg · B̂``. The outputs are lag.py's: ``δ_k`` (``Δ_s,k``), ``m_k⁺``
(``M_s,k``) and the command gap ``W_k = ‖[−(A + k2)  −I] ξ_k⁺‖ + B_k + τQ``; between samples (lag.py §4)
``M_k = max(M_s,k, B_k + ‖A + k2‖ Δ_s,k + τQ)`` and ``Δ_k = γ Δ_s,k + hγ (M_k + B_k)`` bound ``‖δ‖`` on
``[t_k, t_{k+1})``, and ``W_k ≤ τ a_max`` at every sample keeps the saturation from binding (lag.py §5);
where it fails, ``Δ`` is infinite from that period on.

**Soundness of the loop with the certificate.** ``r̄1`` depends on the certificate's flag, which
depends on the bound on ``‖e2‖``, which now depends on ``r̄1``. The certificate therefore *verifies a
candidate* (designer.prove.certificate): given per-period ``Δ^c``, it propagates ``r̄1`` with
``‖e2‖ ≤ E_k + Δ^c_k``; this module computes ``Δ_k`` from that ``r̄1`` (classifying the samples with
``E + Δ^c``); if ``Δ_k ≤ Δ^c_k`` in every period the candidate holds. By induction over the samples:
if every bound holds before ``t_k``, then ``r̄1(t_k)`` and the flag's classification at ``t_k`` hold
(``δ(t_k)`` is fixed by the inputs before ``t_k``: ``‖δ(t_k)‖ ≤ Δ_s,k ≤ Δ^c_k``), so ``B_j`` bounds
``‖v_r,j‖`` for ``j ≤ k``, and ``‖δ‖ ≤ Δ_k ≤ Δ^c_k`` over period ``k``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import fftconvolve

from designer.mission.model import Mission
from designer.planning.phases import Design
from designer.planning.trajectory import reference
from designer.prove.lag import Lag, lag_start, period_maps, powers

#: Relative allowance for the FFT convolution's rounding, times Σg·B̂ (its error is ~1e-16 of that).
ROUNDING = 1e-9


@dataclass(frozen=True)
class Responses:
    """Norms of the impulse responses of the lag's sampled system (module docstring), for the
    outputs δ, m⁺ and the command gap (rows 0, 1, 2).

    level : ndarray, shape (3, N), ``g_i = ‖X Φ^i Γ‖`` (m per m/s, m/s per m/s)
    start : ndarray, shape (3, N), ``s_i = ‖X Φ^i [0; I]‖``
    level_tail : ndarray, shape (3,), ``≥ Σ_{i≥N} g_i``
    start_tail : ndarray, shape (3,), ``≥ s_k`` for every ``k ≥ N``
    level_peak : ndarray, shape (3,), ``‖X‖ max_{l<N} ‖Φ^l Γ‖ ≥ g_i / q^{⌊i/N⌋}`` for every ``i``
    q : float, ``‖Φ^N‖``
    """

    level: np.ndarray
    start: np.ndarray
    level_tail: np.ndarray
    start_tail: np.ndarray
    level_peak: np.ndarray
    q: float


@functools.lru_cache(maxsize=8)
def responses(A: tuple, k2: tuple, tau: float, h: float) -> Responses | None:
    """The :class:`Responses` of the loop ``(A, k2)`` (tuples of rows) at lag ``tau`` (s) and
    period ``h`` (s); None when the period map is not stable."""
    A_, k2_ = np.array(A, float), np.array(k2, float)
    n = A_.shape[0]
    Phi, Gamma, _ = period_maps(A_, k2_, tau, h)
    stacked = powers(Phi)
    if stacked is None:
        return None
    stack, q = stacked
    S = np.vstack([np.zeros((n, n)), np.eye(n)])
    norms = lambda M: np.linalg.norm(M, 2, axis=(1, 2))  # noqa: E731
    own_level, own_start = norms(stack @ Gamma), norms(stack @ S)
    outputs = (np.hstack([np.eye(n), np.zeros((n, n))]), np.hstack([np.zeros((n, n)), np.eye(n)]),
               np.hstack([-(A_ + k2_), -np.eye(n)]))
    level = np.array([norms(X @ stack @ Gamma) for X in outputs])
    start = np.array([norms(X @ stack @ S) for X in outputs])
    x = np.array([float(np.linalg.norm(X, 2)) for X in outputs])
    return Responses(level, start, x * q / (1.0 - q) * own_level.sum(), x * q * own_start.max(),
                     x * own_level.max(), q)


def followed(lag: Lag, resp: Responses | None, levels: np.ndarray, start: tuple[float, float], feed: float,
             jump: float) -> tuple[np.ndarray, np.ndarray]:
    """``Δ_k`` (m) and ``W_k`` (m/s) for every control period ``k`` (module docstring).

    levels : ndarray, shape (P,), m/s, ``B_k ≥ ‖v_r,k‖`` at each sample
    start : (float, float), m/s, ``‖v_r,0‖`` and ``τ‖φ_0‖`` (:func:`initial_m`)
    feed, jump : ``Q ≥ ‖φ_k‖`` (m/s²) and ``D ≥ ‖ε_k‖`` (m/s)
    Returns two arrays of shape (P,); ``Δ_k`` is infinite from the first period whose ``W_k`` exceeds
    ``τ a_max`` (the saturation could bind), and everywhere when the period map is not stable.
    """
    P = levels.size
    if resp is None:
        return np.full(P, math.inf), np.full(P, math.inf)
    B = np.asarray(levels, float)
    top = float(B.max()) if P else 0.0
    out = []
    for row, gains in enumerate((lag.delta, lag.m, lag.gap)):
        g = resp.level[row]
        conv = np.zeros(P)
        if P > 1:
            conv[1:] = np.maximum(fftconvolve(B[:-1], g[: P - 1])[: P - 1], 0.0)
        conv += ROUNDING * float(g.sum()) * top + resp.level_tail[row] * top
        s, rest = np.full(P, resp.start_tail[row]), np.full(P, resp.level_tail[row])
        n = min(P, g.size)
        s[:n] = resp.start[row][:n]
        rest[:n] += (g.sum() - np.concatenate([[0.0], np.cumsum(g)[:-1]]))[:n]
        # ξ_0⁺ = ξ* + (0, τφ_0), ξ* = Σ_i Φ^i Γ v_r,0 (the rest point of v_r,0): either way of bounding it
        first = np.minimum(s * (start[0] + start[1]), rest * start[0] + s * start[1])
        out.append(first + conv + gains.feed * feed + gains.jump * jump)
    d_s, m_s, gap = out
    W = gap + B + lag.tau * feed
    M = np.maximum(m_s, B + lag.closed * d_s + lag.tau * feed)
    delta = lag.gamma * d_s + lag.period * lag.gamma * (M + B)
    over = np.flatnonzero(W > lag.tau * lag.a_max)
    if over.size:
        delta[over[0]:] = math.inf
    return delta, W


def sample_levels(mission: Mission, design: Design, t: np.ndarray, r1: np.ndarray, e2: np.ndarray,
                  period: float) -> np.ndarray:
    """``B_k`` (m/s) at the samples ``t_k = k h``, one per control period of ``e2``.

    t, r1 : ndarray, shape (K,), the certificate's grid (s) and its bound on ‖e1‖ there (m)
    e2 : ndarray, shape (P,), m, the bound on ‖e2‖ within each control period (the candidate's)
    ``r̄1(t_k)`` is the larger of the grid values around ``t_k`` (the bound on a step is the larger of
    its ends: it grows without GPS and falls with it); ``B_k = 0`` where the reference is outside
    ``X_a`` by more than ``r̄1(t_k) + e2_k`` (the flag surely says no GPS), else ``κ1 r̄1(t_k) + ḡ√n``.
    """
    P = e2.size
    ts = np.arange(P) * period
    hi = np.clip(np.searchsorted(t, ts), 0, t.size - 1)
    lo = np.clip(hi - 1, 0, t.size - 1)
    r = np.maximum(r1[lo], r1[hi])
    out = mission.gps.signed_distance(reference(design, mission.path, np.minimum(ts, t[-1]))[0][:, : mission.p])
    kappa1 = float(np.linalg.norm(np.array(mission.k1, float), 2))
    B = kappa1 * r + mission.disturbance.gbar * math.sqrt(mission.n)
    return np.where(out > r + e2, 0.0, B)


def initial_m(mission: Mission, design: Design, lag: Lag) -> tuple[float, float]:
    """``‖v_r,0‖`` and ``τ‖φ_0‖`` (m/s), the parts of ``m_0⁺ = −v_r,0 + τ φ_0``, with the first period's
    ``φ_0 = (c_1 − c_0)/h − A c_0`` from the reference's chords (as the loop computes it)."""
    h = lag.period
    x = reference(design, mission.path, np.array([0.0, h, 2.0 * h]))[0]
    c = np.diff(x, axis=0) / h
    phi = (c[1] - c[0]) / h - np.array(mission.A, float) @ c[0]
    return lag_start(mission), lag.tau * float(np.linalg.norm(phi))


@dataclass(frozen=True)
class Envelope:
    """A smooth bound on ``‖δ‖`` at ``t`` s into a stay in ``X_a`` whose GPS is certain from its start,
    for the certified NLP (designer.planning.optimise.constraints.Radius)::

        Δ(t) ≤ r1_gain · r̄1_in · f(t) + level · c e^{−μ t} + floor,    f(t) = exp(−ν t²/(t + t0))

    ``r̄1_in`` (m) bounds ‖e1‖ at the stay's start, and over the stretch without certain GPS before it
    (the certificate's ``r̄1`` never falls there), and in the stay ``r̄1(t') ≤ r̄1_in e^{−ℓ t'} + R``
    (the NLP's decay). So every input of that stretch and of the stay is at most
    ``κ1 r̄1_in e^{−ℓ max(t', 0)} + low``, ``low = κ1 R + ḡ√n``; the older ones (at least ``s_U`` s
    before the stay: the least stay in ``X_u``, :func:`least_stay`) at most ``B_u``. In the
    convolution at sample ``k`` (``t = kh``)::

        Σ_i g_i B_{k−1−i} ≤ κ1 r̄1_in S_k + G low + B_u Σ_{i ≥ k + s_U/h} g_i,
        S_k = Σ_{i<k} g_i e^{−ℓ(k−1−i)h} + Σ_{i≥k} g_i ≤ G f((k−1)h)

    (``S_k`` stays near ``G`` until the inputs' decay shows, then falls at about ℓ: ``f`` is flat at 0
    and falls at ν < ℓ later; ``(ν, t0)`` by :func:`decay_envelope`), and ``Σ_{i≥s/h} g_i ≤ c₀ e^{−μ s}``
    (:func:`tail_envelope`), so ``c = c₀ e^{−μ s_U}``. Within the period ``[kh, (k+1)h)``,
    ``f((k−1)h) ≤ e^{2νh} f(t)`` since ``|d ln f/dt| ≤ ν`` (``r1_gain`` carries ``e^{2νh}``; for
    ``k = 0``, ``e^{2νh} f(t) ≥ 1``). All times γ, plus the period's excursion ``hγ(M + B_u)`` at the
    uniform bound's ``M``, the feed and jump terms and the sums' tails (in ``floor``). The mission's
    first stay also carries the start's ``τφ_0`` share (lagtrack's ``z_k``; zero for a reference that
    starts at rest): left to the certificate, which counts it.

    r1_gain : float, m per m of r̄1_in; nu : float, 1/s; t0 : float, s; level : float, m/s; c : float, s; mu : float,
    1/s; floor : float, m
    """

    r1_gain: float
    nu: float
    t0: float
    level: float
    c: float
    mu: float
    floor: float

    def __call__(self, r1_in, t, exp=np.exp):
        """The bound (m) for ``r̄1_in`` (m) at ``t`` s (CasADi, or numpy with ``exp=np.exp``)."""
        return self.r1_gain * r1_in * exp(-self.nu * t * t / (t + self.t0)) + self.level * self.c * exp(-self.mu * t) + self.floor


def tail_envelope(g: np.ndarray, q: float, h: float, shrink: float = 0.9) -> tuple[float, float]:
    """``(c, μ)`` with ``c e^{−μ s} ≥ Σ_{i ≥ s/h} g_i`` for every ``s ≥ 0`` over the stored terms
    (the rest, ``Σ_{i≥N}``, is the caller's ``g_tail``): ``μ`` is ``shrink`` times the decay rate
    ``−ln q/(N h)`` of the powers, and ``c = max_k e^{μkh} Σ_{i≥k} g_i`` (on ``((k−1)h, kh]`` the sum
    is ``Σ_{i≥k}``, and the envelope is least at ``kh``)."""
    N = g.size
    mu = shrink * (-math.log(q)) / (N * h)
    tails = np.cumsum(g[::-1])[::-1]
    return float(np.max(tails * np.exp(mu * h * np.arange(N)))), mu


def decay_envelope(g: np.ndarray, rate: float, h: float, shrink: float = 0.95) -> tuple[float, float]:
    """``(ν, t0)`` with ``S_k ≤ G f((k−1)h)`` for every ``k ≥ 1``, ``f(s) = exp(−ν s²/(s + t0))``
    (:class:`Envelope`; ``G = Σ g_i``, ``S_1 = G = f(0)G``), ``ν = shrink · rate``: ``t0`` is the least
    that holds at every stored ``k < N``, ``t0 = max_k (ν s_k²/L_k − s_k)``, ``L_k = −ln(S_k/G)``. Beyond
    ``N``, ``S_k ≤ e^{−rate(k−N)h} S_N`` (the stored terms' weights decay at ``rate``, the rest is the
    caller's ``g_tail``), and ``|d ln f/ds| ≤ ν < rate`` covers it."""
    N = g.size
    nu = shrink * rate
    weights = np.exp(-rate * h * np.arange(N))
    tails = np.cumsum(g[::-1])[::-1]
    S = np.concatenate([[0.0], fftconvolve(g, weights)[: N - 1]]) + tails  # S_k, k < N
    S = np.maximum(S, 0.0) * (1.0 + ROUNDING)
    G = float(tails[0])
    sk = (np.arange(2, N) - 1.0) * h
    L = -np.log(np.minimum(S[2:] / G, 1.0))
    if np.any(L <= 0.0):
        return 0.0, 1.0  # no decay to be seen: f ≡ 1
    return nu, float(max(0.0, np.max(nu * sk**2 / L - sk)))


def least_stay(mission: Mission, v_max: float, a_max: float) -> float:
    """A lower bound (s) on the time between two stays in ``X_a``: the reference leaves for the path
    and comes back, two rest-to-rest smoother-step legs of at least ``d`` (the path's least distance
    from ``X_a``, from 4096 samples less their spacing), each ``≥ max(15d/(8 v_max), √(10d/(√3 a_max)))``."""
    pts = mission.path.samples(4096)
    spacing = float(np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1))) if len(pts) > 1 else 0.0
    d = max(0.0, float(np.min(mission.gps.signed_distance(pts[:, : mission.p]))) - spacing)
    return 2.0 * max(15.0 * d / (8.0 * v_max), math.sqrt(10.0 * d / (math.sqrt(3.0) * a_max)))


def envelope(mission: Mission, lag: Lag, rate: float, floor_r1: float, speed: float, accel: float,
             e2_hold: float) -> Envelope | None:
    """The NLP's :class:`Envelope` of Δ for decay rate ``rate`` (1/s) and floor ``floor_r1`` (m) of
    ``r̄1``, a reference within ``speed`` (m/s) and ``accel`` (m/s²) and the hold's ``‖e2ⁱ‖ ≤ e2_hold``
    (m); None when the period map is not stable."""
    resp = responses(mission.A, mission.k2, lag.tau, lag.period)
    if resp is None:
        return None
    g, h, gamma, g_tail = resp.level[0], lag.period, lag.gamma, float(resp.level_tail[0])
    kappa1 = float(np.linalg.norm(np.array(mission.k1, float), 2))
    c, mu = tail_envelope(g, resp.q, h)
    nu, t0 = decay_envelope(g, rate, h)
    level, feed, jump = lag.inputs(speed, accel, e2_hold)
    G = float(g.sum())
    low = kappa1 * floor_r1 + mission.disturbance.gbar * math.sqrt(mission.n)
    d_s = lag.delta.bound(level, feed, jump)
    M = max(lag.m.bound(level, feed, jump), level + lag.closed * d_s + lag.tau * feed)
    rest = (G + g_tail) * low + lag.delta.feed * feed + lag.delta.jump * jump
    rest += (ROUNDING * G + 2.0 * g_tail) * level  # the FFT's allowance and the unstored terms (both sums)
    old = math.exp(-mu * least_stay(mission, speed, accel))
    return Envelope(gamma * kappa1 * G * math.exp(2.0 * nu * h), nu, t0, gamma * level, c * old, mu, gamma * rest + h * gamma * (M + level))
