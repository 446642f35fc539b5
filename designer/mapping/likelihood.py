"""The log marginal likelihood (LML) of the exact SE-kernel GP and its maximisation.

For targets ``y`` (prior mean removed) at inputs ``X``,

    log p(y | X, theta) = -y^T K^-1 y / 2 - log|K| / 2 - (m/2) log 2 pi,
    K = K_signal(alpha, beta) + diag(sigma_n^2 + s_i),

evaluated through the Cholesky factor of ``K`` (Rasmussen & Williams 2006, "Gaussian Processes
for Machine Learning", hereafter R&W, Alg. 2.1) with its analytic gradient (R&W eq. 5.9). The
hyperparameters ``theta = (alpha, beta, sigma_n)`` are fitted by maximising the LML in log space
with L-BFGS-B from several starts (:func:`fit_hyperparameters`).

The explicit inverse of ``K`` is formed only (via LAPACK ``dpotri``) to evaluate the trace in the
gradient, never in the predictive equations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack
from scipy.optimize import minimize

from designer.mapping.hyperparameters import HyperparameterBounds, Hyperparameters
from designer.mapping.kernels import FloatArray, as_inputs, cho_solve, cholesky_with_jitter, sqdist

__all__ = [
    "LOG_2PI",
    "as_extra_noise",
    "as_targets",
    "fit_hyperparameters",
    "initial_guess",
    "log_density",
    "log_marginal_likelihood",
]

#: log(2 pi), the constant of a Gaussian log density.
LOG_2PI = float(np.log(2.0 * np.pi))


def as_targets(y: object, m: int) -> FloatArray:
    """``y`` as a finite float array of GP targets, shape (m,), field units.

    Raises
    ------
    ValueError
        Naming ``y``, if its shape is not (m,) (``m`` the rows of ``X``) or it holds a non-finite value.
    """
    arr = np.asarray(y, dtype=float)
    if arr.shape != (m,):
        raise ValueError(f"y must have shape ({m},) to match X, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("y must contain only finite values")
    return arr


def as_extra_noise(extra_noise_var: object, m: int) -> FloatArray | None:
    """``extra_noise_var`` as a float array of known per-sample noise variances, shape (m,), field
    units squared (None stays None).

    Raises
    ------
    ValueError
        Naming ``extra_noise_var``, if its shape is not (m,) or a value is non-finite or negative.
    """
    if extra_noise_var is None:
        return None
    arr = np.asarray(extra_noise_var, dtype=float)
    if arr.shape != (m,):
        raise ValueError(f"extra_noise_var must have shape ({m},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
        raise ValueError("extra_noise_var must be finite and non-negative")
    return arr


def log_density(y: FloatArray, alpha: FloatArray, L: FloatArray) -> float:
    """``log N(y | 0, K)`` from ``alpha = K^-1 y`` and the lower Cholesky factor ``L`` of ``K``, nats:
    ``-y^T alpha / 2 - sum(log diag L) - (m/2) log 2 pi`` (R&W Alg. 2.1). ``y``, ``alpha`` shape (m,)."""
    return -0.5 * float(y @ alpha) - float(np.sum(np.log(np.diag(L)))) - 0.5 * y.shape[0] * LOG_2PI


@dataclass(frozen=True, eq=False)
class _LMLResult:
    value: float
    gradient: FloatArray  # wrt log(amplitude, length_scale, noise)


class _LMLObjective:
    """LML of a fixed data set as a function of the hyperparameters.

    The squared-distance matrix and the work buffers are built once and reused
    in every evaluation, which is what makes repeated L-BFGS-B evaluations
    cheap: each one costs one Cholesky factorisation (``dpotrf``), one
    Cholesky-based inverse (``dpotri``) and O(m^2) elementwise work.
    """

    def __init__(self, X: FloatArray, y: FloatArray, extra_noise_var: FloatArray | None):
        self.m = X.shape[0]
        self.y = y
        self.extra = np.zeros(self.m) if extra_noise_var is None else extra_noise_var
        self.d2 = sqdist(X, X)
        self._ks = np.empty_like(self.d2)
        self._work = np.empty_like(self.d2)
        self._tmp = np.empty_like(self.d2)

    def evaluate(self, theta: FloatArray) -> _LMLResult:
        """LML and gradient at natural-unit ``theta = [alpha, beta, sigma_n]``."""
        amp, ell, noise = (float(v) for v in theta)
        ks = self._ks
        np.multiply(self.d2, -0.5 / ell**2, out=ks)
        np.exp(ks, out=ks)
        ks *= amp**2
        # Jitter, if needed, is treated as a constant by the gradient.
        L, _ = cholesky_with_jitter(ks, noise**2 + self.extra, out=self._work)
        # R&W Alg. 2.1: alpha = K^-1 y via the Cholesky factor.
        alpha = cho_solve(L, self.y)
        value = log_density(self.y, alpha, L)
        return _LMLResult(value, self._gradient(L, alpha, ell, noise))

    def _gradient(self, L: FloatArray, alpha: FloatArray, ell: float, noise: float) -> FloatArray:
        """The LML's gradient wrt log(theta), from the factor ``L`` (overwritten) and ``alpha = K^-1 y``;
        ``self._ks`` holds the signal covariance of the current ``theta``."""
        ks = self._ks
        # R&W eq. 5.9: d LML / d theta_j = tr((alpha alpha^T - K^-1) dK/dtheta_j) / 2.
        # K^-1 comes from the Cholesky factor (dpotri, in place, lower triangle
        # only). dK/dtheta_j is symmetric, so each trace is an elementwise sum:
        #   tr(A S) = sum_ij A_ij S_ij, and alpha^T S alpha for the rank-one part.
        kinv, info = lapack.dpotri(L, lower=1, overwrite_c=1)
        if info != 0:
            raise RuntimeError(f"dpotri failed with info {info}")
        # kinv holds the lower triangle of K^-1 in Fortran order (zeros above);
        # its transpose is the same numbers as a C-ordered upper triangle, which
        # lines up element-for-element with the C-ordered symmetric S matrices.
        kinv_flat = kinv.T.ravel()
        kinv_diag = np.diag(kinv)

        def trace_sym(S: FloatArray) -> float:
            # sum of (full symmetric K^-1) * S from one triangle: 2*triangle - diagonal
            return 2.0 * float(np.dot(kinv_flat, S.ravel())) - float(kinv_diag @ np.diag(S))

        # dK/dlog(alpha) = 2 K_signal
        g_amp = float(alpha @ (ks @ alpha)) - trace_sym(ks)
        # dK/dlog(beta) = K_signal * D2 / beta^2
        tmp = np.multiply(ks, self.d2, out=self._tmp)
        g_ell = 0.5 * (float(alpha @ (tmp @ alpha)) - trace_sym(tmp)) / ell**2
        # dK/dlog(sigma_n) = 2 sigma_n^2 I (the known extra noise does not depend on theta)
        g_noise = noise**2 * (float(alpha @ alpha) - float(np.sum(kinv_diag)))
        return np.array([g_amp, g_ell, g_noise])


def log_marginal_likelihood(
    log_theta: FloatArray,
    X: FloatArray,
    y: FloatArray,
    *,
    extra_noise_var: FloatArray | None = None,
) -> tuple[float, FloatArray]:
    """Log marginal likelihood of a zero-mean SE-kernel GP and its gradient.

    Parameters
    ----------
    log_theta : ndarray, shape (3,)
        ``log([amplitude, length_scale, noise])`` (field units, metres, field units).
    X : ndarray, shape (m, p)
        Training inputs, metres.
    y : ndarray, shape (m,)
        Training targets, field units (subtract any prior mean beforehand).
    extra_noise_var : ndarray, shape (m,), optional
        Known per-sample noise variances added to the diagonal, field units squared.

    Returns
    -------
    lml : float
        ``log p(y | X, theta)`` (R&W Alg. 2.1), nats.
    gradient : ndarray, shape (3,)
        Derivative of ``lml`` with respect to ``log_theta`` (R&W eq. 5.9).

    Notes
    -----
    If the covariance matrix is numerically singular, jitter is added to its
    diagonal exactly as in :func:`designer.mapping.gp.fit_gp`, and the gradient treats it as a
    constant.
    """
    log_theta = np.asarray(log_theta, dtype=float)
    if log_theta.shape != (3,) or not np.all(np.isfinite(log_theta)):
        raise ValueError(f"log_theta must be a finite array of shape (3,), got {log_theta!r}")
    X = as_inputs(X, "X")
    y = as_targets(y, X.shape[0])
    extra = as_extra_noise(extra_noise_var, X.shape[0])
    res = _LMLObjective(X, y, extra).evaluate(np.exp(log_theta))
    return res.value, res.gradient


def initial_guess(X: FloatArray, y: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Data-driven start: alpha = std(y), beta = 0.15 * extent, sigma_n = 0.1 std(y).

    Parameters
    ----------
    X : ndarray, shape (m, p)
        Training inputs, metres.
    y : ndarray, shape (m,)
        Training targets, field units.
    lo, hi : ndarray, shape (3,)
        Bounds the start is clipped into, natural units.

    Returns
    -------
    ndarray, shape (3,)
        ``[alpha, beta, sigma_n]``.
    """
    sd = float(np.std(y))
    extent = float(np.max(np.ptp(X, axis=0)))
    return np.clip(np.array([sd, 0.15 * extent, 0.1 * sd]), lo, hi)


def _maximise(
    objective: _LMLObjective,
    starts: list[FloatArray],
    lo: FloatArray,
    hi: FloatArray,
) -> tuple[FloatArray, bool]:
    """Maximise the LML from each start (natural units).

    Returns the best hyperparameters evaluated over all runs and whether
    L-BFGS-B reported success for the run that found them. L-BFGS-B evaluates
    each start first, so the result is never worse than any start.
    """
    log_bounds = list(zip(np.log(lo), np.log(hi)))
    best_theta, best_value, best_run = starts[0], -np.inf, 0

    def neg(log_theta: FloatArray) -> tuple[float, FloatArray]:
        nonlocal best_theta, best_value, best_run
        # exp(log(hi)) can exceed hi by an ulp; clipping keeps every reported
        # optimum inside the bounds.
        theta = np.clip(np.exp(log_theta), lo, hi)
        res = objective.evaluate(theta)
        if res.value > best_value:
            best_theta, best_value, best_run = theta, res.value, run
        return -res.value, -res.gradient

    success = []
    for run, start in enumerate(starts):
        opt = minimize(neg, np.log(start), jac=True, method="L-BFGS-B", bounds=log_bounds)
        success.append(bool(opt.success))
    return best_theta, success[best_run]


def fit_hyperparameters(
    X: FloatArray,
    y: FloatArray,
    extra_noise_var: FloatArray | None,
    bounds: HyperparameterBounds,
    restarts: int,
    initial: Hyperparameters | None,
    rng: np.random.Generator,
) -> tuple[FloatArray, bool]:
    """The hyperparameters of largest LML found by L-BFGS-B from ``1 + restarts`` starts.

    Parameters
    ----------
    X : ndarray, shape (m, p)
        Training inputs, metres (checked).
    y : ndarray, shape (m,)
        Training targets, prior mean removed, field units (checked).
    extra_noise_var : ndarray, shape (m,) or None
        Known per-sample noise variances, field units squared (checked).
    bounds : HyperparameterBounds
        Box bounds of the search.
    restarts : int
        Random starts after the first, drawn log-uniformly in ``bounds`` from ``rng``.
    initial : Hyperparameters or None
        The first start (clipped into ``bounds``); None for :func:`initial_guess`.
    rng : numpy.random.Generator
        Source of the random starts.

    Returns
    -------
    theta : ndarray, shape (3,)
        ``[alpha, beta, sigma_n]`` of the best start or optimum, inside ``bounds``.
    converged : bool
        Whether L-BFGS-B reported success for the run that found ``theta``.
    """
    objective = _LMLObjective(X, y, extra_noise_var)
    b = bounds.as_array()
    lo, hi = b[:, 0], b[:, 1]
    first = np.clip(initial.as_array(), lo, hi) if initial is not None else initial_guess(X, y, lo, hi)
    random_starts = np.exp(rng.uniform(np.log(lo), np.log(hi), size=(restarts, 3)))
    return _maximise(objective, [first, *random_starts], lo, hi)
