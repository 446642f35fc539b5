"""The map: GP models of the field from a run's measurements, judged against the truth (docs/design.md §6).

Three models: the paper's two (Fig. 6) — one trained on the TRUE sample positions (what the map
could be with perfect localisation), one on the ESTIMATED positions (what the agent really has) —
and a noisy-input GP (McHutchon & Rasmussen 2011, designer.mapping.nigp) given what the agent knows of its
position error (:func:`input_noise`; the mission's ``map.input_noise`` says which): the observer's
own estimate — the second moment of the error, propagated from the error it measured at its last
GPS fix under the mission's disturbance model; or the positions the observer predicts, with only
the covariance of their error; or the design's guarantee ‖x − x̂‖ ≤ √(2V̄(t)), read as two
standard deviations per axis. The hyperparameters of every model are fitted within ``map.bounds``,
or fixed to ``map.hyperparameters``. All models are judged on a grid over the whole domain — far
from the path that mostly measures extrapolation — and on test points laid along the band of
half-width ``band`` around the path, where the data are (:func:`band_points`: every band/2 of arc,
at five offsets across it, so a long survey is judged along all of its path, not on the few grid
points a coarse grid drops near it): RMSE, nRMSE, the fraction of band points within ±2σ, and the
mean negative log predictive density.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import expm
from threadpoolctl import threadpool_limits

from designer.mapping.gp import MAX_EXACT, GaussianProcess, fit_gp
from designer.mapping.nigp import fit_noisy_input_gp
from designer.mapping.sor import INDUCING, SOR_SUBSET
from designer.mission.limits import check_memory
from designer.mission.model import Mission, MissionError
from designer.planning.dwell import rates
from designer.planning.phases import Design
from designer.prove.certificate import certify
from designer.simulation.loop import Measurements, Run

#: GPs whose largest factorised matrix is smaller than this run on one BLAS thread (see fit_map).
SMALL_GP = 2000
#: The fewest measurements a map is fitted to.
MIN_MEASUREMENTS = 2

#: The models of the map, by the sample positions (and input noise) they are trained on.
MODELS = ("true_positions", "estimated_positions", "noisy_input")


@dataclass(frozen=True)
class Metrics:
    """How well one model matches the field.

    rmse, nrmse : float, on the domain grid (nRMSE = RMSE / (max h − min h) over the grid)
    rmse_band, nrmse_band : float, on the band's test points (normalised by the same grid range)
    calibration_band : float, fraction of band points whose error lies within ±2σ of the model
    nlpd_band : float, mean negative log predictive density of the truth on the band, nats
    """

    rmse: float
    nrmse: float
    rmse_band: float
    nrmse_band: float
    calibration_band: float
    nlpd_band: float


@dataclass(frozen=True)
class Model:
    """One fitted model: the GP, its mean and std on the grid (shape (g, g)), its metrics."""

    gp: GaussianProcess
    mean: np.ndarray
    std: np.ndarray
    metrics: Metrics


@dataclass(frozen=True)
class FieldMap:
    """The map of a run.

    xs, ys : ndarray, shape (g,), metres, grid axes
    truth : ndarray, shape (g, g), the true field on the grid (``truth[j, i]`` at ``(xs[i], ys[j])``)
    band_points : ndarray, shape (k, 2), metres, the test points of the band (:func:`band_points`)
    models : dict of name → Model
    measurements : Measurements
    """

    xs: np.ndarray
    ys: np.ndarray
    truth: np.ndarray
    band_points: np.ndarray
    models: dict[str, Model]
    measurements: Measurements


def metrics(truth: np.ndarray, mean: np.ndarray, band_truth: np.ndarray, band_mean: np.ndarray,
            band_std: np.ndarray) -> Metrics:
    """RMSE and nRMSE of a prediction on the grid (``truth``, ``mean``: any shape), and RMSE, nRMSE,
    2σ calibration and NLPD on the band's test points (``band_*``: shape (k,)); both nRMSEs are
    normalised by the range of the truth over the grid."""
    span = float(truth.max() - truth.min())
    span = span if span > 0.0 else float("nan")  # a flat field has no scale to normalise by: nRMSE is undefined
    rmse = float(np.sqrt(np.mean((mean - truth) ** 2)))
    err = band_mean - band_truth
    rmse_band = float(np.sqrt(np.mean(err**2)))
    var = np.maximum(band_std, 1e-12) ** 2
    nlpd = float(np.mean(0.5 * np.log(2 * np.pi * var) + 0.5 * err**2 / var))
    calibration = float(np.mean(np.abs(err) <= 2.0 * band_std))
    return Metrics(rmse, rmse / span, rmse_band, rmse_band / span, calibration, nlpd)


def grid(mission: Mission) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The test grid: axes ``xs, ys`` (g,) and points (g·g, 2), ``points[j·g + i] = (xs[i], ys[j])``."""
    (x0, x1), (y0, y1) = mission.field.domain
    g = mission.map.grid
    xs, ys = np.linspace(x0, x1, g), np.linspace(y0, y1, g)
    X, Y = np.meshgrid(xs, ys)
    return xs, ys, np.column_stack([X.ravel(), Y.ravel()])


#: Most test points on the band; a longer path gets its stations spaced wider than band/2.
BAND_POINTS_MAX = 20_000

#: Offsets across the path of the band's test points, in units of the band's half-width.
BAND_OFFSETS = (-1.0, -0.5, 0.0, 0.5, 1.0)


def band_points(mission: Mission) -> np.ndarray:
    """The test points of the band, shape (k, 2), metres: stations every ``band/2`` of arc along the
    path (wider apart past :data:`BAND_POINTS_MAX` points), each with points at 0, ±band/2 and ±band
    along the path's normal, kept where they lie in the field's domain. Every point is within
    ``band`` of the path, and the band is covered evenly however long the path is."""
    path, band = mission.path, mission.map.band
    stations = int(np.ceil(path.length / (band / 2.0))) + 1
    stations = max(3, min(stations, BAND_POINTS_MAX // len(BAND_OFFSETS)))
    xy = np.asarray(path.samples(stations), float)[:, :2]
    # Tangents by central differences of the evenly spaced stations: one-sided at an open path's
    # ends; a closed path's last station is its first, so it is dropped and the differences wrap.
    if path.closed:
        xy = xy[:-1]
        tangent = np.roll(xy, -1, axis=0) - np.roll(xy, 1, axis=0)
    else:
        tangent = np.gradient(xy, axis=0)
    norm = np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.divide(tangent[:, ::-1] * [-1.0, 1.0], norm, out=np.zeros_like(tangent), where=norm > 0)
    points = (xy[None] + band * np.asarray(BAND_OFFSETS)[:, None, None] * normal[None]).reshape(-1, 2)
    (x0, x1), (y0, y1) = mission.field.domain[:2]
    inside = (points[:, 0] >= x0) & (points[:, 0] <= x1) & (points[:, 1] >= y0) & (points[:, 1] <= y1)
    return np.unique(points[inside], axis=0)


@dataclass(frozen=True)
class InputNoise:
    """What the noisy-input model is trained on.

    positions : ndarray, shape (m, p), metres, where the samples are placed
    var : ndarray, shape (m, p), metres², the variance per axis of each position's error
    """

    positions: np.ndarray
    var: np.ndarray


def input_noise(mission: Mission, design: Design, run: Run, index: int = 0, *,
                certificate=None) -> dict[str, InputNoise]:
    """What the agent knows of the position error e1 = x − x̂ at each measurement of run ``index``.

    The observer's own estimate carries the error it measured at its last GPS fix (the last step
    with GPS before the sample) forward through ė1 = A e1 + g, with g drawn from the mission's
    disturbance model (the mean and variance of the uniform box, held over each step of length dt):
    a predicted error E[e1] and its covariance.

    Returns
    -------
    dict of kind → InputNoise:
    "observed" — at the estimated positions, with the second moment E[e1_j²] of the error as
        the variance: how far x̂ may be off, the predicted drift counted as noise;
    "corrected" — at the positions the observer predicts, x̂ + E[e1], with the covariance of e1 as
        the variance: the predicted drift removed, only its uncertainty left. As good as the
        disturbance model: a wrong mean shifts the samples instead of blurring them;
    "design" — at the estimated positions, with the guaranteed bound ‖e1‖ ≤ √(2V̄(t)) (V̄ the design's
        planned bound, the certified one for certified designs) read as two standard deviations
        per axis: (√(2V̄)/2)².

    certificate : the design's designer.prove.certificate.Certificate (designer.pipeline.assess), read
        for a certified design; computed here when not given
    """
    meas = run.measurements[index]
    p, dt = mission.p, mission.simulation.dt
    design_var = planned_variance(mission, design, meas.t, certificate=certificate)

    A = np.array(mission.A)
    lo, hi = mission.disturbance.low, mission.disturbance.high
    mean_g, var_g = np.full(mission.n, (lo + hi) / 2.0), np.full(mission.n, (hi - lo) ** 2 / 12.0)
    gps, t = run.gps[index], run.t
    e1 = run.x[index] - run.x_hat[index]
    k = np.clip(np.searchsorted(t, meas.t, side="right") - 1, 0, t.size - 1)
    # The last step with GPS at or before each step (step 0 when there is none yet).
    last = np.maximum.accumulate(np.where(gps, np.arange(t.size), 0))[k]
    Phi, Gamma, Q = error_propagation(A, t[k] - t[last], dt, var_g)
    drift = (np.einsum("kij,kj->ki", Phi, e1[last]) + Gamma @ mean_g)[:, :p]
    cov = np.diagonal(Q, axis1=1, axis2=2)[:, :p]
    return {
        "observed": InputNoise(meas.estimated, drift**2 + cov),
        "corrected": InputNoise(meas.estimated + drift, cov),
        "design": InputNoise(meas.estimated, design_var),
    }


def planned_variance(mission: Mission, design: Design, t: np.ndarray, *, certificate=None) -> np.ndarray:
    """The variance per axis of the position error at the times ``t`` (s, shape (m,)) that the
    design guarantees: ``(√(2V̄(t))/2)²``, the bound ‖e1‖ ≤ √(2V̄) read as two standard deviations,
    with V̄ the certified bound for a certified design (``certificate``, computed when not given),
    the planned one otherwise. Shape (m, p), metres². Known before flight: the map's "design" input
    noise and the prediction of designer.mapping.prediction both read it."""
    if design.certified:
        cert = certify(mission, design) if certificate is None else certificate
        V_design = np.interp(t, cert.t, cert.V_bar)
    else:
        V_design = design.bound(rates(mission), t)
    return np.repeat((np.sqrt(2.0 * V_design) / 2.0)[:, None] ** 2, mission.p, axis=1)


def error_propagation(A: np.ndarray, tau: np.ndarray, dt: float, var_g: np.ndarray):
    """Φ = e^{Aτ}, Γ = ∫₀^τ e^{As} ds and Q = dt ∫₀^τ e^{As} diag(var_g) e^{Aᵀs} ds at each τ:
    the mean map, the drift of a constant disturbance, and the covariance of step-held white draws.

    Exact (to rounding): the offsets are visited in increasing order and each is reached from the
    previous one by the step δ between them, with Φ(τ+δ) = Φ(τ)Φ(δ), Γ(τ+δ) = Γ(τ) + Φ(τ)Γ(δ) and
    Q(τ+δ) = Q(τ) + Φ(τ)Q(δ)Φ(τ)ᵀ (split the integral at τ). Each distinct step costs two block
    exponentials (:func:`_step`); samples at a fixed rate repeat the same few steps.

    Parameters
    ----------
    A : ndarray, shape (n, n), 1/s
    tau : ndarray, shape (k,), s, ≥ 0, the times since the last GPS fix
    dt : float, s, the simulation step (the disturbance is held over each step)
    var_g : ndarray, shape (n,), the variance of each disturbance component

    Returns
    -------
    Phi, Gamma, Q : ndarray, shape (k, n, n) each (Γ in s, Q in state units²)
    """
    tau = np.asarray(tau, float)
    n = A.shape[0]
    Phi, Gamma, Q = np.empty((tau.size, n, n)), np.empty((tau.size, n, n)), np.empty((tau.size, n, n))
    steps: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    P, G, C, at = np.eye(n), np.zeros((n, n)), np.zeros((n, n)), 0.0
    order = np.argsort(tau, kind="stable")
    for i in order:
        delta = float(tau[i]) - at
        if delta > 0.0:
            # Steps equal to rounding (offsets on the dt grid differ by rounding only) share one.
            key = round(delta / dt, 6) if dt > 0 else delta
            if key not in steps:
                steps[key] = _step(A, delta, var_g)
            Pd, Gd, Cd = steps[key]
            P, G, C = P @ Pd, G + P @ Gd, C + P @ Cd @ P.T
            at = float(tau[i])
        Phi[i], Gamma[i], Q[i] = P, G, dt * C
    return Phi, Gamma, Q


def _step(A: np.ndarray, delta: float, var_g: np.ndarray):
    """e^{Aδ}, ∫₀^δ e^{As} ds and ∫₀^δ e^{As} diag(var_g) e^{Aᵀs} ds by block exponentials:
    expm([[A, I], [0, 0]] δ) = [[e^{Aδ}, Γ], [0, I]], and Van Loan's (1978, Theorem 1)
    expm([[−A, D], [0, Aᵀ]] δ) = [[·, F12], [0, F22]] with the integral = F22ᵀ F12."""
    n = A.shape[0]
    mean = np.zeros((2 * n, 2 * n))
    mean[:n, :n], mean[:n, n:] = A, np.eye(n)
    E = expm(mean * delta)
    cov = np.zeros((2 * n, 2 * n))
    cov[:n, :n], cov[:n, n:], cov[n:, n:] = -A, np.diag(var_g), A.T
    F = expm(cov * delta)
    C = F[n:, n:].T @ F[:n, n:]
    return E[:n, :n], E[:n, n:], 0.5 * (C + C.T)


def fit_map(mission: Mission, measurements: Measurements, noise: InputNoise | None = None) -> FieldMap:
    """Fit the models to the measurements and judge them on the grid and the band.

    noise : InputNoise, the positions and position-error variances of the noisy-input model
        (:func:`input_noise`, the kind ``mission.map.input_noise`` names); that model is fitted only
        when it is given.

    A 3-D mission is mapped on its survey plane (:func:`map_inputs`).
    """
    check_map(mission, measurements.z.size)
    # Small GPs run on one BLAS thread: their matrices are tiny, and a second thread spinning on a
    # busy 2-core machine slowed the paper's map from 0.08 s to 2–9 s (measured). Above MAX_EXACT
    # samples the largest matrix factorised is the SoR subset's, small again.
    m = measurements.z.size
    mission, measurements = map_inputs(mission, measurements)
    if noise is not None:
        noise = InputNoise(np.asarray(noise.positions)[:, :2], np.asarray(noise.var)[:, :2])
    with blas_threads(m if m <= MAX_EXACT else SOR_SUBSET):
        return _fit_map(mission, measurements, noise)


def blas_threads(largest: int):
    """A context in which BLAS runs on one thread when ``largest`` (the order of the largest matrix
    a GP factorises) is under :data:`SMALL_GP`, on all of them otherwise (see fit_map)."""
    return threadpool_limits(limits=1 if largest < SMALL_GP else None, user_api="blas")


def check_map(mission: Mission, samples: int) -> None:
    """Refuse, before any fit, a map of ``samples`` measurements of ``mission`` that cannot be
    made: too few samples, more memory than designer allows, no test point in the band, a flat
    field. ``designer check`` calls it with the design's sample count (designer.pipeline.preflight),
    :func:`fit_map` with the run's.

    Raises
    ------
    MissionError
        Naming the key to change.
    """
    if samples < MIN_MEASUREMENTS:
        raise MissionError(f"{mission.source}: sensor.rate: the run took {samples} measurements "
                           f"({mission.sensor.rate:g} Hz while on the path); a map needs at least {MIN_MEASUREMENTS}: "
                           "raise sensor.rate (or lower design.v_max: a slower agent spends longer on the path)")
    mission = map_mission(mission)
    m, g, k = samples, mission.map.grid, len(band_points(mission))
    # Prediction holds a (grid² + band points, basis) kernel matrix and its solve, fitting an (s, s)
    # one per restart: basis = s = m for an exact GP; above MAX_EXACT the SoR's inducing points and
    # subset, plus its (inducing, m) cross-covariances.
    exact = m <= MAX_EXACT
    basis, s = (m, m) if exact else (min(INDUCING, m), SOR_SUBSET)
    check_memory(mission.source, f"the map ({m} samples, a {g}×{g} grid, {k} band points)",
                 8.0 * (3 * (g * g + k) * basis + 6 * s * s + (0 if exact else 3 * basis * m)),
                 "lower map.grid or sensor.rate")
    if not k:
        raise MissionError(f"{mission.source}: map.band: no test point within {mission.map.band:g} m of the path "
                           "lies in field.domain: widen field.domain to cover the path")
    truth = mission.field.value(grid(mission)[2])
    if not np.ptp(truth) > 0.0:
        raise MissionError(f"{mission.source}: field: the field is flat over the map's grid (every value {truth.flat[0]:.3g}): "
                           "nothing to map; check field.sources, field.gamma and field.domain")


def _fit_map(mission: Mission, measurements: Measurements, noise: InputNoise | None) -> FieldMap:
    band = band_points(mission)
    xs, ys, points = grid(mission)
    shape = (ys.size, xs.size)
    truth = mission.field.value(points).reshape(shape)
    band_truth = mission.field.value(band)
    options = dict(
        mean=mission.map.mean, restarts=mission.map.restarts, seed=mission.simulation.seed,
        bounds=mission.map.bounds, fixed=mission.map.hyperparameters,
    )
    gps = {
        "true_positions": fit_gp(measurements.true, measurements.z, **options),
        "estimated_positions": fit_gp(measurements.estimated, measurements.z, **options),
    }
    if noise is not None:
        gps["noisy_input"], _ = fit_noisy_input_gp(noise.positions, measurements.z, noise.var, **options)
    models = {}
    for name, gp in gps.items():
        mean, std = predict_in_chunks(gp, points)
        band_mean, band_std = predict_in_chunks(gp, band)
        models[name] = Model(gp, mean.reshape(shape), std.reshape(shape),
                             metrics(truth, mean.reshape(shape), band_truth, band_mean, band_std))
    return FieldMap(xs, ys, truth, band, models, measurements)


#: Test points predicted at once: bounds the (samples × points) matrices of the predictive std.
PREDICT_CHUNK = 4096


def predict_in_chunks(gp: GaussianProcess, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std at ``points`` (k, 2), in chunks of :data:`PREDICT_CHUNK` points."""
    parts = [gp.predict(points[i:i + PREDICT_CHUNK]) for i in range(0, len(points), PREDICT_CHUNK)]
    return np.concatenate([m for m, _ in parts]), np.concatenate([s for _, s in parts])


class ProjectedPath:
    """The x–y projection of a 3-D path, for the 2-D map (its samples, length and ends)."""

    dim = 2

    def __init__(self, path):
        self.path = path
        self.closed = path.closed
        self.length = float(path.length)

    def point(self, s):
        return np.asarray(self.path.point(s))[..., :2]

    def samples(self, n: int) -> np.ndarray:
        return np.asarray(self.path.samples(n))[..., :2]


def survey_depth(mission: Mission) -> float:
    """The z of a 3-D mission's survey plane: the mean z of the path (exact for a planar sweep)."""
    return float(np.mean(mission.path.samples(2001)[:, 2]))


def map_inputs(mission: Mission, measurements: Measurements) -> tuple[Mission, Measurements]:
    """What :func:`designer.mapping.fieldmap.fit_map` is given. A 2-D mission as it is. A 3-D mission is
    mapped on its survey plane ``z = z0`` (:func:`survey_depth`), since the map of designer.mapping.fieldmap
    is 2-D: the field is sliced there (:meth:`Field.slice`, exact), the path and the samples are
    projected to x–y, and the samples keep their values (taken at the true 3-D positions, so off the
    plane by the tracking error)."""
    if mission.p == 2:
        return mission, measurements
    projected = replace(measurements, true=measurements.true[:, :2], estimated=measurements.estimated[:, :2])
    return map_mission(mission), projected


def map_mission(mission: Mission) -> Mission:
    """The 2-D mission the map sees (:func:`map_inputs`): ``mission`` itself, or a 3-D mission on its survey plane."""
    if mission.p == 2:
        return mission
    return mission.on_survey_plane(survey_depth(mission), ProjectedPath(mission.path))
