"""The step recursion of the digital loop's certificate (designer.prove.certificate), made fast.

The certificate under the digital loop carries a bound ``r̄1`` on ‖e1‖ step by step: a step is with
GPS when the reference's depth in ``X_a`` over the control period before it reaches the error
radius, and ``r̄1`` then decays (the norm argument towards its floor, or the component law within a
stretch of certain GPS); otherwise it grows by the mission's growth law. The recursion is
sequential, one step per ``simulation.dt``: 10⁶ steps on a loop of 200 cycles, 4·10⁶ on one of 1000.

Between the moments where the flag turns, the recursion has closed forms. Without GPS, after
the first step of a stretch, the growth law starts from ``max(r̄1, c)`` with a constant ``c`` (the
floor, or the component law's entry), the bound grows, so that start is ``r̄1`` itself and the
carried quantity follows the affine map ``q → q·e^{grow·h} + push``: its iterates are one linear
filter (:func:`scipy.signal.lfilter`); taken only where the growth law cannot shrink the bound
(``e^{grow·h} ≥ 1``, ``push ≥ 0``), elsewhere every step is run. With GPS, ``r̄1`` is the least of
the norm argument's decays and the component law's bound (:func:`_certain_run`). :func:`held_radii`
computes a stretch at once from its first step, checks the flag of every step of it against the
bounds so computed, and ends the stretch at the first step whose flag turns; only the first step
of a stretch without GPS after one with it is run alone. The result agrees with the step-by-step
recursion to rounding (the filter iterates ``q`` where the recursion goes through
``r̄1 = √(2 level(q))`` and back each step), and so do the flags (tests/test_heldpass.py).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter

from designer.planning.dwell import expm1_ratio


def e2_windows(e2: np.ndarray, period: float, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """The largest of ``e2`` (per control period, shape (m,)) over each ``[t0, t1]`` (s), as
    :meth:`designer.prove.certificate.Hold.e2_over` takes it, for arrays of windows at once."""
    if period == 0.0:
        return np.zeros(len(t0))
    lo = np.minimum(np.maximum(0, np.floor(t0 / period)), e2.size - 1).astype(np.int64)
    hi = np.minimum(np.maximum(lo + 1, np.ceil(t1 / period) + 1), e2.size).astype(np.int64)
    out = e2[lo].copy()
    for j in range(1, int((hi - lo).max(initial=1))):
        out = np.maximum(out, e2[np.minimum(lo + j, hi - 1)])
    return out


#: Most steps of certain GPS computed at once (:func:`_certain_run`), and the largest total decay
#: factor e^{ℓ·steps} within one such chunk (its closed form divides by the decay so far).
CHUNK = 4096
CHUNK_DECAY = 200.0


def _certain_run(hold, k: int, r1: np.ndarray, t: np.ndarray, depth: np.ndarray, e2: np.ndarray, back: int, tracked: bool,
                 stretch: tuple[float, float], down: float, length: int) -> int:
    """Steps ``k, k + 1, …`` with GPS certain (step ``k`` is), at most ``length``: fills ``r1[k + 1 :]``
    and returns how many were with GPS.

    With GPS ``r̄1`` steps by ``r ↦ min(f(r), B_j)``: the norm argument's ``f(r) = R + max(r − R, 0)·d``
    (R the floor, d = ``down``; none when R is infinite) and the component law's bound ``B_j`` at
    step ``j`` of the stretch (none without the law). ``f`` is monotone, so after ``n`` steps
    ``r̄1 = min(B_n, R + dⁿ·min_{i<n} u_i d^{−i})`` with ``u_0 = max(r̄1(k) − R, 0)``,
    ``u_i = max(B_i − R, 0)``: all steps at once, the first whose depth misses the radius ending them."""
    t1 = t[k + 1: k + 1 + length]
    law = hold.components
    if law is not None:
        periods = np.maximum(0.0, np.floor((t1 - stretch[1]) / law.period - 1e-9))
        B = np.sqrt(law.beta ** (2.0 * periods) * stretch[0] ** 2 + law.floor**2)
    else:
        B = np.full(len(t1), math.inf)
    if math.isfinite(hold.floor):
        R = hold.floor
        u = np.maximum(np.concatenate([[r1[k]], B[:-1]]) - R, 0.0)
        n = np.arange(len(t1), dtype=float)
        norm = R + np.minimum.accumulate(u * down ** (-n)) * down ** (n + 1.0)
        new = np.minimum(B, norm)
    else:
        new = B
    taken = _first_flip(k, r1, new, depth, e2, back, tracked, certain=True)
    r1[k + 1: k + 1 + taken] = new[:taken]
    return taken


def _uncertain_run(k: int, r1: np.ndarray, depth: np.ndarray, e2: np.ndarray, back: int, tracked: bool,
                   start: float, law: tuple, length: int) -> int:
    """Steps ``k, k + 1, …`` without GPS after one without GPS (step ``k`` is), at most ``length``:
    fills ``r1[k + 1 :]`` and returns how many were without GPS. Each grows from ``max(r̄1, c)``
    (``start`` for the first), which after the first is r̄1 itself: the carried quantity follows
    ``q ↦ q·up + push`` (``law = (scale, power, up, push)``), one linear filter."""
    scale, power, up, push = law
    with np.errstate(over="ignore", invalid="ignore"):  # a bound past any float is +inf, as it should read
        q0 = (scale * (0.5 * np.float64(start) ** 2)) ** power
        q = lfilter([1.0], [1.0, -up], np.full(length, push), zi=[up * q0])[0]
        new = np.maximum(np.sqrt(2.0 * np.maximum(q ** (1.0 / power) / scale, 0.0)), start)
    taken = _first_flip(k, r1, new, depth, e2, back, tracked, certain=False)
    r1[k + 1: k + 1 + taken] = new[:taken]
    return taken


def _radius(worst, e, tracked: bool):
    """The error radius (m) where ‖e1‖ ≤ ``worst`` and ‖e2‖ ≤ ``e`` (floats or arrays): their sum when
    the certificate is tracked, else ``2√((worst² + e²)/2)``."""
    return worst + e if tracked else 2.0 * np.sqrt(0.5 * worst**2 + 0.5 * e**2)


def _first_flip(k: int, r1: np.ndarray, new: np.ndarray, depth: np.ndarray, e2: np.ndarray, back: int, tracked: bool,
                certain: bool) -> int:
    """How many of steps ``k, k + 1, …, k + len(new) − 1`` keep step ``k``'s flag (``certain``) when
    ``r̄1`` after them is ``new`` (step ``k``'s is known): the first that does not ends them."""
    known = r1[max(0, k + 1 - back): k + 1]
    both = np.concatenate([np.full(back - len(known), known[0]), known, new])
    worst = np.lib.stride_tricks.sliding_window_view(both, back + 1).max(axis=1)[: len(new) - 1]
    e = e2[k + 1: k + len(new)]
    radius = _radius(worst, e, tracked)
    flipped = np.flatnonzero((depth[k + 1: k + len(new)] >= radius) != certain)
    return int(flipped[0]) + 1 if flipped.size else len(new)


def _uncertain_start(hold, r1: float, window: float, after_certain: bool) -> float:
    """The bound (m) the growth law starts from on a step without certain GPS, at which ‖e1‖ ≤
    ``r1`` and ≤ ``window`` over the control period before it: the norm argument's ``max(r1, R)``
    or the component law's (designer.prove.components), whichever is smaller."""
    best = max(r1, hold.floor)
    law = hold.components
    if law is not None and law.entry <= hold.floor:
        best = min(best, law.entering(window) if after_certain else max(r1, law.entry))
    return best


def _grown_step(start: float, scale: float, power: float, up: float, push: float) -> float:
    """√(2V) (m) of the bound V one step of the growth law after ``√(2V) = start`` (m), on floats:
    +inf past the largest float, as numpy reads it."""
    try:
        V1 = ((scale * (0.5 * start**2)) ** power * up + push) ** (1.0 / power) / scale
    except OverflowError:
        return math.inf
    return math.sqrt(2.0 * max(V1, 0.0))


def _least_start(hold) -> float:
    """The constant ``c`` with ``_uncertain_start(hold, r1, ·, False) = max(r1, c)``, m."""
    law = hold.components
    return law.entry if law is not None and law.entry <= hold.floor else hold.floor


def held_radii(hold, rates, t: np.ndarray, depth: np.ndarray, e2: np.ndarray, back: int, r1_0: float,
               tracked: bool) -> tuple[np.ndarray, np.ndarray]:
    """The certificate's bound ``r̄1`` (m) at every grid time and whether each step is with GPS.

    Parameters
    ----------
    hold : designer.prove.certificate.Hold, the hold's terms (floor, rate, period, component law)
    rates : designer.planning.dwell.Rates, the growth law (grow, push, carried, level)
    t : ndarray, shape (k + 1,), s, the uniform grid
    depth : ndarray, shape (k,), m, the least depth of the reference in ``X_a`` over each step and
        the control period before it (negative outside)
    e2 : ndarray, shape (k + 1,), m, the bound on ‖e2‖ over the same windows
    back : int, grid points of one control period
    r1_0 : float, m, ``r̄1(0)``
    tracked : bool, the error radius is ``r̄1 + e2`` (else ``2√((r̄1² + e2²)/2)``)

    Returns
    -------
    (r1 shape (k + 1,), with_gps shape (k,) bool)
    """
    steps = len(depth)
    h = float(t[1] - t[0])
    down = math.exp(-hold.rate * h)
    up, push = math.exp(rates.grow * h), rates.push * h * expm1_ratio(rates.grow * h)
    scale, power = rates.scale, rates.power
    c = _least_start(hold)
    jumps = up >= 1.0 and push >= 0.0 and math.isfinite(c)
    below = np.flatnonzero(depth < 0.0)  # where the stretch of depth that is not negative holding step k ends
    outside = np.append(below, steps)[np.searchsorted(below, np.arange(steps))]
    decay = hold.rate * h
    chunk = max(1, min(CHUNK, int(CHUNK_DECAY / decay))) if decay > 0.0 else CHUNK
    # Arrays, not lists: at 5·10⁶ steps a list of floats costs 30 bytes a step more.
    r1 = np.empty(steps + 1)
    r1[0] = r1_0
    with_gps = np.zeros(steps, bool)
    stretch = None  # (bound at the first sample, that sample's time) of the current certain stretch
    k = 0
    while k < steps:
        worst, e = float(r1[max(0, k - back): k + 1].max()), float(e2[k])
        radius = float(_radius(worst, e, tracked))
        if depth[k] >= radius:
            if stretch is None:
                stretch = (worst, math.floor(float(t[k]) / hold.period + 1e-9) * hold.period)
            taken = _certain_run(hold, k, r1, t, depth, e2, back, tracked, stretch, down, min(chunk, int(outside[k]) - k))
            with_gps[k: k + taken] = True
            k += taken
            continue
        if jumps and stretch is None:
            k += _uncertain_run(k, r1, depth, e2, back, tracked, max(c, float(r1[k])), (scale, power, up, push),
                                min(CHUNK, steps - k))
            continue
        start = _uncertain_start(hold, float(r1[k]), worst, stretch is not None)
        r1[k + 1] = max(_grown_step(start, scale, power, up, push), start)
        stretch = None
        k += 1
    return r1, with_gps
