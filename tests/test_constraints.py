"""The constraint groups of the NLP (designer.planning.optimise.constraints) against closed forms."""

from __future__ import annotations

import math

import pytest

from designer.planning.dwell import rates
from designer.planning.optimise.constraints import growth_law
from factories import mission


@pytest.mark.parametrize("T", [1e-3, 0.3, 2.0])
@pytest.mark.parametrize("V", [1e-6, 1e-4, 0.1])
def test_growth_law_is_eq_24(V, T):
    # The NLP's log form against eq. (24) written out: (V + c)·e^{λ_u T} − c, λ_u = 2, c = 0.0027.
    law = growth_law(rates(mission(dwell__bound="paper")))
    expected = (V + 0.0027) * math.exp(2.0 * T) - 0.0027
    assert math.exp(float(law.log_grown(math.log(V), T))) == pytest.approx(expected, rel=1e-12)
    assert float(law.log_q(math.log(V))) == pytest.approx(math.log(V))


@pytest.mark.parametrize("a", [0.0, -0.5, 0.3])  # drift A = a·I: μ(A) = a, zero, stable or not
@pytest.mark.parametrize("T", [1e-3, 0.3, 2.0])
def test_growth_law_is_the_sharp_bound(a, T):
    # The comparison lemma on r1 = √(2V) written out: r1(T) = e^{aT} r1 + ḡ(e^{aT} − 1)/a (ḡ T at a = 0).
    m = mission(dynamics__A=a)
    law = growth_law(rates(m))
    V, gbar = 1e-3, m.disturbance.gbar
    r1 = math.exp(a * T) * math.sqrt(2 * V) + (gbar * T if a == 0 else gbar * math.expm1(a * T) / a)
    assert float(law.log_grown(math.log(V), T)) == pytest.approx(math.log(r1), rel=1e-12)
    assert law.ell_of_log_q(law.log_q(math.log(V))) == pytest.approx(math.log(V))
