"""The constraint groups of one cycle of the NLP, one function each (DESIGN.md §4).

Each function takes the cycle's symbols (:class:`Cycle`) and returns its groups as
``(name, expression, lower, upper, unit)``. Every group is written in a unit of its own scale —
seconds, metres or a logarithm — so that IPOPT sees rows of comparable size at every mission
scale (a 2 m circle or a 3 km survey).

The carried quantity is ``ℓ = ln V̄``. With GPS it decays linearly (eq. 22): ``ℓ_exit ≥ ℓ_in −
λ_a T``. Without GPS the bound's quantity ``q = (scale·V̄)^power`` grows as
``q(T) = q0·e^{g T} + push·T·φ(g T)``, ``φ(x) = (e^x − 1)/x`` (eq. 24 for the paper's bound); the
NLP writes it in logarithms: ``ln q(ℓ_after) ≥ ln(e^{ln q(ℓ_before) + g T} + push·T·φ(g T))``.
Every linkage is an inequality: a larger V̄ is still a bound, so the NLP may only be conservative.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from designer.dwell import Rates
from designer.phases import PEAK_RATE
from designer.trajectory import smoother_polynomial as S

#: Peak of |S″(ρ)|: the peak acceleration of a straight segment is PEAK_ACCEL · d / T².
PEAK_ACCEL = 10.0 / math.sqrt(3.0)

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


def growth_law(r: Rates) -> GrowthLaw:
    """The law of a mission's rates (designer.dwell: the paper's eq. 24 is q = V̄ growing at λ_u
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
    v_max, a_max, u_max, energy_weight, depth : the parameters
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


def linkage(c: Cycle, law: GrowthLaw) -> list:
    """V_decay, V_tail, V_growth: ℓ carried across the phases (eqs. 22, 24), in ln q or ln V̄."""
    rows = []
    if c.rho is None:
        rows.append(("V_decay", c.ell_exit - c.ell_in + law.lambda_a * c.T_A, 0.0, math.inf, "ln V̄"))
        leave = c.ell_exit
    else:
        # GPS certain on [0, ρ*·T_A] of A; the tail of A counts as possibly without GPS.
        rows.append(("V_decay", c.ell_certain - c.ell_in + law.lambda_a * c.rho * c.T_A, 0.0, math.inf, "ln V̄"))
        tail = law.log_q(c.ell_exit) - law.log_grown(c.ell_certain, (1.0 - c.rho) * c.T_A)
        rows.append(("V_tail", tail, 0.0, math.inf, "ln q"))
        leave = c.ell_exit
    rows.append(("V_growth", law.log_q(c.ell_return) - law.log_grown(leave, c.T_U), 0.0, math.inf, "ln q"))
    return rows


def dwell(c: Cycle, law: GrowthLaw, exit_level: str, V_l: float, V_u: float) -> list:
    """dwell_a (18): V̄ ≤ V_l when GPS is (last certainly) left, in seconds of missing decay;
    dwell_u (19): V̄ ≤ V_u at the end of the time possibly without GPS, in ln q."""
    certain = c.ell_exit if c.rho is None else c.ell_certain
    uncertain = c.T_U if c.rho is None else c.T_U + (1.0 - c.rho) * c.T_A
    rows = []
    if exit_level in ("fixed", "below_V_l"):
        rows.append(("dwell_a", (certain - math.log(V_l)) / law.lambda_a + MARGIN, -math.inf, 0.0, "s"))
    start = math.log(V_l) if exit_level == "fixed" else certain
    end = law.log_grown(start, uncertain * (1.0 + MARGIN))
    rows.append(("dwell_u", end - law.log_q(math.log(V_u)), -math.inf, 0.0, "ln q"))
    return rows


def certified_depth(c: Cycle, depth_of, log_radius_unit: float, lambda_a: float) -> list:
    """The reference is at least r(V̄) deep inside X_a at sampled points of [0, ρ*] of A, with V̄
    decaying there; in log form, ``ln depth ≥ ln r(V̄) = ln r(1) + ½ ℓ``.

    depth_of : (position (p, 1), S value) → column of depths (m; one row per face of a polygon)
    log_radius_unit : ln r(1), the error radius of V̄ = 1 (the radius grows as √V̄)
    """
    rows = []
    for sigma in CERTIFY_SIGMA:
        rho_j = sigma * c.rho
        S_j = S(rho_j)
        pos = c.a_start + S_j * (c.exit - c.a_start)
        log_r = log_radius_unit + math.log(1.0 + CERTIFY_MARGIN) + 0.5 * (c.ell_in - lambda_a * rho_j * c.T_A)
        rows.append(ca.log(depth_of(pos, S_j)) - log_r)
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
