"""Disturbance processes: how a random run's disturbance ``g(t)`` moves inside the mission's box.

Every process samples only the box ``[low, high]ⁿ`` (which lies in the ball ``‖g‖ ≤ ḡ`` the
certificate covers), so a run under any of them is a run the certificate speaks for:

- ``white``: a new uniform draw every plant step (the mission file's default). At a 1 kHz step
  such noise averages out over a stay outside GPS, and the runs never come near the worst case.
- ``constant``: one uniform draw per run, held (a current, a wind, a bias).
- ``ou``: an Ornstein–Uhlenbeck process ``z`` per component with correlation time ``τ``
  (stationary N(0, 1), started from that law), passed through the bounded map
  ``low + (high − low) Φ(z)`` (Φ the standard normal CDF): each sample is uniform on the box
  and neighbouring samples are correlated over about ``τ``.
- ``piecewise``: a new uniform draw at the instants of a Poisson process of rate ``switch_rate``
  (gusts), held between them.
- ``mixture``: each run draws one of the above with the probabilities ``weights``.

A run's samples come only from its own generator, so they do not depend on the other runs.
"""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.signal import lfilter
from scipy.special import ndtr

#: The processes a mission's ``disturbance.process`` may name.
PROCESSES = ("white", "constant", "ou", "piecewise", "mixture")
#: The processes a mixture mixes.
COMPONENTS = ("white", "constant", "ou", "piecewise")
#: The mixture ``designer validate`` simulates by default: mostly the correlated processes a
#: stay outside GPS feels (white noise averages out), some white for the old behaviour.
VALIDATE_WEIGHTS = (("white", 0.1), ("constant", 0.4), ("ou", 0.3), ("piecewise", 0.2))


class ProcessError(ValueError):
    """A disturbance process specified wrongly (the field named)."""


@dataclass(frozen=True)
class Process:
    """A disturbance process (see the module docstring).

    kind : one of :data:`PROCESSES`
    correlation_time : float, s, the OU process's correlation time τ (``ou`` and mixtures)
    switch_rate : float, 1/s, the Poisson rate of new draws (``piecewise`` and mixtures)
    weights : tuple of (component, probability), the mixture's, summing to 1
    """

    kind: str = "white"
    correlation_time: float = 1.0
    switch_rate: float = 1.0
    weights: tuple[tuple[str, float], ...] = VALIDATE_WEIGHTS

    def __post_init__(self):
        if self.kind not in PROCESSES:
            raise ProcessError(f"process: must be one of {', '.join(PROCESSES)}, got {self.kind!r}")
        for name in ("correlation_time", "switch_rate"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ProcessError(f"{name}: must be a finite number > 0, got {value!r}")
        names = [c for c, _ in self.weights]
        if not names or any(c not in COMPONENTS for c in names) or len(set(names)) != len(names):
            raise ProcessError(f"weights: must map distinct processes of {', '.join(COMPONENTS)} to probabilities, got {names}")
        probabilities = [w for _, w in self.weights]
        if any(not (math.isfinite(w) and w >= 0) for w in probabilities) or abs(sum(probabilities) - 1.0) > 1e-9:
            raise ProcessError(f"weights: must be ≥ 0 and sum to 1, got {probabilities}")


def sample(process: Process, low: float, high: float, n: int, steps: int, dt: float,
           rng: np.random.Generator, out: np.ndarray | None = None) -> np.ndarray:
    """One run's disturbance at every plant step, shape (steps, n), each entry in ``[low, high]``.

    dt : float, s, the plant step over which each sample is held
    rng : the run's own generator (``white`` draws from it exactly as designer always has)
    out : ndarray, shape (steps, n), written and returned when given (the same numbers)
    """
    out = np.empty((steps, n)) if out is None else out
    kind = process.kind
    if kind == "mixture":
        kind = process.weights[choose(process, rng)][0]
    if kind == "white":
        return _white(low, high, rng, out)
    if kind == "constant":
        return _held(rng.uniform(low, high, n), out)
    if kind == "piecewise":
        return _piecewise(process.switch_rate, low, high, dt, rng, out)
    return _ou(process.correlation_time, low, high, dt, rng, out)


def choose(process: Process, rng: np.random.Generator) -> int:
    """The mixture component a run draws (its index in ``process.weights``), with the probabilities
    of the weights: what ``rng.choice(len(weights), p=weights)`` returns from the same generator
    (one ``rng.random()`` against the normalised cumulative weights), without its checks of ``p``,
    which the Process made when it was built."""
    return bisect.bisect_right(_cumulative(process.weights), rng.random())


@functools.lru_cache(maxsize=16)
def _cumulative(weights: tuple[tuple[str, float], ...]) -> tuple[float, ...]:
    """The normalised cumulative weights of a mixture (computed once per mixture: every run of a
    campaign chooses against the same)."""
    cdf = np.cumsum([w for _, w in weights])
    cdf /= cdf[-1]
    return tuple(cdf.tolist())


def _held(level: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``out`` filled with ``level`` at every step: the first step, then copies of the steps filled
    so far (contiguous copies, where a broadcast of n values a row loops once per row)."""
    out[:1] = level
    done = 1
    while done < out.shape[0]:
        more = min(done, out.shape[0] - done)
        out[done : done + more] = out[:more]
        done += more
    return out


def _white(low: float, high: float, rng: np.random.Generator, out: np.ndarray) -> np.ndarray:
    """``rng.uniform(low, high, out.shape)`` written into ``out``: ``low + (high − low) U`` from
    the generator's doubles U in [0, 1), as numpy's uniform computes it."""
    rng.random(out=out)
    out *= high - low
    out += low
    return out


def _piecewise(rate: float, low: float, high: float, dt: float, rng: np.random.Generator,
               out: np.ndarray) -> np.ndarray:
    """Uniform draws renewed at Poisson instants of ``rate`` 1/s (exponential gaps), held between."""
    steps, n = out.shape
    horizon, gaps = steps * dt, []
    total = 0.0
    while total < horizon:  # about rate·horizon + 1 gaps
        gap = rng.exponential(1.0 / rate, 64)
        gaps.append(gap)
        total += float(gap.sum())
    instants = np.cumsum(np.concatenate(gaps))
    instants = instants[instants < horizon]
    levels = rng.uniform(low, high, (instants.size + 1, n))
    # The piece holding step k is the number of switches at or before its start k·dt: piece j + 1
    # starts at the first step whose start is not before the j-th switch.
    starts = np.searchsorted(np.arange(steps) * dt, instants, side="left")
    for level, a, b in zip(levels, np.append(0, starts), np.append(starts, steps)):
        if b > a:
            _held(level, out[a:b])
    return out


def _ou(tau: float, low: float, high: float, dt: float, rng: np.random.Generator, out: np.ndarray) -> np.ndarray:
    """The OU process sampled exactly at the steps (AR(1) with ``a = e^{−dt/τ}``), mapped into the box."""
    a = math.exp(-dt / tau)
    drive = rng.standard_normal(out.shape)
    drive[1:] *= math.sqrt(1.0 - a * a)  # z[0] from the stationary law N(0, 1)
    z = lfilter([1.0], [1.0, -a], drive, axis=0)  # z[k] = a z[k−1] + drive[k]
    ndtr(z, out=z)
    z *= high - low
    z += low
    # Φ(z) ∈ [0, 1]; the clip only guards low + (high − low)·1 rounding above high.
    return np.clip(z, low, high, out=out)


def for_validation(process: Process, named: bool, override: str | None = None) -> Process:
    """The process ``designer validate`` simulates: ``override`` (``--process``) when given, else the
    mission's when its file names one, else the mixture (with the file's parameters): white noise
    alone averages out over a stay outside GPS and never nears the worst case."""
    if override is not None and override not in PROCESSES:
        raise ProcessError(f"process: must be one of {', '.join(PROCESSES)}, got {override!r}")
    return replace(process, kind=override or (process.kind if named else "mixture"))
