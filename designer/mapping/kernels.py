"""The squared-exponential kernel and the Cholesky factorisation of its matrices.

    k(x, x') = alpha^2 exp(-|x - x'|^2 / (2 beta^2)),

with ``alpha`` (field units) the amplitude and ``beta`` (metres) the length scale. Every GP in
:mod:`designer.mapping.gp` builds its covariance matrices here, from squared distances computed once
(:func:`sqdist`), and factorises them with :func:`cholesky_with_jitter`, which adds jitter only
when the plain factorisation fails.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack
from scipy.spatial.distance import cdist

__all__ = ["FloatArray", "as_inputs", "cho_solve", "cholesky_with_jitter", "se_from_sqdist", "se_kernel", "sqdist"]

FloatArray = NDArray[np.float64]

#: First jitter, relative to the mean of the covariance diagonal.
_JITTER_START = 1e-10
#: Largest jitter tried, relative to the mean of the covariance diagonal. At
#: this level the condition number is at most ~m * 1e6, which Cholesky in
#: double precision handles for any positive semi-definite matrix.
_JITTER_CAP = 1e-6


def as_inputs(X: object, name: str, p: int | None = None) -> FloatArray:
    """``X`` as a finite float array of GP inputs, shape (m, p), metres.

    Parameters
    ----------
    X : array_like
        The inputs.
    name : str
        The argument's name, for the error message.
    p : int, optional
        The number of columns required (any if None).

    Raises
    ------
    ValueError
        Naming ``name``, if ``X`` is not 2-D with at least one row and column (``p`` columns if
        given), or holds a non-finite value.
    """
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


def sqdist(a: FloatArray, b: FloatArray) -> FloatArray:
    """Squared Euclidean distances, shape (len(a), len(b)), metres^2.

    ``cdist`` sums squared differences directly, so the diagonal of
    ``sqdist(X, X)`` is exactly zero and small distances keep full relative
    precision (the ``|a|^2 + |b|^2 - 2 a.b`` expansion loses both).
    """
    return cdist(a, b, "sqeuclidean")


def se_from_sqdist(d2: FloatArray, amplitude: float, length_scale: float) -> FloatArray:
    """The SE covariances ``alpha^2 exp(-d2 / (2 beta^2))`` of squared distances ``d2`` (any shape, metres^2),
    field units squared; ``d2`` is not modified. No argument checks: callers pass checked values."""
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
    a = as_inputs(a, "a")
    b = as_inputs(b, "b", p=a.shape[1])
    if not (np.isfinite(amplitude) and amplitude > 0.0):
        raise ValueError(f"amplitude must be finite and > 0, got {amplitude!r}")
    if not (np.isfinite(length_scale) and length_scale > 0.0):
        raise ValueError(f"length_scale must be finite and > 0, got {length_scale!r}")
    return se_from_sqdist(sqdist(a, b), amplitude, length_scale)


def cholesky_with_jitter(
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


def cho_solve(L: FloatArray, b: FloatArray) -> FloatArray:
    """``K^-1 b`` from the lower Cholesky factor ``L`` of ``K`` (shape (n, n)); ``b`` shape (n,) or (n, k)."""
    x, info = lapack.dpotrs(L, b, lower=1)
    if info != 0:
        raise RuntimeError(f"dpotrs argument error {info}")
    return x
