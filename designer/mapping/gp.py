"""Gaussian-process regression with a squared-exponential kernel: the fitted model and its fit.

The model is

    z_i = h(x_i) + eps_i,   h ~ GP(mu, k),   eps_i ~ N(0, sigma_n^2 + s_i),
    k(x, x') = alpha^2 exp(-|x - x'|^2 / (2 beta^2)),

where ``mu`` is a constant prior mean (zero or the empirical mean of the
data), ``alpha`` (field units) is the amplitude, ``beta`` (metres) the length
scale, ``sigma_n`` (field units) the homoscedastic observation-noise standard
deviation and ``s_i >= 0`` an optional known per-sample extra noise variance
(field units squared; the noisy-input GP in :mod:`designer.mapping.nigp` uses it).

Hyperparameters are fitted by maximising the log marginal likelihood in
log space with L-BFGS-B and analytic gradients (Rasmussen & Williams 2006,
"Gaussian Processes for Machine Learning", hereafter R&W, Alg. 2.1 and
eq. 5.9; :mod:`designer.mapping.likelihood`). For large data sets a subset-of-regressors
approximation is used (R&W §8.3; :mod:`designer.mapping.sor`); see :func:`fit_gp`. The kernel
and its Cholesky factorisation are in :mod:`designer.mapping.kernels`, the hyperparameters in
:mod:`designer.mapping.hyperparameters`.

All linear algebra goes through Cholesky factorisations; no inverse of the
covariance matrix is formed in the predictive equations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.linalg import solve_triangular

from designer.mapping.hyperparameters import HyperparameterBounds, Hyperparameters
from designer.mapping.kernels import FloatArray, as_inputs, cho_solve, cholesky_with_jitter, se_from_sqdist, sqdist
from designer.mapping.likelihood import as_extra_noise, as_targets, fit_hyperparameters, log_density
from designer.mapping.sor import INDUCING, SOR_SUBSET, fitting_subset, sor_factors

# The hyperparameters and the SoR sizes are part of fit_gp's signature, so they are importable from
# here too; their homes are designer.mapping.hyperparameters and designer.mapping.sor.
__all__ = ["MAX_EXACT", "SOR_SUBSET", "INDUCING", "GaussianProcess", "HyperparameterBounds", "Hyperparameters", "fit_gp"]

#: Largest data set fitted exactly by ``approximation="auto"``. Each LML evaluation of an exact fit
#: costs O(m³) (a 1000-sample one ~0.2 s on one core, a fit ~80 of them per start); above this the
#: subset of regressors fits its hyperparameters on :data:`SOR_SUBSET` samples, so a map's cost
#: stops growing as m³. The paper's 47 samples, and any mission up to this count, are exact.
MAX_EXACT = 1000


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
        Xs = as_inputs(Xs, "Xs", p=self.X_train_.shape[1])
        hp = self.hyperparameters_
        ks = se_from_sqdist(sqdist(Xs, self._basis), hp.amplitude, hp.length_scale)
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
        Xs = as_inputs(Xs, "Xs", p=self.X_train_.shape[1])
        hp = self.hyperparameters_
        kw = se_from_sqdist(sqdist(Xs, self._basis), hp.amplitude, hp.length_scale)
        kw *= self._weights
        return (kw @ self._basis - kw.sum(axis=1)[:, None] * Xs) / hp.length_scale**2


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

    Above ``max_exact`` samples (or with ``approximation="sor"``) the model is the
    subset-of-regressors approximation of :mod:`designer.mapping.sor`, its hyperparameters fitted with
    the exact LML on a random subset of ``subset`` samples.
    """
    X, y, extra = _checked(X, y, extra_noise_var, mean, approximation, restarts, max_exact, subset, inducing,
                           bounds, fixed, initial)
    use_sor = approximation == "sor" or (approximation == "auto" and X.shape[0] > max_exact)
    mu = float(np.mean(y)) if mean == "constant" else 0.0
    yc = y - mu
    if fixed is not None:
        theta, n_restarts, converged = fixed.as_array(), 0, True
    else:
        theta, converged = _fitted_hyperparameters(X, yc, extra, use_sor, bounds, restarts, initial, subset, seed)
        n_restarts = restarts
    hp = Hyperparameters(*(float(v) for v in theta))
    fitted = dict(X_train_=_readonly(X), y_train_=_readonly(y), hyperparameters_=hp, mean_=mu, n_restarts_=n_restarts,
                  converged_=converged, extra_noise_var_=None if extra is None else _readonly(extra))
    noise_diag = np.broadcast_to(hp.noise**2 + (0.0 if extra is None else extra), y.shape)
    if use_sor:
        return _sor_model(fitted, X, yc, noise_diag, hp, inducing)
    return _exact_model(fitted, X, yc, noise_diag, hp)


def _fitted_hyperparameters(
    X: FloatArray,
    yc: FloatArray,
    extra: FloatArray | None,
    use_sor: bool,
    bounds: HyperparameterBounds,
    restarts: int,
    initial: Hyperparameters | None,
    subset: int,
    seed: int,
) -> tuple[FloatArray, bool]:
    """The maximum-LML hyperparameters ``[alpha, beta, sigma_n]`` of :func:`fit_gp` (on the SoR's
    fitting subset if ``use_sor``) and whether L-BFGS-B converged for them
    (:func:`designer.mapping.likelihood.fit_hyperparameters`)."""
    # Independent streams, so the restart draws do not depend on whether a subset is drawn.
    subset_rng, restart_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)
    )
    idx = fitting_subset(X.shape[0], subset, subset_rng) if use_sor else np.arange(X.shape[0])
    return fit_hyperparameters(X[idx], yc[idx], None if extra is None else extra[idx], bounds, restarts, initial,
                               restart_rng)


def _checked(
    X: object, y: object, extra_noise_var: object, mean: object, approximation: object, restarts: object,
    max_exact: object, subset: object, inducing: object, bounds: object, fixed: object, initial: object,
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """The arguments of :func:`fit_gp` checked: ``X``, ``y`` and ``extra_noise_var`` as float
    arrays; a ValueError naming the first bad argument otherwise."""
    X = as_inputs(X, "X")
    m = X.shape[0]
    y = as_targets(y, m)
    extra = as_extra_noise(extra_noise_var, m)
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
    return X, y, extra


def _exact_model(fitted: dict, X: FloatArray, yc: FloatArray, noise_diag: FloatArray,
                 hp: Hyperparameters) -> GaussianProcess:
    """The exact GP at ``hp``: ``fitted`` (the model's data and fit fields) plus the Cholesky
    factor of ``K + Lambda`` and the weights ``(K + Lambda)^-1 yc`` (R&W Alg. 2.1)."""
    ks = se_from_sqdist(sqdist(X, X), hp.amplitude, hp.length_scale)
    L, jitter = cholesky_with_jitter(ks, noise_diag)
    alpha = cho_solve(L, yc)  # R&W Alg. 2.1
    return GaussianProcess(
        **fitted,
        log_marginal_likelihood_=log_density(yc, alpha, L),
        jitter_=jitter,
        approximation_="exact",
        inducing_points_=None,
        _basis=_readonly(X),
        _weights=_readonly(alpha),
        _chol=_readonly(L),
        _chol_b=None,
    )


def _sor_model(fitted: dict, X: FloatArray, yc: FloatArray, noise_diag: FloatArray, hp: Hyperparameters,
               inducing: int) -> GaussianProcess:
    """The SoR approximation at ``hp`` (:func:`designer.mapping.sor.sor_factors`) on ``inducing`` points:
    ``fitted`` (the model's data and fit fields) plus its factors."""
    sor = sor_factors(X, yc, noise_diag, hp, inducing)
    return GaussianProcess(
        **fitted,
        log_marginal_likelihood_=sor.log_marginal_likelihood,
        jitter_=sor.jitter,
        approximation_="sor",
        inducing_points_=_readonly(sor.inducing),
        _basis=_readonly(sor.inducing),
        _weights=_readonly(sor.weights),
        _chol=_readonly(sor.chol_uu),
        _chol_b=_readonly(sor.chol_b),
    )


def _readonly(arr: FloatArray) -> FloatArray:
    """A read-only float copy of ``arr``, for the frozen model."""
    arr = np.array(arr, dtype=float)  # own copy, so freezing cannot affect the caller
    arr.setflags(write=False)
    return arr
