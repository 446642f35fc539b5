"""The subset-of-regressors (SoR) approximation of the GP, used for large data sets.

Rasmussen & Williams (2006), "Gaussian Processes for Machine Learning" (R&W), §8.3.1: with
inducing inputs ``u`` and ``Lambda = diag(sigma_n^2 + extra_noise_var)``, the predictive mean is
``k_u*^T (K_uu + K_uf Lambda^-1 K_fu)^-1 K_uf Lambda^-1 y``; the variance is the projected-process
one (R&W §8.3.4, in :meth:`designer.mapping.gp.GaussianProcess.predict`), which, unlike the plain SoR
variance, reverts to the prior away from the inducing points. The hyperparameters are fitted with
the exact LML on a random subset of the samples (:func:`fitting_subset`), the inducing points
chosen from the samples by farthest-point sampling (:func:`farthest_points`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack, solve_triangular

from designer.mapping.hyperparameters import Hyperparameters
from designer.mapping.kernels import FloatArray, cholesky_with_jitter, se_from_sqdist, sqdist
from designer.mapping.likelihood import LOG_2PI

__all__ = ["INDUCING", "SOR_SUBSET", "SoRFactors", "farthest_points", "fitting_subset", "sor_factors"]

#: Samples on which the SoR approximation fits its hyperparameters (a random subset, seeded).
SOR_SUBSET = 500
#: Inducing points of the SoR approximation (a farthest-point subset of the samples).
INDUCING = 300


def fitting_subset(m: int, subset: int, rng: np.random.Generator) -> np.ndarray:
    """Sorted indices of the ``subset`` samples (of ``m``) the SoR hyperparameters are fitted on,
    drawn without replacement from ``rng``; all ``m`` (and no draw) when ``m <= subset``."""
    if m > subset:
        return np.sort(rng.choice(m, size=subset, replace=False))
    return np.arange(m)


def farthest_points(X: FloatArray, n: int) -> FloatArray:
    """Greedy farthest-point subset of ``X`` (shape (m, p)) with at most ``n`` distinct rows.

    Starts at the first sample (the start of the path) and repeatedly adds the
    sample farthest from those chosen, so the inducing set covers the path
    evenly whatever the sampling density. Stops early if all remaining
    samples coincide with chosen ones. Rows are returned in their order in ``X``.
    """
    chosen = [0]
    dmin = np.sum((X - X[0]) ** 2, axis=1)
    while len(chosen) < n:
        i = int(np.argmax(dmin))
        if dmin[i] == 0.0:
            break
        chosen.append(i)
        np.minimum(dmin, np.sum((X - X[i]) ** 2, axis=1), out=dmin)
    return X[np.sort(chosen)]


@dataclass(frozen=True, eq=False)
class SoRFactors:
    """What the SoR predictive equations need.

    Attributes
    ----------
    inducing : ndarray, shape (n, p)
        Inducing inputs ``u``, metres.
    weights : ndarray, shape (n,)
        ``c`` with posterior mean ``mu + k_u*^T c``, 1 / field units.
    chol_uu : ndarray, shape (n, n)
        ``chol(K_uu + jitter I)``, field units.
    chol_b : ndarray, shape (n, n)
        ``chol(B)``, ``B = I + V Lambda^-1 V^T`` with ``V = chol_uu^-1 K_uf`` (dimensionless).
    log_marginal_likelihood : float
        The approximate (DTC) LML of all m samples, ``log N(y | 0, Q_ff + Lambda)``, nats.
    jitter : float
        Jitter added to the diagonal of ``K_uu``, field units squared.
    """

    inducing: FloatArray
    weights: FloatArray
    chol_uu: FloatArray
    chol_b: FloatArray
    log_marginal_likelihood: float
    jitter: float


def sor_factors(
    X: FloatArray, y: FloatArray, lam: FloatArray, hp: Hyperparameters, inducing: int
) -> SoRFactors:
    """Factorise the SoR approximation of the GP with hyperparameters ``hp``.

    Parameters
    ----------
    X : ndarray, shape (m, p)
        Training inputs, metres.
    y : ndarray, shape (m,)
        Training targets, prior mean removed, field units.
    lam : ndarray, shape (m,)
        ``Lambda``'s diagonal, ``sigma_n^2 + extra_noise_var``, field units squared.
    hp : Hyperparameters
        The kernel's hyperparameters.
    inducing : int
        Most inducing points (a farthest-point subset of ``X``).

    Raises
    ------
    ValueError
        If a sample has no noise (``Lambda`` must be invertible).
    """
    m = X.shape[0]
    U = farthest_points(X, min(inducing, m))
    n = U.shape[0]
    if np.any(lam <= 0.0):
        raise ValueError("the SoR approximation needs positive noise on every sample")
    kuu = se_from_sqdist(sqdist(U, U), hp.amplitude, hp.length_scale)
    Luu, jitter = cholesky_with_jitter(kuu, np.zeros(n))
    kuf = se_from_sqdist(sqdist(U, X), hp.amplitude, hp.length_scale)
    # V = Luu^-1 K_uf; B = I + V Lambda^-1 V^T = Luu^-1 (K_uu + K_uf Lambda^-1 K_fu) Luu^-T,
    # so everything reduces to n x n Cholesky solves.
    V = solve_triangular(Luu, kuf, lower=True, check_finite=False)
    Vs = V / np.sqrt(lam)
    B = Vs @ Vs.T
    B.flat[:: n + 1] += 1.0
    LB, info = lapack.dpotrf(B, lower=1, clean=1)
    if info != 0:
        raise ValueError("SoR matrix I + V Lambda^-1 V^T is not positive definite")
    r = solve_triangular(LB, V @ (y / lam), lower=True, check_finite=False)
    # weights c with mean = k_u*^T c: c = Luu^-T LB^-T r
    c = solve_triangular(LB, r, lower=True, trans="T", check_finite=False)
    c = solve_triangular(Luu, c, lower=True, trans="T", check_finite=False)
    # DTC LML, log N(y | 0, Q_ff + Lambda), by the matrix determinant and
    # inversion lemmas: |Q + Lambda| = |B| |Lambda|,
    # y^T (Q + Lambda)^-1 y = y^T Lambda^-1 y - |r|^2.
    quad = float(y @ (y / lam)) - float(r @ r)
    logdet = 2.0 * float(np.sum(np.log(np.diag(LB)))) + float(np.sum(np.log(lam)))
    lml = -0.5 * (quad + logdet + m * LOG_2PI)
    return SoRFactors(U, c, Luu, LB, lml, jitter)
