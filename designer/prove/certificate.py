"""The certified accounting of a design (docs/design.md §5).

The paper counts segment A as time with GPS, yet its reference ends on the boundary of ``X_a``,
and the real agent — up to ``‖x − x̄_d‖ ≤ ‖e1‖ + ‖e2‖`` away from it — may already be outside.
The certified accounting counts every moment at which ``x̄_d`` is within the error radius ``r(V̄)``
of ``X_u`` as possibly without GPS, where the bound grows by the mission's growth bound (eq. 24 or
the sharp one of docs/design.md §2b; either also bounds the decay with GPS from above); only the rest
decays by eq. (22). By induction ``V(t) ≤ V̄(t)`` for every
disturbance within ``ḡ``, so ``V̄ ≤ V_u`` throughout proves the error bound: a design is certified
when its certified margin ``V_u − max V̄`` is not negative.

**What a certified design guarantees** (and what ``designer validate`` checks of it, designer.prove.validation).
For every disturbance signal with ``‖g(t)‖ ≤ ḡ``:

1. ``V(t) ≤ V̄_c(t) ≤ V_u`` at every moment of the mission (``V_below_certified``, ``V_below_V_u``);
2. wherever the certificate counts GPS as certain, the real agent is inside ``X_a``
   (``gps_where_certain``);
3. every real stay in ``X_u`` lasts at most its dwell bound (19) from the V it really starts with
   (``stays_in_X_u``): the stay lies within a stretch the certificate counts as possibly without GPS,
   over which ``V̄_c`` grows by the growth law from ``V̄_c ≥ V``, staying at or below ``V_u``.

It does not promise that each real stay in ``X_a`` lasts the (18) bound of the paper's switching rule:
near the boundary the agent, off its reference by up to the error radius, may enter ``X_a`` early
and be pulled out again by the correction while the reference is still outside, or leave before the
planned exit and slip back for a moment. None of that touches 1–3: ``V̄_c`` does not rely on (18),
it carries whatever V such a stay ends with into the stay that follows. So a stay in ``X_a`` shorter
than (18) asks is judged by what (18) is there to protect — the stay in ``X_u`` after it must keep
(19) from its real V (``stays_in_X_a``, reported with the number of such stays).

The radius: for unknown ``e2``, ``‖e1‖ + ‖e2‖ ≤ 2√V`` (docs/design.md §5, ``certificate: worst_case``).
But ``e2`` is not unknown: eq. (17) gives ``ė2 = −k2 e2`` with or without GPS, whatever the
disturbance, and the reference starts at ``x̂(0)``, so ``e2 ≡ 0`` and ``‖x − x̄_d‖ = ‖e1‖ ≤ √(2V)``
(``certificate: tracked``, the default). The difference matters at the start: the paper's
``x̂(0)`` lies 0.64 m inside the GPS disk, within ``2√V(0) = 0.77`` m but outside ``√(2V(0)) = 0.54`` m.

**The digital loop** (``simulation.loop: digital``, designer.simulation.loop). Observer and controller
run every ``h = 1/control_rate`` s; ``u``, ``v_r = k1 e1 + ḡ sgn(e1)`` and the GPS flag are held
until the next sample. Without GPS nothing changes (``ė1 = A e1 + g``). What the hold adds, with
``α = ‖A‖``, ``γ = e^{αh}``, ``P = A − k1``, ``π = ‖P‖``, ``κ1 = ‖k1‖``, ``b = ḡ(1 + √n)``:

*e2 is no longer zero.* On ``[t_k, t_k + h)`` the controller holds the feed-forward
``c_k = (x̄_d(t_{k+1}) − x̄_d(t_k))/h`` (the reference's mean velocity over the period), ``A x̂_k`` and
``k2 e2_k``. With ``w = x̂ − x̂_k`` (``ẇ = A w + c_k − k2 e2_k``, so ``‖w(s)‖ ≤ sγ(v + ‖k2‖ρ_k)``)::

    e2(t_k + s) = (I − s k2) e2_k + ∫₀ˢ A w + [s c_k − (x̄_d(t_k + s) − x̄_d(t_k))]

The bracket is the reference's distance from its chord: 0 at both ends of the period, and at most
``(a_k/2) s (h − s) ≤ a_k h²/8`` between (linear interpolation's error). So, with ``ρ_k ≥ ‖e2(t_k)‖``::

    ‖e2(t_k + s)‖ ≤ ‖I − s k2‖ ρ_k + (s²/2) αγ(v_k + ‖k2‖ρ_k) + a_k h²/8

with ``v_k, a_k`` the reference's peak speed and acceleration within the period. ``‖I − s k2‖`` is
convex in ``s``, so it is at most ``max(1, m2)``, ``m2 = ‖I − h k2‖``. From ``ρ_0 = 0`` (the
reference starts at ``x̂(0)``) the samples obey ``ρ_{k+1} = θ ρ_k + (h²/2)αγ v_k`` with
``θ = m2 + (h²/2)αγ‖k2‖`` (a linear filter, stable when ``θ < 1``; the chord cancels the reference's
acceleration at the samples), and within period ``k``
``‖e2‖ ≤ r2_k = ρ_k + (h²/2)αγ(v_k + ‖k2‖ρ_k) + a_k h²/8`` (when ``m2 ≤ 1``; else the hold is too slow
and nothing is certified). Roughly ``r2 ≈ h α v/(2 λ(k2)) + a h²/8``: 1.7 cm on the paper at 50 Hz
and 10 m/s, where holding ``ẋ̄_d(t_k)`` would give about ``h a/(2λ(k2))`` = 0.27 m at its 164 m/s².

*The held sliding term cancels g only down to a floor.* While the held flag says GPS, with
``E = e1(t_k)``, ``σ = sgn(E)`` and ``d = e1 − E``: ``ḋ = A d + P E + g − ḡσ``, so
``‖d‖ ≤ hγ(π‖E‖ + b) ≤ κ(π‖e1‖ + b)`` with ``κ = hγ/(1 − hγπ)`` (``‖E‖ ≤ ‖e1‖ + ‖d‖``). Then
``e1ᵀσ = ‖E‖₁ + dᵀσ ≥ ‖e1‖ − (1 + √n)‖d‖``, and for ``r = ‖e1‖``::

    d(½r²)/dt = e1ᵀ P e1 + e1ᵀ k1 d + e1ᵀ g − ḡ e1ᵀσ ≤ −(λ_a/2) r² + (κ1 r + b)‖d‖
    D⁺r ≤ −ℓ r + c + κ b²/r,     ℓ = λ_a/2 − κ π κ1,   c = κ b (π + κ1)

(``−λ_a/2 ≥ μ(P)`` under either bound). Let ``R`` solve ``ℓR² = cR + κb²``. For ``r ≥ R``,
``κb²/r ≤ κb²/R = ℓR − c``, so ``D⁺r ≤ −ℓ(r − R)``: ``r(t) ≤ R + max(r(t_a) − R, 0)·e^{−ℓ(t − t_a)}``.
The floor ``R`` is of order ``b√(h/ℓ)`` — a Lyapunov argument cannot see that the sign errors
of the true chattering alternate (its band is of order ``ḡ√n·h``), so this is conservative.

*The flag is sampled.* A step counts as with GPS only if the reference is deep enough at every
grid point from one control period before the step to its end (the sample that decides the flag
may lie up to ``h`` before the step), against the largest radius of that window. On a step that
is not certain, e1 is carried by the growth law from ``max(r, R)``, and never below that start
(with GPS held, ``D⁺r ≤ 0`` above ``R``, so ``D⁺r ≤ max(growth rate, 0)`` whatever the flag).
``V̄ = ½ r̄1² + ½ r2²``, and the radius is ``r̄1 + r2`` (``tracked``) or ``2√V̄`` (``worst_case``).

*Component by component.* Where ``A`` and ``k1`` are diagonal, designer.prove.components follows each
component of e1 through the held periods and finds a floor ``R_c`` of order ``ḡh√n`` (0.36 mm on the
paper at 1 kHz, against ``R`` = 6.0 mm). Both arguments hold at once, so the certificate carries the
smaller of the two bounds at every step: on a stretch of certain GPS, also ``√(β^{2j} r_0² + R_c²)``
in its ``j``-th control period from its first sample (``r_0`` the bound over the period before the
stretch); off it, the growth law from ``max(r̄1, r_*)`` (from ``√(r_w² + R_c²)`` at the first step
after certain GPS), whichever of that and the norm argument's start is smaller.

*A lagged vehicle* (``vehicle:``) leaves e1 as it is and adds ``Δ`` to the bound on ‖e2‖
(designer.prove.lag): ``r2`` becomes ``r2 + Δ`` in the radius and in ``V̄``. ``Δ`` is followed in
time, ``Δ_k`` per control period from the certificate's own ``r̄1`` at the samples and the flag
(designer.prove.lagtrack), where such a candidate verifies; else it is the uniform bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.signal import lfilter

from designer.mission.model import Mission
from designer.planning.dwell import expm1_ratio, rates
from designer.planning.phases import Design
from designer.planning.trajectory import reference, velocity
from designer.prove.components import ComponentLaw, component_law
from designer.prove.heldpass import e2_windows, held_radii
from designer.prove.lag import Lag, lag_constants
from designer.prove.lagtrack import followed, initial_m, responses, sample_levels


@dataclass(frozen=True)
class Certificate:
    """The certified bound along a design.

    t : ndarray, shape (k,), s, from 0 to the mission time
    V_bar : ndarray, shape (k,), the certified bound on V
    with_gps : ndarray of bool, shape (k - 1,), steps on which GPS is certain
    margin : float, V_u − max V̄ (negative: the design is not certified)
    hold : the digital loop's terms it was propagated with (None for the continuous loop)
    r1 : ndarray, shape (k,), m, the bound r̄1 on ‖e1‖ of the digital loop (None for the continuous loop)
    """

    t: np.ndarray
    V_bar: np.ndarray
    with_gps: np.ndarray
    margin: float
    hold: "Hold | None" = None
    r1: np.ndarray | None = None

    @property
    def certified(self) -> bool:
        return self.margin >= 0.0


@dataclass(frozen=True)
class Hold:
    """What the digital loop's zero-order hold adds to the certified bound (module docstring).

    period : float, s, the control period h (0 for the continuous loop)
    e2 : ndarray, shape (m,), m, the bound on ‖e2‖ within each control period ``[k h, (k+1) h)``
        (empty for the continuous loop, where e2 ≡ 0)
    floor : float, m, the floor R down to which ‖e1‖ is sure to decay with GPS (inf: the norm
        argument finds no decay at this rate)
    rate : float, 1/s, the rate ℓ at which ‖e1‖ − R decays with GPS
    components : designer.prove.components.ComponentLaw where it applies, else None
    base : ndarray, shape (m,), m, the hold's own bound on ‖e2‖ without the lagged vehicle's Δ (None
        for the ideal agent); inputs : the lag's (B, Q, D) of designer.prove.lag (None likewise)
    """

    period: float
    e2: np.ndarray
    floor: float
    rate: float
    components: ComponentLaw | None = None
    base: np.ndarray | None = None
    inputs: tuple[float, float, float] | None = None

    def e2_over(self, t0: float, t1: float) -> float:
        """The largest bound on ‖e2‖ over ``[t0, t1]`` (s); 0 for the continuous loop."""
        if self.period == 0.0:
            return 0.0
        lo = min(max(0, math.floor(t0 / self.period)), self.e2.size - 1)
        hi = min(max(lo + 1, math.ceil(t1 / self.period) + 1), self.e2.size)
        return float(self.e2[lo:hi].max())


#: Points per control period at which the reference's speed and acceleration are sampled, and the
#: relative allowance for a peak falling between samples (each is also widened to its neighbours).
PEAK_SAMPLES = 4
PEAK_ALLOWANCE = 1e-3


@dataclass(frozen=True)
class Loop:
    """The design-independent constants of a mission's loop (module docstring).

    period : float, s, the control period h (0 for the continuous loop)
    rate : float, 1/s, the rate ℓ at which ‖e1‖ − floor decays with GPS (λ_a/2 when continuous)
    floor : float, m, the floor R of that decay (0 when continuous; inf when the hold is too slow)
    theta : float, the e2 filter's pole θ (ρ_{k+1} = θ ρ_k + drive_k)
    alpha_gamma : float, 1/s, αγ = ‖A‖ e^{‖A‖h}
    k2_norm : float, 1/s, ‖k2‖
    components : designer.prove.components.ComponentLaw, the component-wise law where it applies
    lag : the lagged vehicle's constants (designer.prove.lag), None for the ideal agent
    """

    period: float
    rate: float
    floor: float
    theta: float = 0.0
    alpha_gamma: float = 0.0
    k2_norm: float = 0.0
    components: ComponentLaw | None = None
    lag: Lag | None = None

    @property
    def too_slow(self) -> bool:
        """Whether neither argument bounds ‖e1‖ with GPS (or e2 grows without bound): no certificate."""
        return self.period > 0.0 and (not self.theta < 1.0 or (math.isinf(self.floor) and self.components is None))

    def drive(self, speed):
        """The e2 filter's input ``(h²/2)αγ v`` (m) for peak speed ``v`` (m/s) over a period."""
        return 0.5 * self.period**2 * self.alpha_gamma * speed

    def e2_within(self, rho, speed, accel):
        """The bound on ‖e2‖ (m) within a period entered with ‖e2‖ ≤ ``rho`` (m), for the reference's
        peak speed ``speed`` (m/s) and acceleration ``accel`` (m/s²) in it."""
        h2 = self.period**2
        return rho + 0.5 * h2 * self.alpha_gamma * (self.k2_norm * rho + speed) + 0.125 * h2 * accel

    def e2_bound(self, speed: float, accel: float) -> float:
        """A bound on ‖e2‖ (m) at every moment of any reference whose speed stays within ``speed``
        (m/s) and acceleration within ``accel`` (m/s²): the filter's fixed point ``ρ ≤ drive/(1 − θ)``
        (ρ_k rises monotonically to it from ρ_0 = 0), then the excursion within a period; plus
        the lagged vehicle's ``Δ``."""
        if self.period == 0.0:
            return 0.0
        if not self.theta < 1.0:
            return math.inf
        speed, accel = speed * (1.0 + PEAK_ALLOWANCE), accel * (1.0 + PEAK_ALLOWANCE)
        e2 = float(self.e2_within(self.drive(speed) / (1.0 - self.theta), speed, accel))
        return e2 if self.lag is None else e2 + self.lag.e2(speed, accel, e2)


def loop_constants(mission: Mission) -> Loop:
    """The loop's constants for ``mission`` (none, rate λ_a/2, for the continuous loop)."""
    r = rates(mission)
    if mission.simulation.loop == "continuous":
        return Loop(0.0, 0.5 * r.lambda_a, 0.0)
    h, n = mission.simulation.control_period, mission.n
    A, k1, k2 = (np.array(x, float) for x in (mission.A, mission.k1, mission.k2))
    alpha, kappa1, k2n = (float(np.linalg.norm(x, 2)) for x in (A, k1, k2))
    pi = float(np.linalg.norm(A - k1, 2))
    gamma = math.exp(alpha * h)
    m2 = float(np.linalg.norm(np.eye(n) - h * k2, 2))
    theta = m2 + 0.5 * h**2 * alpha * gamma * k2n
    if m2 > 1.0 or theta >= 1.0:  # the hold is too slow for k2: e2 is not bounded
        return Loop(h, 0.0, math.inf, math.inf, alpha * gamma, k2n)
    kappa = h * gamma / (1.0 - h * gamma * pi) if h * gamma * pi < 1.0 else math.inf
    ell = 0.5 * r.lambda_a - kappa * pi * kappa1
    components = component_law(mission)
    if not ell > 0.0:  # the norm argument finds no decay at this rate; the components may
        return Loop(h, 0.0, math.inf, theta, alpha * gamma, k2n, components, lag_constants(mission))
    b = r.gbar * (1.0 + math.sqrt(n))
    c = kappa * b * (pi + kappa1)
    floor = (c + math.sqrt(c * c + 4.0 * ell * kappa * b * b)) / (2.0 * ell)
    return Loop(h, ell, floor, theta, alpha * gamma, k2n, components, lag_constants(mission))


def hold_terms(mission: Mission, design: Design) -> Hold:
    """The hold's terms for ``mission``'s loop along ``design`` (none, rate λ_a/2, when continuous)."""
    loop = loop_constants(mission)
    if loop.period == 0.0:
        return Hold(0.0, np.zeros(0), 0.0, loop.rate)
    h = loop.period
    periods = math.ceil(design.mission_time / h) + 1
    if loop.too_slow:
        return Hold(h, np.full(periods, math.inf), math.inf, 0.0)
    speed, accel = reference_peaks(mission, design, h, periods)
    # ρ_{k+1} = θ ρ_k + drive_k from ρ_0 = 0 (samples), then the excursion within each period.
    rho = lfilter([0.0, 1.0], [1.0, -loop.theta], loop.drive(speed))
    e2 = loop.e2_within(rho, speed, accel)
    if loop.lag is None:
        return Hold(h, e2, loop.floor, loop.rate, loop.components)
    peaks = (float(speed.max()), float(accel.max()), float(e2.max()))  # what the lag adds, uniformly (designer.prove.lag)
    return Hold(h, e2 + loop.lag.e2(*peaks), loop.floor, loop.rate, loop.components, e2, loop.lag.inputs(*peaks))


#: Control periods whose reference is sampled at once by :func:`reference_peaks` (its memory: about
#: 100 bytes a period in each block, where the whole of a 1000-cycle loop took 2 GB).
PEAK_BLOCK = 1 << 16


def reference_peaks(mission: Mission, design: Design, h: float, periods: int) -> tuple[np.ndarray, np.ndarray]:
    """Peak ‖ẋ̄_d‖ (m/s) and ‖ẍ̄_d‖ (m/s², by differences of the analytic ẋ̄_d) of the reference
    within each control period ``[k h, (k+1) h]``, ``k < periods``; shapes (periods,). Sampled
    :data:`PEAK_SAMPLES` times a period, :data:`PEAK_BLOCK` periods at a time."""
    S, n = PEAK_SAMPLES, periods * PEAK_SAMPLES  # samples 0 … n
    speed, accel = np.empty(periods), np.empty(periods)
    for p0 in range(0, periods, PEAK_BLOCK):
        p1 = min(periods, p0 + PEAK_BLOCK)
        j0, j1 = max(0, p0 * S - 1), min(n, p1 * S + 1)  # the samples these periods and their neighbours need
        v = velocity(design, mission.path, np.arange(j0, j1 + 1) * (h / S))
        dv = np.diff(v, axis=0)
        norm = np.sqrt(np.einsum("ij,ij->i", v, v))
        step = np.sqrt(np.einsum("ij,ij->i", dv, dv)) / (h / S)  # difference i − j0: samples i, i + 1
        i = np.arange(p0 * S, p1 * S)
        # each difference widened to its neighbours (the mission's first and last kept)
        wide = np.maximum(np.maximum(step[np.maximum(i - 1, 0) - j0], step[i - j0]), step[np.minimum(i + 1, n - 1) - j0])
        accel[p0:p1] = wide.reshape(-1, S).max(axis=1)
        speed[p0:p1] = np.maximum(norm[i - j0].reshape(-1, S).max(axis=1), norm[i[::S] + S - j0])
    return speed * (1.0 + PEAK_ALLOWANCE), accel * (1.0 + PEAK_ALLOWANCE)


def error_radius(mission: Mission, V: float) -> float:
    """Largest distance ``‖x − x̄_d‖`` (m) between agent and reference when the bound is ``V``."""
    return math.sqrt(2.0 * V) if mission.design.certificate == "tracked" else 2.0 * math.sqrt(V)


def certify(mission: Mission, design: Design, dt: float | None = None) -> Certificate:
    """Propagate the certified bound along the design's reference with step ``dt`` (default the simulation step).

    A step counts as with GPS only if the reference is at least the error radius of V̄ deep inside
    ``X_a`` at both of its ends (V̄ taken at the step's start, where it is largest on a step that decays);
    under the digital loop also at the grid points of the control period before it (module docstring).
    """
    if mission.simulation.loop == "digital":
        return _certify_held(mission, design, dt)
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


def _certify_held(mission: Mission, design: Design, dt: float | None) -> Certificate:
    """:func:`certify` under the digital loop; under a lagged vehicle with the lag's bound followed
    in time where it verifies (:func:`_followed`), else the uniform one."""
    hold = hold_terms(mission, design)
    if hold.base is None:
        return _held_pass(mission, design, dt, hold)[0]
    followed_cert = _followed(mission, design, dt, hold)
    return followed_cert if followed_cert is not None else _held_pass(mission, design, dt, hold)[0]


#: Passes of the lag's per-period candidate (:func:`_followed`), and the factor each raises it by.
PASSES = 8
SLACK = 1.05


def _followed(mission: Mission, design: Design, dt: float | None, hold: Hold) -> Certificate | None:
    """The certificate under a lagged vehicle with ``Δ_k`` per control period (designer.prove.lagtrack),
    or None when no candidate verifies within :data:`PASSES`. The first guess of ``r̄1`` is the ideal
    agent's (the hold's own e2); each pass computes ``Δ_k`` from the last pass's ``r̄1`` and flag, and
    takes :data:`SLACK` times the largest seen as the next candidate; the first candidate whose own
    ``r̄1`` gives ``Δ_k`` within it everywhere is proven (lagtrack's induction)."""
    lag = loop_constants(mission).lag
    resp = responses(mission.A, mission.k2, lag.tau, hold.period)
    start, feed, jump = initial_m(mission, design, lag), hold.inputs[1], hold.inputs[2]
    used, candidate = hold.base, None
    cert, r1 = _held_pass(mission, design, dt, replace(hold, e2=used))
    for _ in range(PASSES):
        levels = sample_levels(mission, design, cert.t, r1, used, hold.period)
        delta = followed(lag, resp, levels, start, feed, jump)[0]
        if candidate is not None and np.all(delta <= candidate):
            return cert
        if not np.all(np.isfinite(delta)):
            return None
        candidate = SLACK * delta if candidate is None else np.maximum(candidate, SLACK * delta)
        used = hold.base + candidate
        cert, r1 = _held_pass(mission, design, dt, replace(hold, e2=used))
    return None


#: Grid times whose reference depth :func:`_held_pass` computes at once.
DEPTH_BLOCK = 1 << 18


def _held_pass(mission: Mission, design: Design, dt: float | None, hold: Hold) -> tuple[Certificate, np.ndarray]:
    """:func:`certify` under the digital loop with the hold's terms ``hold``: ‖e1‖ carried as r̄1
    (returned too, shape (k,), m)."""
    r = rates(mission)
    dt = mission.simulation.dt if dt is None else dt
    steps = max(1, math.ceil(design.mission_time / dt))
    t = np.linspace(0.0, design.mission_time, steps + 1)
    h = t[1] - t[0]
    back = math.ceil(hold.period / h - 1e-9)  # grid points of one control period before a step
    depth = np.concatenate([-mission.gps.signed_distance(reference(design, mission.path, t[i: i + DEPTH_BLOCK])[0][:, : mission.p])
                            for i in range(0, t.size, DEPTH_BLOCK)])  # in blocks: the state at 5·10⁶ steps is 0.5 GB
    padded = np.concatenate([np.full(back, depth[0]), depth])
    window = np.lib.stride_tricks.sliding_window_view(padded, back + 2).min(axis=1)[:steps]
    ks = np.arange(steps + 1)
    e2 = e2_windows(hold.e2, hold.period, t[np.maximum(0, ks - back)], t[np.minimum(ks + 1, steps)])
    tracked = mission.design.certificate == "tracked"
    r1, with_gps = held_radii(hold, r, t, window, e2, back, math.sqrt(2.0 * mission.V0), tracked)
    V_bar = 0.5 * r1**2 + 0.5 * e2**2
    return Certificate(t, V_bar, with_gps, float(mission.V_u - V_bar.max()), hold, r1), r1
