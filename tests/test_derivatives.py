"""The derivatives IPOPT is given (designer/planning/optimise/derivatives.py): assembled from
per-cycle SX blocks, they must equal CasADi's own automatic differentiation of the assembled MX
problem, and a central finite difference of its objective and constraints."""

import casadi as ca
import numpy as np
import pytest
import yaml

from designer.mission.model import load_mission, parse_mission
from designer.planning.optimise.builder import problem
from designer.planning.optimise.derivatives import derivative_functions
from designer.planning.optimise.guesses import constructed, pack, parameters
from designer.planning.optimise.hold import allowance
from designer.planning.optimise.plan import plan
from factories import ROOT, mission, with_overrides

PIPELINE = ROOT / "problems" / "pipeline_inspection.yaml"

CASES = {
    "certified_disk": lambda: mission(),
    "uncertified_disk": lambda: mission(design__certified=False),
    "time_energy_a_max_u_max": lambda: mission(design__certified=False, design__objective="time_energy",
                                               design__energy_weight=0.3, design__a_max=40.0, design__u_max=30.0),
    "union_polyline": lambda: load_mission(PIPELINE),
    "union_fixed_points": lambda: parse_mission(with_overrides(yaml.safe_load(PIPELINE.read_text()),
                                                                {"design.free_points": False})),
}


def _point(m, prob, rng):
    """A random point near the constructed start (where every row is defined: depths positive,
    logarithms of positive numbers): its decision vector moved by up to 2 % (inside the bounds),
    random parameters near the mission's, and random multipliers."""
    pv = parameters(m, allowance(m))
    x0 = pack(m, prob, constructed(m, prob.plan, allowance(m)), allowance(m))
    x = x0 + 0.02 * np.maximum(np.abs(x0), 0.1) * rng.uniform(-1.0, 1.0, x0.size)
    x = np.clip(x, prob.lbx, prob.ubx)
    p = pv * rng.uniform(0.9, 1.1, pv.size)
    return x, p, rng.uniform(0.5, 2.0), rng.normal(size=prob.g.numel())


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    m = CASES[request.param]()
    prob, _ = problem(m, plan(m, 3))
    return m, prob, derivative_functions(m, prob)


def _reference(prob):
    """CasADi's automatic differentiation of the assembled MX graph."""
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", prob.g.numel())
    lag = lam_f * prob.f + ca.dot(lam_g, prob.g)
    return (ca.Function("ad_grad", [prob.x, prob.p], [ca.gradient(prob.f, prob.x)]),
            ca.Function("ad_jac", [prob.x, prob.p], [ca.jacobian(prob.g, prob.x)]),
            ca.Function("ad_hess", [prob.x, prob.p, lam_f, lam_g], [ca.hessian(lag, prob.x)[0]]))


def test_blocks_equal_casadi_automatic_differentiation(case):
    m, prob, fns = case
    grad, jac, hess = _reference(prob)
    rng = np.random.default_rng(7)
    for _ in range(3):
        x, p, lf, lg = _point(m, prob, rng)
        f, G = fns["grad_f"](x, p)
        g, J = fns["jac_g"](x, p)
        H = np.array(ca.densify(fns["hess_lag"](x, p, lf, lg)))
        assert float(f) == pytest.approx(float(ca.Function("f", [prob.x, prob.p], [prob.f])(x, p)), rel=1e-12)
        assert np.allclose(np.array(g).ravel(), np.array(ca.Function("g", [prob.x, prob.p], [prob.g])(x, p)).ravel(), rtol=1e-12, atol=1e-12)
        G_ref, J_ref = np.array(grad(x, p)).ravel(), np.array(ca.densify(jac(x, p)))
        H_ref = np.array(ca.densify(hess(x, p, lf, lg)))
        assert np.all(np.isfinite(J_ref)) and np.all(np.isfinite(H_ref))
        assert np.allclose(np.array(G).ravel(), G_ref, rtol=1e-9, atol=1e-9)
        assert np.allclose(np.array(ca.densify(J)), J_ref, rtol=1e-9, atol=1e-9)
        # IPOPT reads the upper triangle only (row ≤ column); the lower one is left out.
        assert np.all(np.tril(H, -1) == 0)
        assert np.allclose(np.triu(H), np.triu(H_ref), rtol=1e-8, atol=1e-8)
        assert np.abs(H_ref).max() > 0  # the comparison is not between zeros


def test_jacobian_and_gradient_against_central_differences(case):
    m, prob, fns = case
    rng = np.random.default_rng(3)
    x, p, _, _ = _point(m, prob, rng)
    f_of = ca.Function("f", [prob.x, prob.p], [prob.f])
    g_of = ca.Function("g", [prob.x, prob.p], [prob.g])
    J = np.array(ca.densify(fns["jac_g"](x, p)[1]))
    G = np.array(fns["grad_f"](x, p)[1]).ravel()
    h = 1e-6
    free = np.nonzero(prob.lbx < prob.ubx)[0]
    for k in free:
        e = np.zeros_like(x)
        e[k] = h
        dg = (np.array(g_of(x + e, p)).ravel() - np.array(g_of(x - e, p)).ravel()) / (2 * h)
        df = (float(f_of(x + e, p)) - float(f_of(x - e, p))) / (2 * h)
        assert np.allclose(J[:, k], dg, rtol=1e-5, atol=1e-5), f"column {k}"
        assert G[k] == pytest.approx(df, rel=1e-5, abs=1e-6)


def test_hessian_of_lagrangian_against_differences_of_the_gradient(case):
    m, prob, fns = case
    rng = np.random.default_rng(11)
    x, p, lf, lg = _point(m, prob, rng)
    H = np.array(ca.densify(fns["hess_lag"](x, p, lf, lg)))
    H = np.triu(H) + np.triu(H, 1).T

    def grad_lag(xx):
        G = np.array(fns["grad_f"](xx, p)[1]).ravel()
        J = np.array(ca.densify(fns["jac_g"](xx, p)[1]))
        return lf * G + J.T @ lg

    h = 1e-6
    for k in np.nonzero(prob.lbx < prob.ubx)[0]:
        e = np.zeros_like(x)
        e[k] = h
        col = (grad_lag(x + e) - grad_lag(x - e)) / (2 * h)
        assert np.allclose(H[:, k], col, rtol=1e-4, atol=1e-4), f"column {k}"


def test_clear_cache_forgets_the_problems_and_their_derivatives():
    from designer.planning.optimise import clear_cache
    from designer.planning.optimise.derivatives import pair_function

    m = mission()
    geo = plan(m, 2)
    first = problem(m, geo)[0]
    key = first.parts["keys"][0]
    pair = pair_function(m, None, key)
    assert problem(m, geo)[0] is first and pair_function(m, None, key) is pair  # cached
    clear_cache()
    assert problem(m, geo)[0] is not first and pair_function(m, None, key) is not pair
