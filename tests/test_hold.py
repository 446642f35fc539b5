"""The hold's allowance of a certified NLP (designer.planning.optimise.hold) against independent computations."""

from __future__ import annotations

import math

import pytest

from designer.planning.optimise import optimised_design
from designer.planning.optimise.constraints import CERTIFY_MARGIN, Decay
from designer.planning.optimise.hold import allowance, e2_from_reference, forms, keeps_hold
from designer.planning.phases import Design, InfeasibleDesign, Phase
from designer.prove.certificate import certify, hold_terms, loop_constants
from factories import mission

H = 0.002  # a 500 Hz loop


def test_e2_bound_is_the_filters_fixed_point_and_covers_every_period():
    # ρ_{k+1} = θ ρ_k + (h²/2)αγ v from ρ_0 = 0 rises to that over (1 − θ); within a period ‖e2‖ ≤
    # ρ + (h²/2)αγ(‖k2‖ρ + v) + a h²/8 (the chord feed-forward). Written out for A = 0.5 I, k2 = 3 I
    # (α = 0.5, γ = e^{αh}).
    m = mission(simulation__dt=H)
    v, a = 10.0, 40.0
    alpha, gamma = 0.5, math.exp(0.5 * H)
    theta = (1 - 3 * H) + 0.5 * H**2 * alpha * gamma * 3
    rho = 0.5 * H**2 * alpha * gamma * v / (1 - theta)
    expected = rho + 0.5 * H**2 * alpha * gamma * (3 * rho + v) + a * H**2 / 8
    assert loop_constants(m).e2_bound(v, a) == pytest.approx(expected, rel=2e-3)
    assert loop_constants(m).e2_bound(v, a) >= expected
    # Against the certificate's own per-period bound along a straight move at its peak speed and
    # acceleration (15/8 d/T, 10/√3 d/T²).
    d, T = 20.0, 2.0
    nan = float("nan")
    move = Design("heuristic", (Phase("A", 0, 0.0, T, (0.2, 0.3), (0.2 + d, 0.3), nan, nan, 0.1, 0.1),), (math.pi / 6,), True)
    peak_v, peak_a = 15 / 8 * d / T, 10 / math.sqrt(3) * d / T**2
    assert hold_terms(m, move).e2.max() <= loop_constants(m).e2_bound(peak_v, peak_a)


def test_a_priori_e2_bound_at_the_missions_v_max_and_a_max():
    # Issue 27: a certified digital-loop mission that bounds the acceleration keeps the a priori
    # bound on ‖e2‖ at v_max = 10 m/s and a_max = 40 m/s², written out as in the test above (with
    # the bound's allowance of 1e-3 on each peak); hold_V = ½ e2².
    m = mission(simulation__dt=H, design__a_max=40.0)
    assert keeps_hold(m) and not e2_from_reference(m)
    alpha, gamma, k2 = 0.5, math.exp(0.5 * H), 3.0
    theta = (1 - k2 * H) + 0.5 * H**2 * alpha * gamma * k2
    v, a = 10.0 * (1 + 1e-3), 40.0 * (1 + 1e-3)
    rho = 0.5 * H**2 * alpha * gamma * v / (1 - theta)  # the samples, driven by the speed (chord feed-forward)
    expected = rho + 0.5 * H**2 * alpha * gamma * (k2 * rho + v) + a * H**2 / 8
    kept = allowance(m)
    assert kept.e2 == pytest.approx(expected, rel=1e-9)
    assert kept.V == pytest.approx(0.5 * expected**2, rel=1e-9)
    assert allowance(m, 0.01).e2 == 0.01 and allowance(m, 0.01).V == pytest.approx(5e-5, rel=1e-12)
    # Without a_max the bound comes from a design's reference: none a priori.
    free = mission(simulation__dt=H)
    assert e2_from_reference(free) and allowance(free).e2 == 0.0
    assert not keeps_hold(mission(simulation__dt=H, design__certified=False))
    assert not e2_from_reference(mission(simulation__dt=H, design__certified=False))


@pytest.mark.parametrize("ell, T", [(math.log(0.2), 0.0), (math.log(1e-4), 0.7), (math.log(3e-6), 2.5)])
def test_decay_with_a_floor(ell, T):
    # r1 = √(2V̄) falls as r1 e^{−ℓT}; the growth starts from r1 + R: V̄ = ½(√(2V̄) + R)².
    rate, R = 2.4, 0.006
    law = Decay(rate, R, H)
    r1 = math.sqrt(2 * math.exp(ell)) * math.exp(-rate * T)
    assert math.exp(law.ell_after(ell, T)) == pytest.approx(0.5 * r1**2, rel=1e-12)
    assert math.exp(float(law.floored(ell))) == pytest.approx(0.5 * (math.sqrt(2 * math.exp(ell)) + R) ** 2, rel=1e-12)
    assert Decay(rate).floored(ell) == ell


def test_continuous_loop_keeps_eq_22_and_the_plain_radius():
    m = mission(simulation__loop="continuous")
    decay, radius = forms(m)
    assert decay == Decay(2.5) and radius.loop is None  # λ_a = 5: V̄ falls as e^{−5t}
    ell, t = math.log(0.01), 0.4
    expected = (1 + CERTIFY_MARGIN) * math.sqrt(2 * 0.01 * math.exp(-5 * t))
    assert float(radius(ell, t, 0.5, 1.0, 1.0, 0.0)) == pytest.approx(expected, rel=1e-12)
    assert allowance(m).e2 == 0.0 and allowance(mission(design__certified=False)).radius.loop is None


def test_digital_radius_adds_the_floor_the_travel_and_e2():
    m = mission(simulation__dt=H)
    decay, radius = forms(m)
    loop = loop_constants(m)
    law = loop.components  # A = 0.5 I, k1 = 3 I: the component law, with its lag of one period
    assert decay == Decay(law.rate, max(math.sqrt(2) * law.floor, law.entry), H, H)
    ell, t, rho, speed, T_A = math.log(1e-4), 1.0, 0.9, 2.0, 1.5
    plain = forms(mission(simulation__loop="continuous"))[1](ell, t, rho, speed, T_A, 0.0)
    held = radius(ell, t, rho, speed, T_A, 0.0)
    travel = 30 * rho**2 * (1 - rho) ** 2 * speed * 2 * H  # S′(ρ) d/T over h + dt, at least
    assert held > plain + decay.floor + travel
    # The bound entering A fades at the e2 filter's pole: ‖e2‖ entering at 1 cm adds ≈ 1 cm·θ^{t/h}.
    faded = radius(ell, t, rho, speed, T_A, 0.01) - held
    assert faded == pytest.approx(0.01 * loop.theta ** ((t - 2 * H) / H) * (1 + 0.5 * H**2 * loop.alpha_gamma * 3), rel=1e-6)


def test_decay_with_a_lag_waits_one_period():
    # Under the component law r1(T) ≤ r1(0) e^{−ℓ(T − h)} + R, and the growth starts from r1 e^{ℓh} + R.
    rate, R, ell, T = 2.5, 0.004, math.log(0.01), 0.6
    law = Decay(rate, R, H, H)
    assert math.exp(law.ell_after(ell, T)) == pytest.approx(0.01 * math.exp(-2 * rate * (T - H)), rel=1e-12)
    r1 = math.sqrt(2 * 0.01)
    assert math.exp(float(law.floored(ell))) == pytest.approx(0.5 * (r1 * math.exp(rate * H) + R) ** 2, rel=1e-12)


def test_a_slow_loop_is_refused_with_its_field():
    # h = 0.5 s: κ = hγ/(1 − hγπ) passes 1/3, so ℓ = λ_a/2 − κπκ1 ≤ 0 (π = 2.5, κ1 = 3), and the
    # component law's β = e^{ah} − k(e^{ah} − 1)/a = −0.42 < 0 (the held correction overshoots).
    with pytest.raises(InfeasibleDesign, match=r"simulation\.control_rate 2 Hz is too slow"):
        forms(mission(simulation__dt=0.1, simulation__control_rate=2.0, sensor__rate=1.0))
    # h = 0.2 s: the norm argument fails, yet β = 0.47 and the component law bounds the correction.
    slow = mission(simulation__dt=0.1, simulation__control_rate=5.0, sensor__rate=2.0)
    assert loop_constants(slow).floor == math.inf and forms(slow)[0].lag == 0.2



def test_a_vehicle_too_weak_for_the_lag_is_refused_with_its_field():
    # τ = 0.05 s, a_max 20 m/s²: the command's jumps when GPS returns ask the vehicle for more than
    # it has (designer.prove.lag §5), so the a priori bound on ‖e2‖ is infinite: no certified NLP.
    with pytest.raises(InfeasibleDesign, match=r"^vehicle\.a_max 20 m/s² is below the [0-9.]+ m/s² the lagged vehicle"):
        allowance(mission(vehicle={"velocity_lag": 0.05, "a_max": 20.0}, design__a_max=20.0))
    # a vehicle strong enough keeps a finite allowance, larger than the ideal agent's: at the end of
    # a stay in X_u (``dwell_e2``, the uniform E + Δ) and in A (the radius adds the lag's envelope
    # to the hold's own e2, designer.prove.lagtrack)
    strong = allowance(mission(vehicle={"velocity_lag": 0.05, "a_max": 1e4}, design__a_max=20.0))
    ideal = allowance(mission(design__a_max=20.0))
    assert math.isfinite(strong.dwell_e2) and strong.dwell_e2 > ideal.e2 and strong.V > ideal.V
    assert strong.e2 == pytest.approx(ideal.e2) and strong.radius.vehicle is not None

def _ring(R: float, **overrides):
    c = [1.0 - R, 0.3]
    return mission(gps__center=c, gps__radius=R, path__center=c, path__radius=R + 1.0,
                   field__domain=[[c[0] - R - 3, c[0] + R + 3], [-R - 3, R + 3]], **overrides)


def test_certified_loop_at_500_hz_passes_the_digital_certificate():
    # Issue 11 §4: the NLP of the continuous loop gave a design the 500 Hz certificate refused (margin
    # −0.002 under the norm floor alone); with the component floor (issue 21) the certificate accepts
    # it, and the NLP that keeps the hold's allowance passes it too, at a small cost in time.
    m = _ring(9.0, simulation__dt=H)
    held = optimised_design(m, cycles=7)
    continuous = optimised_design(_ring(9.0, simulation__dt=H, simulation__loop="continuous"), cycles=7)
    assert 0.0 <= certify(m, held).margin and 0.0 <= certify(m, continuous).margin
    assert continuous.mission_time < held.mission_time < 1.05 * continuous.mission_time
    # Without a_max, the winner keeps the bound on ‖e2‖ of its own reference.
    assert 0.0 < hold_terms(m, held).e2.max() <= held.solver["hold_e2"]
