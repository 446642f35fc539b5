"""Exact Gaussian-process regression with a squared-exponential kernel.

The model is

    z_i = h(x_i) + eps_i,   h ~ GP(mu, k),   eps_i ~ N(0, sigma_n^2 + s_i),
    k(x, x') = alpha^2 exp(-|x - x'|^2 / (2 beta^2)),

where ``mu`` is a constant prior mean (zero or the empirical mean of the
data), ``alpha`` (field units) is the amplitude, ``beta`` (metres) the length
scale, ``sigma_n`` (field units) the homoscedastic observation-noise standard
deviation and ``s_i >= 0`` an optional known per-sample extra noise variance
(field units squared; the noisy-input GP in :mod:`designer.nigp` uses it).

Hyperparameters are fitted by maximising the log marginal likelihood (LML) in
log space with L-BFGS-B and analytic gradients (Rasmussen & Williams 2006,
"Gaussian Processes for Machine Learning", hereafter R&W, Alg. 2.1 and
eq. 5.9). For large data sets a subset-of-regressors approximation is used
(R&W §8.3); see :func:`fit_gp`.

All linear algebra goes through Cholesky factorisations; the explicit inverse
of the covariance matrix is formed only (via LAPACK ``dpotri``) to evaluate
the trace in the LML gradient, never in the predictive equations.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack, solve_triangular
from scipy.optimize import minimize
from scipy.spatial.distance import cdist

__all__ = [
    "MAX_EXACT",
    "SOR_SUBSET",
    "INDUCING",
    "GaussianProcess",
    "HyperparameterBounds",
    "Hyperparameters",
    "fit_gp",
    "log_marginal_likelihood",
    "se_kernel",
]

FloatArray = NDArray[np.float64]

#: First jitter, relative to the mean of the covariance diagonal.
_JITTER_START = 1e-10
#: Largest jitter tried, relative to the mean of the covariance diagonal. At
#: this level the condition number is at most ~m * 1e6, which Cholesky in
#: double precision handles for any positive semi-definite matrix.
_JITTER_CAP = 1e-6
_LOG_2PI = float(np.log(2.0 * np.pi))
#: Largest data set fitted exactly by ``approximation="auto"``. Each LML evaluation of an exact fit
#: costs O(m³) (a 1000-sample one ~0.2 s on one core, a fit ~80 of them per start); above this the
#: subset of regressors fits its hyperparameters on :data:`SOR_SUBSET` samples, so a map's cost
#: stops growing as m³. The paper's 47 samples, and any mission up to this count, are exact.
MAX_EXACT = 1000
#: Samples on which the SoR approximation fits its hyperparameters (a random subset, seeded).
SOR_SUBSET = 500
#: Inducing points of the SoR approximation (a farthest-point subset of the samples).
INDUCING = 300


@dataclass(frozen=True)
class Hyperparameters:
    """Squared-exponential GP hyperparameters.

    Parameters
    ----------
    amplitude : float
        ``alpha`` > 0, signal standard deviation, field units.
    length_scale : float
        ``beta`` > 0, correlation length, metres.
    noise : float
        ``sigma_n`` >= 0, observation-noise standard deviation, field units.
        Zero is allowed for interpolation with fixed hyperparameters (the fit
        then relies on jitter if the covariance matrix is singular).
    """

    amplitude: float
    length_scale: float
    noise: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not np.isfinite(value):
                raise ValueError(f"Hyperparameters.{f.name} must be finite, got {value!r}")
        if self.amplitude <= 0.0:
            raise ValueError(f"Hyperparameters.amplitude must be > 0, got {self.amplitude!r}")
        if self.length_scale <= 0.0:
            raise ValueError(
                f"Hyperparameters.length_scale must be > 0, got {self.length_scale!r}"
            )
        if self.noise < 0.0:
            raise ValueError(f"Hyperparameters.noise must be >= 0, got {self.noise!r}")

    def as_array(self) -> FloatArray:
        """Return ``[amplitude, length_scale, noise]`` as an array of shape (3,)."""
        return np.array([self.amplitude, self.length_scale, self.noise], dtype=float)


@dataclass(frozen=True)
class HyperparameterBounds:
    """Box bounds ``(lo, hi)`` for each hyperparameter, in natural units.

    Parameters
    ----------
    amplitude : tuple of float
        Bounds on ``alpha``, field units.
    length_scale : tuple of float
        Bounds on ``beta``, metres.
    noise : tuple of float
        Bounds on ``sigma_n``, field units.

    Raises
    ------
    ValueError
        If a bound is non-finite, ``lo <= 0`` or ``lo >= hi``; the message
        names the field.
    """

    amplitude: tuple[float, float] = (1e-2, 1e2)
    length_scale: tuple[float, float] = (1e-2, 1e2)
    noise: tuple[float, float] = (1e-4, 1e1)

    def __post_init__(self) -> None:
        for f in fields(self):
            pair = getattr(self, f.name)
            if len(pair) != 2:
                raise ValueError(f"HyperparameterBounds.{f.name} must be a (lo, hi) pair")
            lo, hi = pair
            if not (np.isfinite(lo) and np.isfinite(hi)):
                raise ValueError(f"HyperparameterBounds.{f.name} must be finite, got {pair!r}")
            if lo <= 0.0:
                raise ValueError(
                    f"HyperparameterBounds.{f.name} lower bound must be > 0, got {lo!r}"
                )
            if lo >= hi:
                raise ValueError(f"HyperparameterBounds.{f.name} needs lo < hi, got {pair!r}")

    def as_array(self) -> FloatArray:
        """Return the bounds as an array of shape (3, 2), rows in hyperparameter order."""
        return np.array([self.amplitude, self.length_scale, self.noise], dtype=float)


# ---------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------


def _as_inputs(X: object, name: str, p: int | None = None) -> FloatArray:
    arr = np.asarray(X, dtype=float)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array of shape (m, p), got shape {arr.shape}")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"{name} must have at least one row and one column, got shape {arr.shape}")
    if p is not None and arr.shape[1] != p:
        raise ValueError(f"{name} must have {p} columns, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values")
    return arr


def _as_targets(y: object, m: int) -> FloatArray:
    arr = np.asarray(y, dtype=float)
    if arr.shape != (m,):
        raise ValueError(f"y must have shape ({m},) to match X, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("y must contain only finite values")
    return arr


def _as_extra_noise(extra_noise_var: object, m: int) -> FloatArray | None:
    if extra_noise_var is None:
        return None
    arr = np.asarray(extra_noise_var, dtype=float)
    if arr.shape != (m,):
        raise ValueError(f"extra_noise_var must have shape ({m},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
        raise ValueError("extra_noise_var must be finite and non-negative")
    return arr


def _readonly(arr: FloatArray) -> FloatArray:
    arr = np.array(arr, dtype=float)  # own copy, so freezing cannot affect the caller
    arr.setflags(write=False)
    return arr


# ---------------------------------------------------------------------------
# kernel and Cholesky
# ---------------------------------------------------------------------------


def _sqdist(a: FloatArray, b: FloatArray) -> FloatArray:
    """Squared Euclidean distances, shape (len(a), len(b)), metres^2.

    ``cdist`` sums squared differences directly, so the diagonal of
    ``_sqdist(X, X)`` is exactly zero and small distances keep full relative
    precision (the ``|a|^2 + |b|^2 - 2 a.b`` expansion loses both).
    """
    return cdist(a, b, "sqeuclidean")


def _se_from_sqdist(d2: FloatArray, amplitude: float, length_scale: float) -> FloatArray:
    out = d2 * (-0.5 / length_scale**2)
    np.exp(out, out=out)
    out *= amplitude**2
    return out


def se_kernel(
    a: FloatArray, b: FloatArray, amplitude: float, length_scale: float
) -> FloatArray:
    """Squared-exponential covariance ``alpha^2 exp(-|a_i - b_j|^2 / (2 beta^2))``.

    Parameters
    ----------
    a : ndarray, shape (m, p)
        First set of inputs, metres.
    b : ndarray, shape (k, p)
        Second set of inputs, metres.
    amplitude : float
        ``alpha`` > 0, field units.
    length_scale : float
        ``beta`` > 0, metres.

    Returns
    -------
    ndarray, shape (m, k)
        Covariances, field units squared.
    """
    a = _as_inputs(a, "a")
    b = _as_inputs(b, "b", p=a.shape[1])
    if not (np.isfinite(amplitude) and amplitude > 0.0):
        raise ValueError(f"amplitude must be finite and > 0, got {amplitude!r}")
    if not (np.isfinite(length_scale) and length_scale > 0.0):
        raise ValueError(f"length_scale must be finite and > 0, got {length_scale!r}")
    return _se_from_sqdist(_sqdist(a, b), amplitude, length_scale)


def _cholesky_with_jitter(
    K_signal: FloatArray, noise_diag: FloatArray, out: FloatArray | None = None
) -> tuple[FloatArray, float]:
    """Lower Cholesky factor of ``K_signal + diag(noise_diag) (+ jitter I)``.

    Jitter is added only if the plain factorisation fails: it starts at
    ``1e-10 * mean(diag)`` and grows tenfold up to ``1e-6 * mean(diag)``.

    Parameters
    ----------
    K_signal : ndarray, shape (n, n)
        Symmetric signal covariance, C-contiguous; not modified.
    noise_diag : ndarray, shape (n,)
        Diagonal noise variances added to ``K_signal``.
    out : ndarray, shape (n, n), optional
        C-contiguous work buffer reused to hold the factor.

    Returns
    -------
    L : ndarray, shape (n, n)
        Lower-triangular factor (Fortran-ordered, strict upper triangle zero).
    jitter : float
        Jitter added to the diagonal (0.0 if none was needed).

    Raises
    ------
    ValueError
        If factorisation fails even at the largest jitter.
    """
    n = K_signal.shape[0]
    if out is None:
        out = np.empty_like(K_signal)
    diag = np.diag(K_signal) + noise_diag
    mean_diag = float(np.mean(diag))
    jitter = 0.0
    while True:
        np.copyto(out, K_signal)
        out.flat[:: n + 1] = diag + jitter
        # out is symmetric and C-ordered, so out.T is the same matrix in the
        # Fortran order LAPACK wants: it is factorised in place, without a copy.
        L, info = lapack.dpotrf(out.T, lower=1, clean=1, overwrite_a=1)
        if info == 0:
            return L, jitter
        if info < 0:  # argument error: a bug, not a numerical failure
            raise RuntimeError(f"dpotrf argument error {info}")
        jitter = _JITTER_START * mean_diag if jitter == 0.0 else 10.0 * jitter
        if not np.isfinite(jitter) or jitter > _JITTER_CAP * mean_diag * (1.0 + 1e-9):
            raise ValueError(
                "covariance matrix is not positive definite even with jitter "
                f"{_JITTER_CAP:g} * mean(diag); check for non-finite or degenerate inputs"
            )


def _cho_solve(L: FloatArray, b: FloatArray) -> FloatArray:
    x, info = lapack.dpotrs(L, b, lower=1)
    if info != 0:
        raise RuntimeError(f"dpotrs argument error {info}")
    return x


# ---------------------------------------------------------------------------
# log marginal likelihood
# ---------------------------------------------------------------------------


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
        self.d2 = _sqdist(X, X)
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
        L, _ = _cholesky_with_jitter(ks, noise**2 + self.extra, out=self._work)

        # R&W Alg. 2.1: alpha = K^-1 y via the Cholesky factor, and
        # log p(y|X) = -y^T alpha / 2 - sum(log diag L) - (m/2) log 2 pi.
        alpha = _cho_solve(L, self.y)
        log_det_half = float(np.sum(np.log(np.diag(L))))
        value = -0.5 * float(self.y @ alpha) - log_det_half - 0.5 * self.m * _LOG_2PI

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
        return _LMLResult(value, np.array([g_amp, g_ell, g_noise]))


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
    diagonal exactly as in :func:`fit_gp`, and the gradient treats it as a
    constant.
    """
    log_theta = np.asarray(log_theta, dtype=float)
    if log_theta.shape != (3,) or not np.all(np.isfinite(log_theta)):
        raise ValueError(f"log_theta must be a finite array of shape (3,), got {log_theta!r}")
    X = _as_inputs(X, "X")
    y = _as_targets(y, X.shape[0])
    extra = _as_extra_noise(extra_noise_var, X.shape[0])
    res = _LMLObjective(X, y, extra).evaluate(np.exp(log_theta))
    return res.value, res.gradient


# ---------------------------------------------------------------------------
# fitted model
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GaussianProcess:
    """A fitted GP regression model (immutable; arrays are read-only).

    Attributes
    ----------
    X_train_ : ndarray, shape (m, p)
        Training inputs, metres.
    y_train_ : ndarray, shape (m,)
        Training targets, field units (as given, prior mean not removed).
    hyperparameters_ : Hyperparameters
        Hyperparameters used by the model.
    mean_ : float
        Constant prior mean, field units (0.0 for ``mean="zero"``).
    log_marginal_likelihood_ : float
        LML of the mean-removed targets at ``hyperparameters_``, nats. For the
        ``"sor"`` approximation this is the approximate (DTC) LML of all m
        samples, ``log N(y | 0, Q_ff + Lambda)``.
    jitter_ : float
        Jitter added to the diagonal of ``K`` (exact) or of ``K_uu`` (SoR)
        because Cholesky failed without it; 0.0 otherwise. Field units squared.
    n_restarts_ : int
        Number of random restarts run after the first start (0 if fixed).
    converged_ : bool
        Whether L-BFGS-B reported success for the best start (True if fixed).
    extra_noise_var_ : ndarray, shape (m,) or None
        Known per-sample extra noise variances, field units squared.
    approximation_ : {"exact", "sor"}
        Which predictive equations are used.
    inducing_points_ : ndarray, shape (n, p) or None
        Inducing inputs of the SoR approximation, metres (None if exact).
    """

    X_train_: FloatArray
    y_train_: FloatArray
    hyperparameters_: Hyperparameters
    mean_: float
    log_marginal_likelihood_: float
    jitter_: float
    n_restarts_: int
    converged_: bool
    extra_noise_var_: FloatArray | None
    approximation_: Literal["exact", "sor"]
    inducing_points_: FloatArray | None
    # The posterior mean is mean_ + k(x, basis) @ weights for both
    # approximations (basis = training inputs or inducing points).
    _basis: FloatArray = field(repr=False)
    _weights: FloatArray = field(repr=False)
    # Exact: chol(K + Lambda). SoR: chol(K_uu + jitter I).
    _chol: FloatArray = field(repr=False)
    # SoR only: chol(B), B = I + V Lambda^-1 V^T with V = chol(K_uu)^-1 K_uf.
    _chol_b: FloatArray | None = field(repr=False)

    def predict(
        self, Xs: FloatArray, return_std: bool = True
    ) -> tuple[FloatArray, FloatArray] | FloatArray:
        """Posterior mean and standard deviation of the latent field h.

        Parameters
        ----------
        Xs : ndarray, shape (k, p)
            Test inputs, metres.
        return_std : bool, default True
            Whether to return the standard deviation too.

        Returns
        -------
        mean : ndarray, shape (k,)
            Posterior mean of h, field units.
        std : ndarray, shape (k,)
            Posterior standard deviation of h (observation noise excluded),
            field units. Only if ``return_std``.
        """
        Xs = _as_inputs(Xs, "Xs", p=self.X_train_.shape[1])
        hp = self.hyperparameters_
        ks = _se_from_sqdist(_sqdist(Xs, self._basis), hp.amplitude, hp.length_scale)
        mean = self.mean_ + ks @ self._weights
        if not return_std:
            return mean
        # v = L^-1 k_*, so k_*^T K^-1 k_* = |v|^2 (R&W Alg. 2.1; for SoR the
        # same quantity with K_uu gives Q_** = k_u*^T K_uu^-1 k_u*).
        v = solve_triangular(self._chol, ks.T, lower=True, check_finite=False)
        var = hp.amplitude**2 - np.einsum("ij,ij->j", v, v)
        if self._chol_b is not None:
            # Projected-process (DTC) variance, R&W §8.3.4:
            # k_** - Q_** + k_u*^T (K_uu + K_uf Lambda^-1 K_fu)^-1 k_u*,
            # the last term being |chol(B)^-1 v|^2 with v = chol(K_uu)^-1 k_u*.
            w = solve_triangular(self._chol_b, v, lower=True, check_finite=False)
            var += np.einsum("ij,ij->j", w, w)
        return mean, np.sqrt(np.maximum(var, 0.0))

    def mean_gradient(self, Xs: FloatArray) -> FloatArray:
        """Gradient of the posterior mean with respect to the input.

        For ``m(x) = mu + sum_i w_i k(x, x_i)`` with the SE kernel,
        ``dm/dx = -sum_i w_i k(x, x_i) (x - x_i) / beta^2``.

        Parameters
        ----------
        Xs : ndarray, shape (k, p)
            Points at which to differentiate, metres.

        Returns
        -------
        ndarray, shape (k, p)
            Gradient, field units per metre.
        """
        Xs = _as_inputs(Xs, "Xs", p=self.X_train_.shape[1])
        hp = self.hyperparameters_
        kw = _se_from_sqdist(_sqdist(Xs, self._basis), hp.amplitude, hp.length_scale)
        kw *= self._weights
        return (kw @ self._basis - kw.sum(axis=1)[:, None] * Xs) / hp.length_scale**2


# ---------------------------------------------------------------------------
# fitting
# ---------------------------------------------------------------------------


def _initial_guess(X: FloatArray, y: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Data-driven start: alpha = std(y), beta = 0.15 * extent, sigma_n = 0.1 std(y)."""
    sd = float(np.std(y))
    extent = float(np.max(np.ptp(X, axis=0)))
    return np.clip(np.array([sd, 0.15 * extent, 0.1 * sd]), lo, hi)


def _optimise(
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


def _farthest_points(X: FloatArray, n: int) -> FloatArray:
    """Greedy farthest-point subset of ``X`` with at most ``n`` distinct rows.

    Starts at the first sample (the start of the path) and repeatedly adds the
    sample farthest from those chosen, so the inducing set covers the path
    evenly whatever the sampling density. Stops early if all remaining
    samples coincide with chosen ones.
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


def fit_gp(
    X: FloatArray,
    y: FloatArray,
    *,
    mean: Literal["zero", "constant"] = "zero",
    restarts: int = 5,
    bounds: HyperparameterBounds = HyperparameterBounds(),
    fixed: Hyperparameters | None = None,
    seed: int = 0,
    extra_noise_var: FloatArray | None = None,
    approximation: Literal["auto", "exact", "sor"] = "auto",
    max_exact: int = MAX_EXACT,
    subset: int = SOR_SUBSET,
    inducing: int = INDUCING,
    initial: Hyperparameters | None = None,
) -> GaussianProcess:
    """Fit a SE-kernel GP by maximum marginal likelihood.

    Parameters
    ----------
    X : ndarray, shape (m, p)
        Training inputs, metres.
    y : ndarray, shape (m,)
        Noisy field samples, field units.
    mean : {"zero", "constant"}, default "zero"
        Prior mean: zero, or the empirical mean of ``y`` (subtracted before fitting).
    restarts : int, default 5
        Random restarts after the first start, drawn log-uniformly in ``bounds``.
    bounds : HyperparameterBounds
        Box bounds of the search, natural units.
    fixed : Hyperparameters, optional
        Use these hyperparameters and skip optimisation.
    seed : int, default 0
        Seed of the restart draws and of the SoR fitting subset.
    extra_noise_var : ndarray, shape (m,), optional
        Known per-sample noise variances added to ``noise**2``, field units squared.
    approximation : {"auto", "exact", "sor"}, default "auto"
        ``"auto"`` is exact for ``m <= max_exact`` and SoR otherwise.
    max_exact : int, default :data:`MAX_EXACT` (1000)
        Largest data set handled exactly by ``"auto"``.
    subset : int, default :data:`SOR_SUBSET` (500)
        Size of the random subset on which SoR hyperparameters are fitted
        (all samples when there are fewer).
    inducing : int, default :data:`INDUCING` (300)
        Number of SoR inducing points (farthest-point subset of ``X``).
    initial : Hyperparameters, optional
        First start of the optimiser instead of the data-driven guess (clipped
        into ``bounds``); used for warm starts.

    Returns
    -------
    GaussianProcess

    Notes
    -----
    The first start is ``initial`` or the data-driven guess ``alpha = std(y)``,
    ``beta = 0.15 * max extent of X``, ``sigma_n = 0.1 std(y)``, clipped into
    the bounds; the best of all starts and their L-BFGS-B optima is kept.

    Subset of regressors (R&W §8.3.1): with inducing inputs ``u`` and
    ``Lambda = diag(sigma_n^2 + extra_noise_var)``, the predictive mean is
    ``k_u*^T (K_uu + K_uf Lambda^-1 K_fu)^-1 K_uf Lambda^-1 y`` and the
    variance is the projected-process one (R&W §8.3.4), which, unlike the
    plain SoR variance, reverts to the prior away from the inducing points.
    Hyperparameters are fitted with the exact LML on a random subset of
    ``subset`` samples; ``inducing`` points are chosen from ``X`` by
    farthest-point sampling.
    """
    X = _as_inputs(X, "X")
    m = X.shape[0]
    y = _as_targets(y, m)
    extra = _as_extra_noise(extra_noise_var, m)
    if mean not in ("zero", "constant"):
        raise ValueError(f"mean must be 'zero' or 'constant', got {mean!r}")
    if approximation not in ("auto", "exact", "sor"):
        raise ValueError(f"approximation must be 'auto', 'exact' or 'sor', got {approximation!r}")
    for name, value, least in (
        ("restarts", restarts, 0),
        ("max_exact", max_exact, 1),
        ("subset", subset, 1),
        ("inducing", inducing, 1),
    ):
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < least:
            raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    if not isinstance(bounds, HyperparameterBounds):
        raise ValueError(f"bounds must be a HyperparameterBounds, got {type(bounds).__name__}")
    if fixed is not None and not isinstance(fixed, Hyperparameters):
        raise ValueError(f"fixed must be a Hyperparameters or None, got {type(fixed).__name__}")
    if initial is not None and not isinstance(initial, Hyperparameters):
        raise ValueError(f"initial must be a Hyperparameters or None, got {type(initial).__name__}")

    use_sor = approximation == "sor" or (approximation == "auto" and m > max_exact)
    mu = float(np.mean(y)) if mean == "constant" else 0.0
    yc = y - mu
    # Independent streams, so the restart draws do not depend on whether a subset is drawn.
    subset_rng, restart_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)
    )

    if fixed is not None:
        theta, n_restarts, converged = fixed.as_array(), 0, True
    else:
        if use_sor and m > subset:
            idx = np.sort(subset_rng.choice(m, size=subset, replace=False))
        else:
            idx = np.arange(m)
        objective = _LMLObjective(X[idx], yc[idx], None if extra is None else extra[idx])
        b = bounds.as_array()
        lo, hi = b[:, 0], b[:, 1]
        first = (
            np.clip(initial.as_array(), lo, hi)
            if initial is not None
            else _initial_guess(X[idx], yc[idx], lo, hi)
        )
        random_starts = np.exp(restart_rng.uniform(np.log(lo), np.log(hi), size=(restarts, 3)))
        theta, converged = _optimise(objective, [first, *random_starts], lo, hi)
        n_restarts = restarts
        del objective  # release its m x m work buffers before building the final factors
    hp = Hyperparameters(*(float(v) for v in theta))

    common = dict(
        X_train_=_readonly(X),
        y_train_=_readonly(y),
        hyperparameters_=hp,
        mean_=mu,
        n_restarts_=n_restarts,
        converged_=converged,
        extra_noise_var_=None if extra is None else _readonly(extra),
    )
    noise_diag = hp.noise**2 + (0.0 if extra is None else extra)
    if not use_sor:
        ks = _se_from_sqdist(_sqdist(X, X), hp.amplitude, hp.length_scale)
        L, jitter = _cholesky_with_jitter(ks, np.broadcast_to(noise_diag, (m,)))
        alpha = _cho_solve(L, yc)  # R&W Alg. 2.1
        lml = -0.5 * float(yc @ alpha) - float(np.sum(np.log(np.diag(L)))) - 0.5 * m * _LOG_2PI
        return GaussianProcess(
            **common,
            log_marginal_likelihood_=lml,
            jitter_=jitter,
            approximation_="exact",
            inducing_points_=None,
            _basis=_readonly(X),
            _weights=_readonly(alpha),
            _chol=_readonly(L),
            _chol_b=None,
        )

    U = _farthest_points(X, min(inducing, m))
    n = U.shape[0]
    lam = np.broadcast_to(noise_diag, (m,))
    if np.any(lam <= 0.0):
        raise ValueError("the SoR approximation needs positive noise on every sample")
    kuu = _se_from_sqdist(_sqdist(U, U), hp.amplitude, hp.length_scale)
    Luu, jitter = _cholesky_with_jitter(kuu, np.zeros(n))
    kuf = _se_from_sqdist(_sqdist(U, X), hp.amplitude, hp.length_scale)
    # V = Luu^-1 K_uf; B = I + V Lambda^-1 V^T = Luu^-1 (K_uu + K_uf Lambda^-1 K_fu) Luu^-T,
    # so everything reduces to n x n Cholesky solves.
    V = solve_triangular(Luu, kuf, lower=True, check_finite=False)
    Vs = V / np.sqrt(lam)
    B = Vs @ Vs.T
    B.flat[:: n + 1] += 1.0
    LB, info = lapack.dpotrf(B, lower=1, clean=1)
    if info != 0:
        raise ValueError("SoR matrix I + V Lambda^-1 V^T is not positive definite")
    r = solve_triangular(LB, V @ (yc / lam), lower=True, check_finite=False)
    # weights c with mean = k_u*^T c: c = Luu^-T LB^-T r
    c = solve_triangular(LB, r, lower=True, trans="T", check_finite=False)
    c = solve_triangular(Luu, c, lower=True, trans="T", check_finite=False)
    # DTC LML, log N(y | 0, Q_ff + Lambda), by the matrix determinant and
    # inversion lemmas: |Q + Lambda| = |B| |Lambda|,
    # y^T (Q + Lambda)^-1 y = y^T Lambda^-1 y - |r|^2.
    quad = float(yc @ (yc / lam)) - float(r @ r)
    logdet = 2.0 * float(np.sum(np.log(np.diag(LB)))) + float(np.sum(np.log(lam)))
    lml = -0.5 * (quad + logdet + m * _LOG_2PI)
    return GaussianProcess(
        **common,
        log_marginal_likelihood_=lml,
        jitter_=jitter,
        approximation_="sor",
        inducing_points_=_readonly(U),
        _basis=_readonly(U),
        _weights=_readonly(c),
        _chol=_readonly(Luu),
        _chol_b=_readonly(LB),
    )
