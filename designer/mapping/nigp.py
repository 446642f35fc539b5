"""Noisy-input Gaussian process (NIGP).

McHutchon & Rasmussen (2011), "Gaussian Process Training with Input Noise",
NIPS 24. A sample recorded at an estimated position ``x~ = x + e`` with
``e ~ N(0, Sigma_x)`` is, to first order in ``e``,

    z = h(x~) - dh/dx(x~)^T e + eps,

so the input noise acts as extra output noise of variance
``dh/dx^T Sigma_x dh/dx``. NIGP takes the slope ``dh/dx`` from the posterior
mean of the GP itself and alternates between computing slopes and refitting
the GP with the resulting heteroscedastic noise. Here ``Sigma_x`` is known per
sample (the localisation error), diagonal, and is not learned.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from designer.mapping.gp import MAX_EXACT, GaussianProcess, fit_gp
from designer.mapping.hyperparameters import HyperparameterBounds, Hyperparameters
from designer.mapping.kernels import FloatArray, as_inputs
from designer.mapping.likelihood import as_targets
from designer.mapping.sor import INDUCING, SOR_SUBSET

__all__ = ["NIGPInfo", "fit_noisy_input_gp"]


@dataclass(frozen=True, eq=False)
class NIGPInfo:
    """Diagnostics of a noisy-input GP fit.

    Attributes
    ----------
    iterations : int
        Number of slope updates computed after the initial plain GP fit.
    converged : bool
        Whether the relative changes fell below ``tol`` before ``max_iter``.
    extra_noise_var : ndarray, shape (m,)
        Extra noise variance used by the returned GP,
        ``sum_j slopes[:, j]**2 * Sigma_x[:, j]``, field units squared.
    slopes : ndarray, shape (m, p)
        Posterior-mean gradients at the training inputs from which
        ``extra_noise_var`` was computed, field units per metre.
    """

    iterations: int
    converged: bool
    extra_noise_var: FloatArray
    slopes: FloatArray


def _relative_change(new: FloatArray, old: FloatArray) -> float:
    """``max |new - old| / max |old|`` (0 if equal, infinite if only ``old`` is zero).

    Normalising by the largest entry rather than entry by entry keeps samples
    with near-zero extra noise (flat parts of the field) from dominating.
    """
    diff = float(np.max(np.abs(new - old)))
    scale = float(np.max(np.abs(old)))
    if diff == 0.0:
        return 0.0
    return diff / scale if scale > 0.0 else np.inf


def _hyperparameter_change(new: Hyperparameters, old: Hyperparameters) -> float:
    """The largest relative change of a hyperparameter, ``max_j |new_j - old_j| / old_j`` (0 if equal)."""
    old_theta = old.as_array()
    step = np.abs(new.as_array() - old_theta)
    # where= skips unchanged entries, e.g. a fixed zero noise
    return float(np.max(np.divide(step, old_theta, out=np.zeros(3), where=step > 0)))


def _checked(X: object, y: object, input_var: object, max_iter: object, tol: object
             ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The arguments of :func:`fit_noisy_input_gp` checked: ``X`` (m, p), ``y`` (m,) and the input-noise
    variances per axis, shape (m, p); a ValueError naming the first bad argument otherwise."""
    X = as_inputs(X, "X")
    m, p = X.shape
    y = as_targets(y, m)
    var = np.asarray(input_var, dtype=float)
    if var.shape == (m,):
        var = np.repeat(var[:, None], p, axis=1)
    elif var.shape != (m, p):
        raise ValueError(f"input_var must have shape ({m},) or ({m}, {p}), got shape {var.shape}")
    if not np.all(np.isfinite(var)) or np.any(var < 0.0):
        raise ValueError("input_var must be finite and non-negative")
    if not isinstance(max_iter, (int, np.integer)) or isinstance(max_iter, bool) or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    if not (np.isfinite(tol) and tol > 0.0):
        raise ValueError(f"tol must be finite and > 0, got {tol!r}")
    return X, y, var


def fit_noisy_input_gp(
    X: FloatArray,
    y: FloatArray,
    input_var: FloatArray,
    *,
    mean: Literal["zero", "constant"] = "zero",
    restarts: int = 5,
    bounds: HyperparameterBounds = HyperparameterBounds(),
    fixed: Hyperparameters | None = None,
    seed: int = 0,
    max_iter: int = 20,
    tol: float = 1e-4,
    approximation: Literal["auto", "exact", "sor"] = "auto",
    max_exact: int = MAX_EXACT,
    subset: int = SOR_SUBSET,
    inducing: int = INDUCING,
) -> tuple[GaussianProcess, NIGPInfo]:
    """Fit a GP whose training inputs carry known Gaussian noise.

    Parameters
    ----------
    X : ndarray, shape (m, p)
        Estimated (noisy) sample positions, metres.
    y : ndarray, shape (m,)
        Field samples, field units.
    input_var : ndarray, shape (m,) or (m, p)
        Input-noise variance per sample, metres squared: isotropic if (m,),
        per axis if (m, p).
    mean, restarts, bounds, fixed, seed, approximation, max_exact, subset, inducing
        As in :func:`designer.mapping.gp.fit_gp`. Restarts are used only for the
        initial plain fit; later refits are warm-started from the previous
        hyperparameters.
    max_iter : int, default 20
        Maximum number of slope updates.
    tol : float, default 1e-4
        Stop when the relative change of the extra noise variance and of each
        hyperparameter between successive fits are all below ``tol``.

    Returns
    -------
    gp : GaussianProcess
        The GP fitted with ``extra_noise_var = info.extra_noise_var``; its
        ``predict`` gives the latent field's mean and std.
    info : NIGPInfo

    Notes
    -----
    Iteration k computes slopes ``s = grad m_{k-1}(X)`` of the previous
    posterior mean (analytic, :meth:`GaussianProcess.mean_gradient`), sets the
    extra noise to ``sum_j s_j^2 Sigma_x,j`` (the diagonal of
    ``d f_bar Sigma_x d f_bar^T`` in McHutchon & Rasmussen 2011) and refits. If the new extra noise
    equals the previous one exactly, the refit would solve the same problem,
    so the previous GP is kept; in particular, zero input noise returns the
    plain :func:`fit_gp` result.
    """
    X, y, var = _checked(X, y, input_var, max_iter, tol)
    options = dict(mean=mean, bounds=bounds, fixed=fixed, seed=seed, approximation=approximation,
                   max_exact=max_exact, subset=subset, inducing=inducing)
    gp = fit_gp(X, y, restarts=restarts, **options)
    extra = np.zeros(X.shape[0])
    converged = False
    for iterations in range(1, max_iter + 1):  # max_iter >= 1: the loop body always runs
        slopes = gp.mean_gradient(X)
        new_extra = np.sum(slopes**2 * var, axis=1)
        if np.array_equal(new_extra, extra):
            converged = True
            break
        new_gp = fit_gp(X, y, restarts=0, initial=gp.hyperparameters_, extra_noise_var=new_extra, **options)
        change = max(_relative_change(new_extra, extra),
                     _hyperparameter_change(new_gp.hyperparameters_, gp.hyperparameters_))
        gp, extra = new_gp, new_extra
        if change < tol:
            converged = True
            break
    info = NIGPInfo(iterations=iterations, converged=converged, extra_noise_var=extra, slopes=slopes)
    return gp, info
