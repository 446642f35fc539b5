"""The constraint groups of one cycle of the NLP, one function each (docs/design.md §4).

Each function takes the cycle's symbols (:class:`Cycle`) and returns its groups as
``(name, expression, lower, upper, unit)``. Every group is written in a unit of its own scale —
seconds, metres or a logarithm — so that IPOPT sees rows of comparable size at every mission
scale (a 2 m circle or a 3 km survey).

The carried quantity is ``ℓ = ln V̄``. With GPS it decays linearly (eq. 22): ``ℓ_exit ≥ ℓ_in −
λ_a T``. Without GPS the bound's quantity ``q = (scale·V̄)^power`` grows as
``q(T) = q0·e^{g T} + push·T·φ(g T)``, ``φ(x) = (e^x − 1)/x`` (eq. 24 for the paper's bound); the
NLP writes it in logarithms: ``ln q(ℓ_after) ≥ ln(e^{ln q(ℓ_before) + g T} + push·T·φ(g T))``.
Every linkage is an inequality: a larger V̄ is still a bound, so the NLP may only be conservative.

A certified design under the digital loop (designer.prove.certificate) keeps the hold's allowance: with
GPS the bound ``r1 = √(2V̄)`` on ‖e1‖ falls as ``r1(T) ≤ r1(0) e^{−ℓT} + R`` (:class:`Decay`), the
error radius grows by the bound on ‖e2‖ (from the parameter ``hold_e2``, the bound entering A) and
by the reference's travel over a control period, and ``V̄ = ½r1² + ½‖e2‖²`` keeps ``½‖e2‖²``
(``hold_V``) below V_u.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from designer.planning.dwell import Rates
from designer.planning.phases import PEAK_ACCEL, PEAK_RATE
from designer.planning.trajectory import smoother_polynomial as S
from designer.prove.certificate import PEAK_ALLOWANCE

#: ∫₀¹ S′(ρ)² dρ: the energy ∫‖ẋ̄_d‖² dt of a segment of length d in time T is ENERGY_RATE · d² / T.
ENERGY_RATE = 10.0 / 7.0

#: Relative safety margin on the speed and dwell constraints, so that IPOPT's tolerance cannot
#: leave a design a hair outside a limit that validation checks to 1e-7.
MARGIN = 1e-8

#: Points ρ in [0, 1] where the sampled constraints (u_max) are imposed: an even grid plus the
#: peaks of S′ (ρ = ½) and of |S″| (ρ = ½ ± √3/6).
SAMPLE_RHO = np.unique(np.concatenate([np.linspace(0.0, 1.0, 12), [0.5, 0.5 - math.sqrt(3) / 6, 0.5 + math.sqrt(3) / 6]]))

#: Points ρ where the arc's acceleration is sampled (a finer grid: its peak has no closed form).
ACCEL_RHO = np.unique(np.concatenate([np.linspace(0.0, 1.0, 41), SAMPLE_RHO]))

#: Fractions σ of [0, ρ*] where a certified design's reference must be at least r(V̄) deep.
CERTIFY_SIGMA = np.linspace(0.0, 1.0, 21)

#: Relative margin on the error radius at those points, covering the stretches between them.
CERTIFY_MARGIN = 0.02

#: Fractions of U1 at which it is kept out of the other members of a union (free points).
U1_SAMPLES = np.linspace(0.05, 1.0, 12)

#: Smoothing length of distances under a root, m: keeps norms differentiable at 0 and only ever
#: lengthens a distance, so every constraint written with it stays conservative.
EPS_M = 1e-6


@dataclass(frozen=True)
class GrowthLaw:
    """The dwell bounds in the form the NLP writes them (see the module docstring).

    lambda_a : 1/s, decay rate of V̄ with GPS
    scale, power : the carried quantity q = (scale·V̄)^power without GPS
    grow : 1/s, the growth rate of q (may be 0 or negative)
    push : the constant push of q (its rate at q = 0)
    """

    lambda_a: float
    scale: float
    power: float
    grow: float
    push: float

    def log_q(self, ell):
        """ln q for ℓ = ln V̄."""
        return self.power * (math.log(self.scale) + ell)

    def log_grown(self, ell, T):
        """ln q after ``T`` s without GPS from ℓ = ln V̄ (any CasADi or numpy expressions)."""
        g = self.grow
        pushed = self.push * (T if g == 0.0 else ca.expm1(g * T) / g)
        return ca.log(ca.exp(self.log_q(ell) + g * T) + pushed)

    def ell_of_log_q(self, log_q):
        """ℓ = ln V̄ for a given ln q."""
        return log_q / self.power - math.log(self.scale)


@dataclass(frozen=True)
class Decay:
    """How V̄ falls with GPS certain, in the form the NLP writes it.

    rate : 1/s, the rate ℓ of ``r1 = √(2V̄)``: λ_a/2 (eq. 22) or the digital loop's
    floor : m, the floor R: ``r1(T) ≤ r1(0) e^{−ℓ(T − lag)} + R`` (0: eq. 22 exactly, ``ℓ_T = ℓ_0 − λ_a T``)
    period : s, the control period h: the flag may be decided one period before a moment
    lag : s, how long the decay may wait: one control period under the component law
        (designer.prove.components, which decays period by period from the stretch's first sample), else 0
    """

    rate: float
    floor: float = 0.0
    period: float = 0.0
    lag: float = 0.0

    def ell_after(self, ell, T):
        """ln V̄ of ``r1(0) e^{−ℓ(T − lag)}`` after ``T`` s with GPS certain from ℓ = ln V̄, floor left
        out (eq. 22 when the floor and lag are 0)."""
        return ell - 2.0 * self.rate * (T - self.lag)

    def floored(self, ell):
        """ln V̄ of ``r1·e^{ℓ·lag} + R`` for ℓ = ln V̄ of r1 (a CasADi expression or a float): the bound
        the growth without GPS starts from (under the component law, from the bound one control
        period earlier, which the held period straddling the change may still carry)."""
        if self.floor == 0.0:
            return ell
        grown = math.exp(self.rate * self.lag)
        return 2.0 * ca.log(grown * ca.exp(0.5 * (ell + math.log(2.0))) + self.floor) - math.log(2.0)


def decay_law(lambda_a: float, loop=None) -> Decay:
    """The decay of a certified design under ``loop`` (designer.prove.certificate.Loop; None: eq. 22):
    the component law's where it applies (its floor of order h, designer.prove.components), else the
    norm argument's."""
    if loop is None:
        return Decay(0.5 * lambda_a)
    law = loop.components
    if law is not None and law.entry <= loop.floor:
        # The certificate grows from √(r_w² + R_c²) ≤ r_w + R_c after the stretch, with r_w, the bound a
        # period earlier, within the stretch's √(β^{2j} r_0² + R_c²): so r1·e^{ℓh} + √2·R_c covers it.
        return Decay(law.rate, max(math.sqrt(2.0) * law.floor, law.entry), loop.period, loop.period)
    return Decay(loop.rate, loop.floor, loop.period)


def growth_law(r: Rates) -> GrowthLaw:
    """The law of a mission's rates (designer.planning.dwell: the paper's eq. 24 is q = V̄ growing at λ_u
    with push ḡ²/2; the sharp bound is q = r1 = √(2V̄) growing at μ(A) with push ḡ)."""
    return GrowthLaw(r.lambda_a, r.scale, r.power, r.grow, r.push)


@dataclass
class Cycle:
    """The symbols of one cycle (CasADi SX, positions as (p, 1) columns).

    T_A, T_U1, T_U2, T_U3 : s;  s, delta : the arc [s, s + δ], m
    ell_in, ell_exit, ell_return : ln V̄ entering A, leaving X_a, back in X_a
    rho, ell_certain : certified only: the fraction ρ* of A with GPS certain and ln V̄ at its end
    a_start, exit, q, r, cushion : where A starts, where it leaves X_a, where U2 starts and ends,
        where U3 ends
    v_max, a_max, u_max, energy_weight, depth, hold_e2, hold_V : the parameters
    u_in, u_out : m/s, the speeds at U1 → U2 and U2 → U3 (``design.junctions: free``; else None)
    """

    T_A: ca.SX
    T_U1: ca.SX
    T_U2: ca.SX
    T_U3: ca.SX
    s: ca.SX
    delta: ca.SX
    ell_in: ca.SX
    ell_exit: ca.SX
    ell_return: ca.SX
    rho: ca.SX | None
    ell_certain: ca.SX | None
    a_start: ca.SX
    exit: ca.SX
    q: ca.SX
    r: ca.SX
    cushion: ca.SX
    v_max: ca.SX
    a_max: ca.SX
    u_max: ca.SX
    energy_weight: ca.SX
    depth: ca.SX
    hold_e2: ca.SX
    hold_V: ca.SX
    u_in: ca.SX | None = None
    u_out: ca.SX | None = None

    @property
    def T_U(self):
        return self.T_U1 + self.T_U2 + self.T_U3

    def straight(self):
        """The three straight segments: name → (from, to, duration)."""
        return {"A": (self.a_start, self.exit, self.T_A), "U1": (self.exit, self.q, self.T_U1),
                "U3": (self.r, self.cushion, self.T_U3)}


def norm(d):
    """‖d‖ of a column, smoothed by :data:`EPS_M` (never shorter than the true norm)."""
    return ca.sqrt(ca.sumsqr(d) + EPS_M**2)


def linkage(c: Cycle, law: GrowthLaw, decay: Decay) -> list:
    """V_decay, V_tail, V_growth: ℓ carried across the phases (eqs. 22, 24), in ln q or ln V̄.

    ``decay`` applies to the certain part of a certified design's A (the whole A otherwise falls at λ_a)."""
    rows = []
    if c.rho is None:
        rows.append(("V_decay", c.ell_exit - c.ell_in + law.lambda_a * c.T_A, 0.0, math.inf, "ln V̄"))
        leave = c.ell_exit
    else:
        # GPS certain on [0, ρ*·T_A] of A; the tail of A counts as possibly without GPS.
        rows.append(("V_decay", c.ell_certain - decay.ell_after(c.ell_in, c.rho * c.T_A), 0.0, math.inf, "ln V̄"))
        tail = law.log_q(c.ell_exit) - law.log_grown(decay.floored(c.ell_certain), (1.0 - c.rho) * c.T_A)
        rows.append(("V_tail", tail, 0.0, math.inf, "ln q"))
        leave = c.ell_exit
    rows.append(("V_growth", law.log_q(c.ell_return) - law.log_grown(leave, c.T_U), 0.0, math.inf, "ln q"))
    if c.rho is not None and decay.period > 0.0 and law.grow < 0.0:
        # The digital certificate never lets the bound fall without GPS certain (it may with μ(A) < 0).
        rows.append(("V_no_fall", c.ell_return - decay.floored(c.ell_certain), 0.0, math.inf, "ln V̄"))
    return rows


def dwell(c: Cycle, law: GrowthLaw, decay: Decay, exit_level: str, V_l: float, V_u: float) -> list:
    """dwell_a (18): V̄ ≤ V_l when GPS is (last certainly) left, in seconds of missing decay;
    dwell_u (19): V̄ ≤ V_u − hold_V at the end of the time possibly without GPS, in ln q, grown
    from the floored level (``decay``) of a certified design."""
    certain = c.ell_exit if c.rho is None else c.ell_certain
    uncertain = c.T_U if c.rho is None else c.T_U + (1.0 - c.rho) * c.T_A
    rows = []
    if exit_level in ("fixed", "below_V_l"):
        rows.append(("dwell_a", (certain - math.log(V_l)) / law.lambda_a + MARGIN, -math.inf, 0.0, "s"))
    start = decay.floored(math.log(V_l) if exit_level == "fixed" else certain)
    end = law.log_grown(start, uncertain * (1.0 + MARGIN))
    rows.append(("dwell_u", end - law.log_q(ca.log(V_u - c.hold_V)), -math.inf, 0.0, "ln q"))
    return rows


@dataclass(frozen=True)
class Radius:
    """The error radius the certified_depth rows ask for at a moment of A (m).

    radius_unit : r(1), the error radius of V̄ = 1 (the radius grows as √V̄), m
    decay : the fall of V̄ with GPS
    loop : designer.prove.certificate.Loop of the digital loop (None: continuous). The flag is decided up
        to a control period h before a moment and holds a plant step after it, so the radius takes
        the bound one period earlier and grows by the reference's travel over ``h + step`` (its
        speed there, plus its peak acceleration's term); and it adds the bound on ‖e2‖: the bound
        ``e2_in`` entering A, fading at the e2 filter's pole, plus what A's own motion drives
    step : s, the plant's step
    vehicle : designer.prove.lagtrack.Envelope of a lagged vehicle's Δ at ``t`` s into A (None: the ideal
        agent, or a lag carried in ``e2_in`` uniformly)
    """

    radius_unit: float
    decay: Decay
    loop: object = None
    step: float = 0.0
    vehicle: object = None

    def __call__(self, ell_in, t, rho, speed, T_A, e2_in, exp=ca.exp):
        """At ``t`` s into an A of ``T_A`` s at fraction ``rho`` of it, entered with ℓ = ``ell_in``
        and ‖e2‖ ≤ ``e2_in``; ``speed`` = d/T_A, m/s (CasADi, or numpy with ``exp=np.exp``)."""
        d = self.decay
        h = 0.0 if self.loop is None else self.loop.period
        per_metre = self.radius_unit / math.sqrt(2.0)  # the error radius of an error of 1 m
        r1 = self.radius_unit * exp(0.5 * ell_in - d.rate * (t - h - d.lag)) + per_metre * d.floor
        radius = (1.0 + CERTIFY_MARGIN) * r1
        if h == 0.0:
            return radius
        loop, tau = self.loop, (h + self.step) * (1.0 + PEAK_ALLOWANCE)
        peak_v, peak_a = PEAK_RATE * speed * (1.0 + PEAK_ALLOWANCE), PEAK_ACCEL * speed / T_A * (1.0 + PEAK_ALLOWANCE)
        fade = -math.log(loop.theta) / h
        travel = S(rho, 1) * speed * tau + 0.5 * PEAK_ACCEL * speed / T_A * tau**2
        entering = e2_in * exp(-fade * (t - 2.0 * h)) + loop.drive(peak_v) / (1.0 - loop.theta)
        e2 = loop.e2_within(entering, peak_v, peak_a)
        if self.vehicle is not None:  # r̄1 at A's start, wait and floor included (lagtrack.Envelope)
            r1_in = math.sqrt(2.0) * exp(0.5 * ell_in + d.rate * (h + d.lag)) + d.floor
            e2 = e2 + self.vehicle(r1_in, t, exp)
        return radius + travel + per_metre * e2


def certified_depth(c: Cycle, depth_of, radius: Radius) -> list:
    """The reference is at least the error radius (:class:`Radius`) deep inside X_a at sampled
    points of [0, ρ*] of A, with V̄ decaying there; in log form, ``ln depth ≥ ln radius``.

    depth_of : (position (p, 1), S value) → column of depths (m; one row per face of a polygon)
    """
    rows = []
    speed = norm(c.exit - c.a_start) / c.T_A
    for sigma in CERTIFY_SIGMA:
        rho_j = sigma * c.rho
        S_j = S(rho_j)
        pos = c.a_start + S_j * (c.exit - c.a_start)
        need = radius(c.ell_in, rho_j * c.T_A, rho_j, speed, c.T_A, c.hold_e2)
        rows.append(ca.log(depth_of(pos, S_j)) - ca.log(need))
    return [("certified_depth", ca.vertcat(*rows), 0.0, math.inf, "ln m")]


def speed(c: Cycle) -> list:
    """v_max on every segment: the peak speed 15/8 · d / T ≤ v_max, written in seconds."""
    k = PEAK_RATE * (1.0 + MARGIN)
    rows = [(f"v_max_{name}", k * norm(b - a) / c.v_max - T, -math.inf, 0.0, "s") for name, (a, b, T) in c.straight().items()]
    rows.append(("v_max_U2", k * c.delta / c.v_max - c.T_U2, -math.inf, 0.0, "s"))
    return rows


def acceleration(c: Cycle, kappa: float) -> list:
    """a_max: straight segments 10/√3 · d / T² ≤ a_max, written T ≥ (10/√3 · d / a_max)^½ in s.

    On the arc the acceleration is s̈ t̂ + κ ṡ² n with s̈ = δ S″/T², ṡ = δ S′/T: both terms scale
    as 1/T², so |a(ρ)| ≤ a_max is exactly T ≥ ((δ S″)² + κ²(δ S′)⁴)^¼ / √a_max, sampled in ρ."""
    rows = [(f"a_max_{name}", ca.sqrt((1.0 + MARGIN) * PEAK_ACCEL * norm(b - a) / c.a_max) - T, -math.inf, 0.0, "s")
            for name, (a, b, T) in c.straight().items()]
    arc = [((c.delta * S(rho, 2)) ** 2 + kappa**2 * (c.delta * S(rho, 1)) ** 4 + EPS_M**4) ** 0.25
           * math.sqrt(1.0 + MARGIN) / ca.sqrt(c.a_max) - c.T_U2 for rho in ACCEL_RHO]
    rows.append(("a_max_U2", ca.vertcat(*arc), -math.inf, 0.0, "s"))
    return rows


def control(c: Cycle, path, A: np.ndarray, rest: np.ndarray) -> list:
    """u_max: the nominal control u = ẋ̄_d − A x̄_d, sampled in ρ (the non-position components of
    x̄_d rest), written ‖T·u‖ / u_max ≤ T in seconds (homogeneous in T)."""
    p = c.exit.shape[0]

    def control_time(pos, vel_times_T, T):
        full = ca.vertcat(pos, ca.DM(rest)) if rest.size else pos
        u_T = -ca.mtimes(ca.DM(A), full) * T
        u_T = ca.vertcat(u_T[:p] + vel_times_T, u_T[p:])
        return ca.sqrt(ca.sumsqr(u_T) + EPS_M**2) / c.u_max - T

    rows = []
    for rho in SAMPLE_RHO:
        for a, b, T in c.straight().values():
            rows.append(control_time(a + S(rho) * (b - a), S(rho, 1) * (b - a), T))
        sk = c.s + S(rho) * c.delta
        rows.append(control_time(path.casadi_point(sk), path.casadi_tangent(sk) * (c.delta * S(rho, 1)), c.T_U2))
    return [("u_max", ca.vertcat(*rows), -math.inf, 0.0, "s")]


def energy(c: Cycle):
    """∫‖ẋ̄_d‖² dt over the cycle, m²/s."""
    out = sum(ENERGY_RATE * ca.sumsqr(b - a) / T for a, b, T in c.straight().values())
    return out + ENERGY_RATE * c.delta**2 / c.T_U2


def face_rows(face_list, x, shift=0.0):
    """``n_k · x − o_k − shift`` for every face k, stacked (m)."""
    return ca.vertcat(*[ca.dot(ca.DM(n), x) - o - shift for n, o in face_list])
