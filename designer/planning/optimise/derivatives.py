"""The derivatives IPOPT needs, assembled from per-cycle SX blocks instead of differentiating the
count's MX graph.

Cycle ``i``'s constraints and objective depend only on ``w_i = (z_{i−1}, z_i)``: its own variables
and, through ℓ_in and the previous cushion, those of the cycle before. So the Jacobian of its rows,
the gradient of its time (and energy) and the Hessian of its Lagrangian are small dense-ish blocks
in ``w_i``: differentiated once in SX per pair of kinds of cycle (cached across counts), mapped
over the cycles of a count, and scattered (the Hessian blocks of neighbours overlap, so summed)
into the global sparse matrices by constant index maps. The tiling rows are linear.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import casadi as ca
import numpy as np

from designer.mission.model import Mission
from designer.planning.optimise.builder import CACHE_SIZE, PARAMS, Problem, cycle_function, structure
from designer.planning.optimise.builder import clear_cache as clear_built


@dataclass(frozen=True)
class PairFunction:
    """The derivative blocks of one cycle of kind ``key`` after a cycle of kind ``prev`` (None:
    the first cycle), in ``w = (z_prev, z)``.

    jac : (w, p, d_prev, d) → nonzeros of ∂g/∂w, at rows ``jac_rows`` and columns ``jac_cols``
    hess : (w, p, d_prev, d, lam_f, lam_g) → nonzeros of ∇²_w (lam_f f + lam_gᵀ g), at ``hess_*``
    grad : (w, p, d_prev, d) → ∂f/∂w (dense)
    """

    jac: ca.Function
    hess: ca.Function
    grad: ca.Function
    jac_rows: np.ndarray
    jac_cols: np.ndarray
    hess_rows: np.ndarray
    hess_cols: np.ndarray
    rows: int
    size: int
    prev_data: int


_PAIRS: "OrderedDict[tuple, PairFunction]" = OrderedDict()


def pair_function(mission: Mission, prev, key) -> PairFunction:
    """The blocks of a cycle of kind ``key`` following one of kind ``prev``, built once and cached."""
    full = (structure(mission), prev, key)
    if full in _PAIRS:
        _PAIRS.move_to_end(full)
        return _PAIRS[full]
    cur = cycle_function(mission, key)
    before = cycle_function(mission, prev) if prev is not None else None
    n_prev = before.size if before is not None else 0
    w = ca.SX.sym("w", n_prev + cur.size)
    pv = ca.SX.sym("p", len(PARAMS))
    d_prev = ca.SX.sym("d_prev", before.points.size1_in(2) if before is not None else 1)
    d = ca.SX.sym("d", cur.cycle.size1_in(4))
    z_prev, z = w[:n_prev], w[n_prev:]
    if before is not None:
        ell_in = z_prev[before.offset("log_V_return").start]
        a_start = before.points(z_prev, pv, d_prev)[1]
    else:
        ell_in = ca.SX(math.log(mission.V0))
        a_start = ca.DM(np.asarray(mission.x_hat0[: mission.p], float))
    g, time_i, energy_i = cur.cycle(z, ell_in, a_start, pv, d)[:3]
    f = time_i + (pv[PARAMS.index("energy_weight")] * energy_i if mission.design.objective == "time_energy" else 0)
    f -= pv[PARAMS.index("coverage_weight")] * z[cur.offset("delta")]
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
    J = ca.jacobian(g, w)
    H = ca.hessian(lam_f * f + ca.dot(lam_g, g), w)[0]
    jr, jc = (np.array(v, int) for v in J.sparsity().get_triplet())
    hr, hc = (np.array(v, int) for v in H.sparsity().get_triplet())
    built = PairFunction(
        jac=ca.Function("cycle_jac", [w, pv, d_prev, d], [ca.vertcat(*J.nonzeros())]),
        hess=ca.Function("cycle_hess", [w, pv, d_prev, d, lam_f, lam_g], [ca.vertcat(*H.nonzeros())]),
        grad=ca.Function("cycle_grad", [w, pv, d_prev, d], [ca.gradient(f, w)]),
        jac_rows=jr, jac_cols=jc, hess_rows=hr, hess_cols=hc, rows=g.numel(), size=w.numel(), prev_data=d_prev.numel(),
    )
    _PAIRS[full] = built
    while len(_PAIRS) > CACHE_SIZE:
        _PAIRS.popitem(last=False)
    return built


def clear_cache() -> None:
    """Forget every built problem, per-cycle Function and pair Function (benchmarks measure cold builds)."""
    clear_built()
    _PAIRS.clear()


def _scatter(values: ca.MX, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]) -> ca.MX:
    """The sparse matrix with ``values`` summed at (rows, cols) (duplicates add up)."""
    lin = cols.astype(np.int64) * shape[0] + rows
    unique, where = np.unique(lin, return_inverse=True)
    adder = ca.DM.triplet(where.tolist(), list(range(len(lin))), [1.0] * len(lin), len(unique), len(lin))
    sp = ca.Sparsity.triplet(shape[0], shape[1], (unique % shape[0]).tolist(), (unique // shape[0]).tolist())
    return ca.MX(sp, ca.mtimes(adder, values))


def derivative_functions(mission: Mission, prob: Problem) -> dict:
    """nlpsol's ``grad_f``, ``jac_g`` and ``hess_lag`` for ``prob`` (see the module docstring)."""
    parts = prob.parts
    keys, offsets, data, row_start = parts["keys"], parts["offsets"], parts["data"], parts["row_start"]
    N, X, P = prob.cycles, prob.x, prob.p
    nx, ng = X.numel(), prob.g.numel()
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
    pairs = [(keys[i - 1] if i else None, keys[i]) for i in range(N)]
    jac = ([], [], [])  # values, rows, cols
    hess = ([], [], [])
    grad = ([], [])
    for pk in dict.fromkeys(pairs):
        idx = [i for i in range(N) if pairs[i] == pk]
        pf = pair_function(mission, *pk)
        starts = [int(offsets[i - 1]) if i else 0 for i in idx]
        W = ca.horzcat(*[X[s: s + pf.size] for s in starts])
        D_prev = ca.DM(np.column_stack([data[i - 1] if i else np.zeros(pf.prev_data) for i in idx]))
        D = ca.DM(np.column_stack([data[i] for i in idx]))
        LG = ca.horzcat(*[lam_g[row_start[i]: row_start[i] + pf.rows] for i in idx])
        n = len(idx)
        jac[0].append(ca.vec(pf.jac.map(n)(W, P, D_prev, D)))
        hess[0].append(ca.vec(pf.hess.map(n)(W, P, D_prev, D, lam_f, LG)))
        grad[0].append(ca.vec(pf.grad.map(n)(W, P, D_prev, D)))
        for i, s in zip(idx, starts):
            jac[1].append(row_start[i] + pf.jac_rows), jac[2].append(s + pf.jac_cols)
            hess[1].append(s + pf.hess_rows), hess[2].append(s + pf.hess_cols)
            grad[1].append(s + np.arange(pf.size))
    # The tiling rows are linear in x: a constant block.
    tiling = parts["tiling"]
    T = ca.Function("tiling_jac", [X], [ca.jacobian(tiling, X)])(np.zeros(nx))
    tr, tc = (np.array(v, int) for v in T.sparsity().get_triplet())
    jac[0].append(ca.DM(T.nonzeros()))
    jac[1].append(parts["tiling_start"] + tr), jac[2].append(tc)

    J = _scatter(ca.vertcat(*jac[0]), np.concatenate(jac[1]), np.concatenate(jac[2]), (ng, nx))
    hr, hc, hv = np.concatenate(hess[1]), np.concatenate(hess[2]), ca.vertcat(*hess[0])
    upper = np.nonzero(hr <= hc)[0]
    H = _scatter(hv[upper.tolist()], hr[upper], hc[upper], (nx, nx))
    gc = np.concatenate(grad[1])
    G = ca.mtimes(ca.DM.triplet(gc.tolist(), list(range(len(gc))), [1.0] * len(gc), nx, len(gc)), ca.vertcat(*grad[0]))
    return {
        "grad_f": ca.Function("grad_f", [X, P], [prob.f, G], ["x", "p"], ["f", "grad"]),
        "jac_g": ca.Function("jac_g", [X, P], [prob.g, J], ["x", "p"], ["g", "jac"]),
        "hess_lag": ca.Function("hess_lag", [X, P, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"], ["hess"]),
    }
