"""The mission's derived quantities (paper §II): ``L_f``, the least eigenvalues of the gains,
``V(0)`` and the position error that a level of V allows, each defined once for the mission, the
file's checks and the dwell rates."""

from __future__ import annotations

import numpy as np


def lipschitz_constant(A) -> float:
    """``L_f``, the Lipschitz constant of ``f(x) = A x``: the spectral norm ``‖A‖₂``, 1/s."""
    return float(np.linalg.norm(np.array(A), 2))


def least_eigenvalue(matrix) -> float:
    """``λ_min`` of the symmetric part ``(M + Mᵀ)/2`` of a gain: ``xᵀ M x ≥ λ_min ‖x‖²`` for every x."""
    m = np.array(matrix)
    return float(np.min(np.linalg.eigvalsh(0.5 * (m + m.T))))


def initial_level(x0, x_hat0) -> float:
    """``V(0) = ½‖x(0) − x̂(0)‖²``, the Lyapunov function at t = 0 (the reference starts at
    ``x̂(0)``, so ``e2(0) = 0``)."""
    e1 = np.subtract(x0, x_hat0)
    return 0.5 * float(e1 @ e1)


def position_error_bound(V: float) -> float:
    """``√(2V)``, m: the bound on the estimation error ``‖x − x̂‖ = ‖e1‖`` (position and the other
    state components together) while the Lyapunov function is at most ``V`` (m²), since
    ``V = ½‖e1‖² + ½‖e2‖² ≥ ½‖e1‖²``; under the tracked certificate (``e2 ≡ 0``) it bounds
    ``‖x − x̄_d‖`` too."""
    return float(np.sqrt(2.0 * V))


def level_of_position_error(error: float) -> float:
    """``error²/2``, m²: the level ``V_u`` whose bound :func:`position_error_bound` is ``error`` (m),
    as ``bounds.max_position_error`` stands for ``bounds.V_u``."""
    return 0.5 * error * error
