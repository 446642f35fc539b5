"""The value of a design's samples before flight: the map's predicted posterior std (docs/design.md §11).

A GP's posterior variance depends on where the samples are, on their noise and on the
hyperparameters, never on the values measured. So before any flight a design already says how
uncertain its map will be: its samples are the reference at the measurement times (the rule the
simulation samples by, designer.simulation.loop.sample_times on the plant's dt grid), and each
sample's position error has the variance the design guarantees (designer.mapping.fieldmap.planned_variance,
the bound ‖x − x̂‖ ≤ √(2V̄(t)) read as two standard deviations — the map's ``design`` input noise,
planned, not realised). That input noise becomes output noise as in the noisy-input GP
(designer.mapping.nigp: slopeᵀ Σx slope) with the slope replaced by its prior expectation: for the SE
kernel every component of the gradient of a prior draw has E[(∂h/∂x_j)²] = α²/β²
(:func:`expected_slope_square`), so a sample gets the extra variance (α²/β²)·Σ_j Σx,jj. The posterior
std is then that of designer.mapping.gp.fit_gp with these inputs and noise, fixed hyperparameters,
exact up to MAX_EXACT samples and the map's subset of regressors above, on the map's grid and band.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from designer.mapping.fieldmap import (FieldMap, band_points, blas_threads, grid, map_mission, planned_variance,
                                       predict_in_chunks)
from designer.mapping.gp import INDUCING, MAX_EXACT, fit_gp
from designer.mapping.hyperparameters import Hyperparameters
from designer.mission.model import Mission
from designer.planning.phases import Design
from designer.planning.trajectory import reference
from designer.simulation.loop import sample_steps

#: Where a prediction's hyperparameters come from: the mission's ``map.prior``, or (without one)
#: those a run fitted on its own noisy-input map.
SOURCES = ("prior", "fitted")


@dataclass(frozen=True)
class Prediction:
    """A design's predicted map uncertainty.

    xs, ys : ndarray, shape (g,), metres, the map's grid axes
    std : ndarray, shape (g, g), field units, the predicted posterior std on the grid (``std[j, i]`` at ``(xs[i], ys[j])``)
    band_points : ndarray, shape (k, 2), metres; band_std : ndarray, shape (k,), field units, the std there
    positions : ndarray, shape (m, 2), metres, the planned sample positions
    extra_noise_var : ndarray, shape (m,), field units², the input noise as output noise
    hyperparameters : Hyperparameters, what the prediction assumed
    source : one of :data:`SOURCES`
    approximation : "exact" or "sor", the GP form used (as the map's for the same sample count)
    """

    xs: np.ndarray
    ys: np.ndarray
    std: np.ndarray
    band_points: np.ndarray
    band_std: np.ndarray
    positions: np.ndarray
    extra_noise_var: np.ndarray
    hyperparameters: Hyperparameters
    source: str
    approximation: str

    def to_dict(self) -> dict:
        """The ``prediction`` part of ``summary.json``: the stds in field units, over the domain
        grid and the band, and what they assumed."""
        hp = self.hyperparameters
        return {
            "source": self.source, "approximation": self.approximation, "samples": int(len(self.positions)),
            "hyperparameters": {"amplitude": hp.amplitude, "length_scale": hp.length_scale, "noise": hp.noise},
            "mean_std": float(np.mean(self.std)), "max_std": float(np.max(self.std)),
            "mean_std_band": float(np.mean(self.band_std)), "max_std_band": float(np.max(self.band_std)),
        }


def expected_slope_square(hp: Hyperparameters) -> float:
    """E[(∂h/∂x_j)²] under the GP prior, per axis, (field units/m)².

    The derivative of a zero-mean GP is a zero-mean GP with covariance ∂²k/∂x_j∂x'_j; for
    k = α² exp(−|x − x'|²/(2β²)) that is α²/β² (1 − (x_j − x'_j)²/β²) exp(·), which at x = x' is α²/β²."""
    return hp.amplitude**2 / hp.length_scale**2


def planned_samples(mission: Mission, design: Design, *, certificate=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where and when ``design`` plans to sample, and the variance of each sample's position error.

    The times are those of designer.simulation.loop.sample_times moved onto the plant's step grid,
    as the simulation takes them; the positions the reference there (x–y of a 3-D mission, whose
    map is on its survey plane).

    Returns
    -------
    t : ndarray, shape (m,), s
    positions : ndarray, shape (m, 2), metres
    var : ndarray, shape (m, 2), metres², per axis (designer.mapping.fieldmap.planned_variance)
    """
    t = sample_steps(mission, design) * mission.simulation.dt  # the simulation's t[k], t = arange(steps + 1)·dt
    positions = reference(design, mission.path, t)[0][:, :2]
    var = planned_variance(mission, design, t, certificate=certificate)[:, :2]
    return t, positions, var


def predict_map(mission: Mission, design: Design, hyperparameters: Hyperparameters, *, source: str = "prior",
                certificate=None, input_noise: bool = True, max_exact: int = MAX_EXACT) -> Prediction:
    """The predicted posterior std of ``design``'s map on the map's grid and band (module docstring).

    Parameters
    ----------
    hyperparameters : Hyperparameters, the GP's (``map.prior`` or fitted on a run's map)
    source : one of :data:`SOURCES`, recorded with the prediction
    certificate : the design's designer.prove.certificate.Certificate (computed when needed and not given)
    input_noise : whether the position errors count (False: the samples as if exactly placed)
    max_exact : the most samples predicted with the exact GP (the sparse form above, as the map)
    """
    _, positions, var = planned_samples(mission, design, certificate=certificate)
    extra = expected_slope_square(hyperparameters) * var.sum(axis=1) if input_noise else np.zeros(len(positions))
    return posterior_std(mission, positions, extra, hyperparameters, source=source, max_exact=max_exact)


def posterior_std(mission: Mission, positions: np.ndarray, extra_noise_var: np.ndarray, hyperparameters: Hyperparameters,
                  *, source: str = "prior", max_exact: int = MAX_EXACT) -> Prediction:
    """The posterior std on the map's grid and band of samples at ``positions`` (m, 2), metres, each
    with the output noise ``noise² + extra_noise_var`` (m,), field units²: designer.mapping.gp.fit_gp
    with these hyperparameters fixed, exact up to ``max_exact`` samples and its subset of regressors
    above — the same model the map fits, whatever values the samples will take."""
    if source not in SOURCES:
        raise ValueError(f"source must be one of {', '.join(SOURCES)}, got {source!r}")
    plane = map_mission(mission)
    xs, ys, points = grid(plane)
    band = band_points(plane)
    m = len(positions)
    # One BLAS thread when the largest matrix factorised — (m, m) exact, the inducing points' above
    # max_exact (no hyperparameter fit here) — is small, as in fit_map (designer.mapping.fieldmap.SMALL_GP).
    largest = m if m <= max_exact else min(INDUCING, m)
    with blas_threads(largest):
        # The targets do not enter the posterior variance: zeros stand for the unknown values.
        gp = fit_gp(positions, np.zeros(m), fixed=hyperparameters, extra_noise_var=extra_noise_var, max_exact=max_exact)
        _, std = predict_in_chunks(gp, points)
        _, band_std = predict_in_chunks(gp, band)
    return Prediction(xs, ys, std.reshape(ys.size, xs.size), band, band_std, np.asarray(positions, float),
                      np.asarray(extra_noise_var, float), hyperparameters, source, gp.approximation_)


def run_hyperparameters(mission: Mission, fmap: FieldMap) -> tuple[Hyperparameters, str]:
    """What a run predicts its design's map with, and their source (:data:`SOURCES`): the mission's
    ``map.prior``, else the hyperparameters of the run's own noisy-input map (of its
    estimated-positions map when it has none) — the field's scale as the flight found it."""
    if mission.map.prior is not None:
        return mission.map.prior.as_hyperparameters(), "prior"
    model = fmap.models.get("noisy_input", fmap.models["estimated_positions"])
    return model.gp.hyperparameters_, "fitted"


def summary_line(p: dict) -> str:
    """The run table's line of the design's map predicted before flight, from summary.json's
    ``prediction`` (:meth:`Prediction.to_dict`)."""
    source = "map.prior" if p["source"] == "prior" else "no map.prior: hyperparameters fitted on this run's map"
    return (f"posterior std before flight, domain mean {p['mean_std']:.3g} / max {p['max_std']:.3g}, "
            f"band mean {p['mean_std_band']:.3g} / max {p['max_std_band']:.3g} ({p['samples']} planned samples; {source})")
