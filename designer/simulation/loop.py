"""Closed-loop simulation of plant, observer and controller with GPS switching (docs/design.md §1, §5).

    plant       ẋ  = A x + u + g
    observer    x̂̇ = A x̂ + u + v_r           v_r = k1 e1 + ḡ sgn(e1) with GPS, 0 without
    controller  u  = ẋ̄_d − A x̂ − k2 e2 − v_r

The plant is advanced by classical Runge–Kutta (RK4) with the fixed step ``simulation.dt``; the
disturbance is held over each step. Two loops (``simulation.loop``):

- ``digital`` (the default), the loop a robot runs: at each sample ``t_k = k·h`` (``h`` the control
  period ``1/simulation.control_rate``, a whole number ``h/dt`` of plant steps) the GPS flag is read
  from the TRUE position, and the observer's correction ``v_r = k1 e1 + ḡ sgn(e1)`` (0 without GPS)
  and the control ``u = c_k − A x̂ − k2 e2 − v_r`` are computed from the state at ``t_k``; a
  zero-order hold keeps u, v_r and the flag until ``t_{k+1}``. The feed-forward ``c_k`` is the
  reference's mean velocity over the coming period, ``(x̄_d(t_{k+1}) − x̄_d(t_k))/h`` (the planned
  reference is known ahead): the held motion then lands on the next setpoint, where holding
  ``ẋ̄_d(t_k)`` would leave a lag of order ``a·h/(2 λ(k2))`` wherever the reference accelerates
  (0.27 m on the paper's peak of 164 m/s² at 50 Hz). Plant and observer
  (``x̂̇ = A x̂ + u + v_r``, integrated by the computer with the same held inputs) take ``h/dt`` RK4
  steps in between.
- ``continuous``: GPS decided at the start of each step, u and v_r (with ``sgn(e1)``) evaluated
  afresh at every RK4 stage — the idealised loop of the paper.

**A lagged vehicle** (``vehicle:`` in the mission, designer.mission.settings.Vehicle; the digital
loop only). The command u no longer sets the velocity; the vehicle's velocity ``v`` follows it::

    plant       ẋ  = A x + v + g,     v̇ = sat_{a_max}((u − v)/τ),     v(0) = u(0)
    observer    x̂̇ = A x̂ + v + v_r

The command carries a feed-forward of the known lag: ``u_k`` is the paper's plus ``τ φ_k``, with
``φ_k = (Δẋ̄_d − A Δx̄_d)/h`` the reference's change over the coming period, so that the vehicle
follows the reference's acceleration without falling behind by ``τ·a`` (designer.prove.lag §2).
The saturation scales ``(u − v)/τ`` down to the norm ``a_max``, keeping its direction. The observer
integrates the vehicle's model from the same held command (the model is exact, so its velocity
equals the plant's ``v``, and one array serves both): e1 = x − x̂ then obeys the paper's equation,
and the lag shows in e2 alone (designer.prove.lag). Plant, velocity and observer take the RK4 steps
together. ``v(0) = u(0)``: the vehicle starts at the first command's velocity. Without
``vehicle:`` the loop is the paper's ideal agent, ``v = u``, computed as before, bit for bit.

Many runs are simulated together:
every array carries the runs on its first axis, and each run draws its disturbance from its own
seeded generator, so a run's numbers do not depend on which other runs share its batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from designer.mission.limits import WORK, check_memory
from designer.progress import Meter, duration
from designer.mission.model import Mission, MissionError
from designer.planning.dwell import rates
from designer.planning.phases import Design
from designer.planning.trajectory import reference
from designer.simulation.processes import sample

#: Disturbance models a run can be simulated under.
DISTURBANCES = ("random", "worst_e1", "outward", "none", "signal")
#: Most steps of one simulation (about 14 minutes at the measured 0.17 ms a step of one run): a
#: survey of hundreds of cycles at a 2 ms step needs some 10⁵–10⁶ (designer.mission.limits.WORK).
MAX_STEPS = int(WORK["run"].most)
#: Steps between two looks at the progress meter.
METER_EVERY = 10_000


@dataclass(frozen=True)
class Measurements:
    """Field samples of one run, taken while the reference is on the path (U2 phases).

    t : ndarray, shape (m,), s
    true : ndarray, shape (m, p), metres, where the sample was really taken
    estimated : ndarray, shape (m, p), metres, where the agent believes it was taken
    z : ndarray, shape (m,), field units, the noisy sample h(true) + N(0, σ²)
    V : ndarray, shape (m,), the Lyapunov function at the sample
    """

    t: np.ndarray
    true: np.ndarray
    estimated: np.ndarray
    z: np.ndarray
    V: np.ndarray


@dataclass(frozen=True)
class Run:
    """Simulated runs, ``K`` of them on the first axis.

    t : ndarray, shape (N+1,), s
    x, x_hat : ndarray, shape (K, N+1, n), true state and estimate (None when not recorded)
    x_d : ndarray, shape (N+1, n), the reference
    V : ndarray, shape (K, N+1), Lyapunov function ½‖e1‖² + ½‖e2‖²
    gps : ndarray of bool, shape (K, N+1), whether the true position is in X_a
    seeds : tuple of int, one per run
    disturbance : str, the disturbance model
    measurements : tuple of Measurements, one per run (empty when not recorded)
    command_gap : ndarray, shape (K, N+1), m/s, ‖u − v‖ of a lagged vehicle (None for the ideal agent)
    """

    t: np.ndarray
    x: np.ndarray | None
    x_hat: np.ndarray | None
    x_d: np.ndarray
    V: np.ndarray
    gps: np.ndarray
    seeds: tuple[int, ...]
    disturbance: str
    measurements: tuple[Measurements, ...]
    command_gap: np.ndarray | None = None

    @property
    def e1(self) -> np.ndarray:
        """Estimation error x − x̂, shape (K, N+1, n)."""
        return self.x - self.x_hat

    @property
    def e2(self) -> np.ndarray:
        """Tracking error x̂ − x̄_d, shape (K, N+1, n)."""
        return self.x_hat - self.x_d


def simulate(
    mission: Mission,
    design: Design,
    seeds: Sequence[int] | None = None,
    *,
    disturbance: str = "random",
    signal: np.ndarray | None = None,
    record: bool = True,
    meter: bool = False,
) -> Run:
    """Simulate the closed loop following ``design`` from the mission's initial state.

    Parameters
    ----------
    seeds : sequence of int, one run per seed (default: the mission's seed)
    disturbance : "random" (the mission's uniform model, drawn each step), "worst_e1"
        (``g = ḡ e1/‖e1‖``, the fastest growth of e1), "outward" (``ḡ`` along the position's
        outward direction, away from the nearest boundary point of X_a), "none" or "signal"
    signal : ndarray, shape (K, P, n), with ``disturbance="signal"``: the disturbance of each run,
        piecewise constant over ``P`` equal pieces of the simulated time (one run per row; the
        seeds then only seed the sensor noise)
    record : whether to keep the states and measurements (V and the GPS flag are always kept)
    meter : show progress with the time left when the run is estimated to take over 10 s
        (designer.progress.Meter)
    """
    seeds, signal = _runs(mission, seeds, disturbance, signal)
    K, n = len(seeds), mission.n
    dt = mission.simulation.dt
    steps = checked_steps(mission, design, K, record)
    t = np.arange(steps + 1) * dt
    # The reference at every step and half step, for the RK4 stages.
    half = np.arange(2 * steps + 1) * (dt / 2)
    xd_half, vd_half = reference(design, mission.path, half)
    chord = chords(mission, design, t) if mission.simulation.loop == "digital" else None
    loop = _Loop(mission, disturbance, _draws(mission, seeds, disturbance, signal, steps))
    x = np.tile(np.asarray(mission.x0, float), (K, 1))
    xh = np.tile(np.asarray(mission.x_hat0, float), (K, 1))
    V = np.empty((K, steps + 1))
    gps = np.empty((K, steps + 1), bool)
    xs, xhs = (np.empty((K, steps + 1, n)), np.empty((K, steps + 1, n))) if record else (None, None)
    estimate = max(steps / WORK["run"].per_second, K * steps / WORK["campaign"].per_second)
    progress = Meter("simulation", steps, "steps", estimate if meter else 0.0)
    held, v = None, None
    gap = np.empty((K, steps + 1)) if loop.lag else None
    for k in range(steps + 1):
        if k % METER_EVERY == 0:
            progress.update(k)
        on = mission.gps.contains(x[:, : mission.p])
        e1, e2 = x - xh, xh - xd_half[2 * k]
        V[:, k] = 0.5 * (np.einsum("ij,ij->i", e1, e1) + np.einsum("ij,ij->i", e2, e2))
        gps[:, k] = on
        if record:
            xs[:, k], xhs[:, k] = x, xh
        if k == steps:
            break
        if loop.digital and k % loop.every == 0:  # a sample: read GPS, compute and hold v_r and u
            held = loop.sample(x, xh, xd_half[2 * k], chord[k // loop.every], on)
            if loop.lag:
                held = loop.feed_forward(held, chord, k // loop.every)
        if loop.lag:
            v = held[0].copy() if v is None else v  # v(0) = u(0)
            gap[:, k] = np.linalg.norm(held[0] - v, axis=1)
            x, xh, v = loop.lagged_step(x, xh, v, k, held)
        else:
            x, xh = loop.step(x, xh, k, xd_half[2 * k : 2 * k + 3], vd_half[2 * k : 2 * k + 3], on, held)
    if loop.lag:
        gap[:, steps] = np.linalg.norm(held[0] - v, axis=1)

    check_finite(mission, t, V)
    measurements: tuple[Measurements, ...] = ()
    if record:
        measurements = tuple(
            _measure(mission, design, t, xs[r], xhs[r], V[r], seed) for r, seed in enumerate(seeds)
        )
    return Run(t=t, x=xs, x_hat=xhs, x_d=xd_half[::2], V=V, gps=gps, seeds=seeds, disturbance=disturbance,
               measurements=measurements, command_gap=gap)


def _draws(mission: Mission, seeds: tuple[int, ...], disturbance: str, signal: np.ndarray | None,
           steps: int) -> np.ndarray | None:
    """The disturbance of every step of every run ("random", "signal"), shape (K, steps, n), else None."""
    if disturbance == "random":
        return _random_disturbance(mission, seeds, steps)
    if disturbance == "signal":
        piece = np.minimum((np.arange(steps) * signal.shape[1]) // steps, signal.shape[1] - 1)
        return signal[:, piece]
    return None


def check_finite(mission: Mission, t: np.ndarray, V: np.ndarray) -> None:
    """Refuse a run that diverged (MissionError naming the first non-finite moment)."""
    if not np.all(np.isfinite(V)):
        k = int(np.argmax(~np.all(np.isfinite(V), axis=0)))
        raise MissionError(f"{mission.source}: the simulation diverged (non-finite state at t = {t[k]:.4g} s): "
                           "lower simulation.dt or the gains")


def chords(mission: Mission, design: Design, t: np.ndarray) -> np.ndarray:
    """The digital loop's feed-forward at each sample ``t_k = k·h``: the reference's mean velocity
    ``(x̄_d(t_k + h) − x̄_d(t_k))/h`` over the coming period, shape (samples + 1, n), state units/s
    (one sample past the last, for the lagged vehicle's ``c_{k+1}``)."""
    h = mission.simulation.control_period
    samples = np.arange(t[:: mission.simulation.substeps].size + 1) * h
    now, _ = reference(design, mission.path, samples)
    ahead, _ = reference(design, mission.path, samples + h)
    return (ahead - now) / h


def _runs(mission: Mission, seeds: Sequence[int] | None, disturbance: str,
          signal: np.ndarray | None) -> tuple[tuple[int, ...], np.ndarray | None]:
    """The seeds of the runs and, with ``disturbance="signal"``, the signal as an array of shape
    (K, P, n), checked against each other (one seed for K signals counts up from it)."""
    if disturbance not in DISTURBANCES:
        raise ValueError(f"disturbance must be one of {', '.join(DISTURBANCES)}, got {disturbance!r}")
    seeds = (mission.simulation.seed,) if seeds is None else tuple(int(s) for s in seeds)
    if disturbance != "signal":
        return seeds, signal
    signal = np.asarray(signal, float)
    if signal.ndim != 3 or signal.shape[2] != mission.n:
        raise ValueError(f"signal must have shape (K, pieces, {mission.n}), got {signal.shape}")
    if len(seeds) != signal.shape[0]:
        seeds = tuple(seeds[0] + i for i in range(signal.shape[0])) if len(seeds) == 1 else seeds
    if len(seeds) != signal.shape[0]:
        raise ValueError(f"signal has {signal.shape[0]} runs but {len(seeds)} seeds were given")
    return seeds, signal


def plant_steps(mission: Mission, design: Design) -> int:
    """The plant steps of one run of ``design``: its mission time and ``simulation.settle`` at ``simulation.dt``."""
    return int(np.ceil((design.mission_time + mission.simulation.settle) / mission.simulation.dt))


def settle_steps(mission: Mission) -> int:
    """The fewest plant steps a run of any design takes: its settling, ``simulation.settle / simulation.dt``
    (a command checks its work with it before its design is made)."""
    return math.ceil(mission.simulation.settle / mission.simulation.dt) + 1


def checked_steps(mission: Mission, design: Design, runs: int = 1, record: bool = True) -> int:
    """The plant steps of the simulation, refused (MissionError) when too many or too big for memory."""
    steps = plant_steps(mission, design)
    if steps > MAX_STEPS:
        raise MissionError(f"{mission.source}: simulation.dt: {steps} steps to simulate {design.mission_time:.4g} s "
                           f"and simulation.settle, more than designer allows ({MAX_STEPS}; about "
                           f"{duration(steps / WORK['run'].per_second)} on one core): raise simulation.dt "
                           "or lower simulation.settle")
    check_memory(mission.source, f"the simulation ({runs} run{'s' if runs > 1 else ''} of {steps} steps)",
                 memory_needed(steps, runs, mission.n, record) + 8.0 * steps * runs * (mission.vehicle is not None), "raise simulation.dt or lower simulation.settle")
    return steps


class _Loop:
    """The closed loop's right-hand sides (plant, observer, controller) and one RK4 step of it.

    draws : ndarray, shape (K, steps, n), the disturbance of each step ("random", "signal"), else None
    """

    def __init__(self, mission: Mission, disturbance: str, draws: np.ndarray | None):
        self.A, self.k1, self.k2 = (np.array(m) for m in (mission.A, mission.k1, mission.k2))
        self.gbar = rates(mission).gbar
        self.region, self.p, self.dt = mission.gps, mission.p, mission.simulation.dt
        self.disturbance, self.draws = disturbance, draws
        self.digital = mission.simulation.loop == "digital"
        self.every = mission.simulation.substeps
        self.lag = mission.vehicle is not None
        if self.lag:
            self.tau, self.a_max = mission.vehicle.velocity_lag, mission.vehicle.a_max

    def force(self, x, xh, k):
        """The disturbance g of step ``k``, shape (K, n)."""
        if self.disturbance in ("random", "signal"):
            return self.draws[:, k]
        if self.disturbance == "none":
            return np.zeros_like(x)
        if self.disturbance == "worst_e1":
            e1 = x - xh
            norm = np.linalg.norm(e1, axis=1, keepdims=True)
            return self.gbar * np.divide(e1, norm, out=np.zeros_like(e1), where=norm > 0)
        g = np.zeros_like(x)
        pos = x[:, : self.p]
        b = self.region.closest_boundary_point(pos)
        outward = np.where(self.region.contains(pos)[:, None], b - pos, pos - b)
        norm = np.linalg.norm(outward, axis=1, keepdims=True)
        g[:, : self.p] = self.gbar * np.divide(outward, norm, out=np.zeros_like(outward), where=norm > 0)
        return g

    def correction(self, x, xh, on):
        """The observer's v_r = k1 e1 + ḡ sgn(e1) where GPS is on, 0 elsewhere."""
        e1 = x - xh
        return on[:, None] * (e1 @ self.k1.T + self.gbar * np.sign(e1))

    def control(self, xh, xd, vd, v_r):
        """The controller's u = ẋ̄_d − A x̂ − k2 e2 − v_r."""
        return vd - xh @ self.A.T - (xh - xd) @ self.k2.T - v_r

    def sample(self, x, xh, xd, vd, on):
        """The held inputs (u, v_r) computed at a sample of the digital loop (``vd``: its feed-forward)."""
        v_r = self.correction(x, xh, on)
        return self.control(xh, xd, vd, v_r), v_r

    def held(self, x, xh, u, v_r, g):
        """ẋ and x̂̇ under held inputs."""
        return x @ self.A.T + u + g, xh @ self.A.T + u + v_r

    def rhs(self, x, xh, xd, vd, on, g):
        """ẋ and x̂̇ with u and v_r evaluated afresh (the continuous loop)."""
        v_r = self.correction(x, xh, on)
        u = self.control(xh, xd, vd, v_r)
        return self.held(x, xh, u, v_r, g)

    def step(self, x, xh, k, xd, vd, on, held):
        """One RK4 step from step ``k``; ``xd``, ``vd`` the reference at its start, middle and end,
        ``held`` the digital loop's held (u, v_r)."""
        g, dt = self.force(x, xh, k), self.dt
        if self.digital:
            f = lambda a, b, _: self.held(a, b, *held, g)  # noqa: E731
        else:
            f = lambda a, b, j: self.rhs(a, b, xd[j], vd[j], on, g)  # noqa: E731
        a1, b1 = f(x, xh, 0)
        a2, b2 = f(x + 0.5 * dt * a1, xh + 0.5 * dt * b1, 1)
        a3, b3 = f(x + 0.5 * dt * a2, xh + 0.5 * dt * b2, 1)
        a4, b4 = f(x + dt * a3, xh + dt * b3, 2)
        return x + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4), xh + dt / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)


    def feed_forward(self, held, chord, i):
        """The held (u, v_r) of sample ``i`` with the lag's feed-forward ``τ φ_i`` added to u:
        ``φ_i = (c_{i+1} − c_i)/h − A c_i`` from the chords ``c`` (designer.prove.lag §2; the reference
        moves by ``h c_i`` over the period)."""
        h = self.every * self.dt
        phi = (chord[i + 1] - chord[i]) / h - chord[i] @ self.A.T
        return held[0] + self.tau * phi, held[1]

    def vehicle(self, u, v):
        """The lagged vehicle's v̇ = sat_{a_max}((u − v)/τ), the saturation scaling the norm."""
        a = (u - v) / self.tau
        norm = np.linalg.norm(a, axis=1, keepdims=True)
        return a * np.minimum(1.0, self.a_max / np.maximum(norm, 1e-300))

    def lagged_step(self, x, xh, v, k, held):
        """One RK4 step of plant, vehicle and observer from step ``k`` under the held (u, v_r)."""
        g, dt, (u, v_r) = self.force(x, xh, k), self.dt, held
        f = lambda a, b, c: (a @ self.A.T + c + g, b @ self.A.T + c + v_r, self.vehicle(u, c))  # noqa: E731
        a1, b1, c1 = f(x, xh, v)
        a2, b2, c2 = f(x + 0.5 * dt * a1, xh + 0.5 * dt * b1, v + 0.5 * dt * c1)
        a3, b3, c3 = f(x + 0.5 * dt * a2, xh + 0.5 * dt * b2, v + 0.5 * dt * c2)
        a4, b4, c4 = f(x + dt * a3, xh + dt * b3, v + dt * c3)
        return tuple(z + dt / 6.0 * (p + 2 * q + 2 * r + w) for z, p, q, r, w in
                     ((x, a1, a2, a3, a4), (xh, b1, b2, b3, b4), (v, c1, c2, c3, c4)))


def memory_needed(steps: int, runs: int, n: int, record: bool = True) -> float:
    """Bytes :func:`simulate` allocates: per step V and the GPS flag (9 bytes), the drawn
    disturbance and, when recorded, the states and estimates (8 n bytes each) per run; the
    reference at every half step with its velocity and the work arrays of its evaluation
    (about 40 n bytes a step, measured)."""
    return float(steps) * (runs * (9 + 8 * n * (3 if record else 1)) + 40 * n + 16)


def _random_disturbance(mission: Mission, seeds: tuple[int, ...], steps: int) -> np.ndarray:
    """The mission's disturbance process (designer.simulation.processes), shape (K, steps, n),
    each run from its own generator (seed, stream 0)."""
    d = mission.disturbance
    return np.stack([sample(d.process, d.low, d.high, mission.n, steps, mission.simulation.dt,
                            np.random.default_rng([s, 0])) for s in seeds])


def sample_times(mission: Mission, design: Design) -> np.ndarray:
    """When the sensor samples, s, shape (m,): at ``sensor.rate`` while the reference follows the
    path (U2 phases). Known from the design alone, so ``designer check`` counts them before any run."""
    rate = mission.sensor.rate
    times = [np.arange(np.ceil(ph.t0 * rate), np.floor(ph.t1 * rate) + 1) / rate
             for ph in design.phases if ph.kind == "U2"]
    return np.unique(np.concatenate(times)) if times else np.empty(0)


def sample_steps(mission: Mission, design: Design) -> np.ndarray:
    """The plant steps (indices into a run's ``t``, shape (m,)) at which the sensor samples: each of
    :func:`sample_times` moved onto the nearest step of ``simulation.dt``."""
    k = np.rint(sample_times(mission, design) / mission.simulation.dt).astype(int)
    return np.clip(k, 0, plant_steps(mission, design))


def _measure(mission: Mission, design: Design, t, x, x_hat, V, seed: int) -> Measurements:
    """Sample the field at the sensor rate while the reference follows the path."""
    p = mission.p
    k = sample_steps(mission, design)
    true, est = x[k, :p], x_hat[k, :p]
    noise = np.random.default_rng([seed, 1]).normal(0.0, mission.sensor.sigma, k.size)
    return Measurements(t=t[k], true=true, estimated=est, z=mission.field.value(true) + noise, V=V[k])
