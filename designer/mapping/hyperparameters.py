"""The hyperparameters of the squared-exponential GP and the box bounds of their search.

``amplitude`` (alpha, field units), ``length_scale`` (beta, metres) and ``noise`` (sigma_n, field
units) of the model in :mod:`designer.mapping.gp`; a mission fixes or bounds them in its ``map:`` section,
and gives in ``map.prior`` (:class:`Prior`) those a design's map is predicted with before flight.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from designer.mapping.kernels import FloatArray

__all__ = ["HyperparameterBounds", "Hyperparameters", "Prior"]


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


@dataclass(frozen=True)
class Prior:
    """The GP hyperparameters a design's map is predicted with before flight (``map.prior``;
    :mod:`designer.mapping.prediction`), in the units a user knows them by.

    Parameters
    ----------
    length_scale : float
        ``beta`` > 0, metres (the kernel is isotropic: one length for every axis).
    signal_variance : float
        ``alpha^2`` > 0, field units squared.
    noise_variance : float
        ``sigma_n^2`` > 0, field units squared (positive: the sparse form needs noise on every sample).
    """

    length_scale: float
    signal_variance: float
    noise_variance: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"Prior.{f.name} must be finite and > 0, got {value!r}")

    def as_hyperparameters(self) -> Hyperparameters:
        """The same model as :class:`Hyperparameters` (standard deviations instead of variances)."""
        return Hyperparameters(float(np.sqrt(self.signal_variance)), self.length_scale,
                               float(np.sqrt(self.noise_variance)))
