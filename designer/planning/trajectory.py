"""The switching trajectory ``x̄_d(t)`` built from a phase table (docs/design.md §3; paper eqs. 28–32).

Every phase is a smoother-step segment: a straight blend ``H(S(ρ), end, start)`` or, on the path,
the progress ``s + S(ρ)·δ``. ``S′`` and ``S″`` vanish at both ends, so the reference is C² at every
joint; its first and second derivatives are computed analytically.

A phase that moves at a junction (``design.junctions: free``, :attr:`Phase.moving`) is the quintic
blend of designer.planning.quintic instead: U1 and U3 as a curve from their start to their end,
U2 as the progress ``s + σ(ρ)`` with ``σ`` the scalar blend from 0 to δ. The velocity at a junction
is the speed times the path's tangent there and the acceleration the speed squared times its
curvature vector (σ″ = 0 at U2's ends), so the reference stays C² across it.
"""

from __future__ import annotations

import numpy as np

from designer.planning import quintic
from designer.planning.phases import Design


def smoother_step(rho: np.ndarray, derivative: int = 0) -> np.ndarray:
    """The smoother step S(ρ) = 6ρ⁵ − 15ρ⁴ + 10ρ³ (eq. 29) or its first or second derivative.

    rho : ndarray, any shape; values outside [0, 1] are clipped (the segment is at rest there).
    """
    return smoother_polynomial(np.clip(np.asarray(rho, float), 0.0, 1.0), derivative)


def smoother_polynomial(r, derivative: int = 0):
    """The polynomial of :func:`smoother_step` (or its derivative) without the clipping: works on
    any numeric or symbolic (CasADi) ``r``, as the optimiser writes it into its constraints."""
    if derivative == 0:
        return r**3 * (10.0 + r * (-15.0 + 6.0 * r))
    if derivative == 1:
        return 30.0 * r**2 * (1.0 - r) ** 2
    if derivative == 2:
        return 60.0 * r * (1.0 - r) * (1.0 - 2.0 * r)
    raise ValueError(f"derivative must be 0, 1 or 2, got {derivative}")


def blend(S: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """H(S, q, r) = S·q + (1 − S)·r (eq. 31): moves from r (S = 0) to q (S = 1)."""
    S = np.asarray(S, float)[..., None]
    return S * np.asarray(q, float) + (1.0 - S) * np.asarray(r, float)


def phase_index(design: Design, t: np.ndarray) -> np.ndarray:
    """Index of the phase each time of ``t`` (s, shape (k,)) falls in; times before the first phase
    or after the last are given the first or the last."""
    starts = np.array([ph.t0 for ph in design.phases])
    return np.clip(np.searchsorted(starts, np.asarray(t, float), side="right") - 1, 0, len(design.phases) - 1)


def _by_phase(design: Design, t: np.ndarray):
    """(phase index, indices of the times of ``t`` in it) for every phase holding some time:
    one stable sort of the phase indices instead of one scan of ``t`` per phase."""
    index = phase_index(design, t)
    order = np.argsort(index, kind="stable")
    ends = np.cumsum(np.bincount(index, minlength=len(design.phases)))
    for i, (lo, hi) in enumerate(zip(np.concatenate([[0], ends[:-1]]), ends)):
        if hi > lo:
            yield i, order[lo:hi]


def reference(design: Design, path, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The reference state and its time derivative at times ``t``.

    Parameters
    ----------
    design : Design, the phase table
    path : the mission's path (arc-length parametrised: ``point``, ``tangent``)
    t : ndarray, shape (k,), s; before the first phase the reference rests at its start, after the
        last at its end.

    Returns
    -------
    x_d : ndarray, shape (k, n), the reference state (positions first, then ``design.rest``)
    x_d_dot : ndarray, shape (k, n), its time derivative
    """
    t = np.atleast_1d(np.asarray(t, float))
    pos, vel = _motion(design, path, t, positions=True)
    rest = np.broadcast_to(np.asarray(design.rest, float), (t.size, len(design.rest)))
    return np.hstack([pos, rest]), np.hstack([vel, np.zeros_like(rest)])


def velocity(design: Design, path, t: np.ndarray) -> np.ndarray:
    """The reference's velocity ``ẋ̄_d`` at times ``t`` (s, shape (k,)): shape (k, p), m/s (the
    positional part of :func:`reference`'s derivative, without building the state)."""
    return _motion(design, path, np.atleast_1d(np.asarray(t, float)), positions=False)[1]


def junction_data(design: Design, path, i: int) -> tuple:
    """The boundary data (p0, m0, c0, p1, m1, c1) of phase ``i``'s quintic blend
    (designer.planning.quintic): for U2 the scalar progress (arrays of shape (1,)), m; else the
    positions, m, with velocity·T and acceleration·T² along the path at a moving junction."""
    ph = design.phases[i]
    T, zero = ph.duration, np.zeros(len(ph.start))

    def moving(speed: float, s: float) -> tuple[np.ndarray, np.ndarray]:
        if speed == 0.0:
            return zero, zero
        return T * speed * path.tangent(s), (T * speed) ** 2 * path.curvature_vector(s)

    if ph.kind == "U2":
        return (np.zeros(1), np.array([T * ph.speed_start]), np.zeros(1), np.array([ph.arc_length]),
                np.array([T * ph.speed_end]), np.zeros(1))
    if ph.kind == "U1" and i + 1 < len(design.phases):
        m1, c1 = moving(ph.speed_end, design.phases[i + 1].arc_start)
        return np.asarray(ph.start, float), zero, zero, np.asarray(ph.end, float), m1, c1
    if ph.kind == "U3" and i > 0:
        before = design.phases[i - 1]
        m0, c0 = moving(ph.speed_start, before.arc_start + before.arc_length)
        return np.asarray(ph.start, float), m0, c0, np.asarray(ph.end, float), zero, zero
    raise ValueError(f"phase {i} ({ph.kind}, cycle {ph.cycle}): only U1, U2 and U3 next to a U2 may move at a junction")


def _blend_motion(design: Design, path, i: int, rho: np.ndarray, derivatives: int) -> list[np.ndarray]:
    """Position, velocity (and acceleration with ``derivatives`` 2) of moving phase ``i`` at
    ``rho`` (clipped to [0, 1]), shapes (k, p): the quintic blend (see the module docstring)."""
    ph = design.phases[i]
    T = ph.duration
    data = junction_data(design, path, i)
    r = np.clip(rho, 0.0, 1.0)
    x = [quintic.blend(data, r, k) / T**k for k in range(derivatives + 1)]
    if ph.kind != "U2":
        return x
    sigma = ph.arc_start + x[0][:, 0]
    out = [path.point(sigma), path.tangent(sigma) * x[1]]
    if derivatives == 2:
        out.append(path.tangent(sigma) * x[2] + path.curvature_vector(sigma) * x[1] ** 2)
    return out


def _motion(design: Design, path, t: np.ndarray, positions: bool) -> tuple[np.ndarray | None, np.ndarray]:
    """Positions (when asked) and velocities of the reference at times ``t``, shapes (k, p)."""
    phases = design.phases
    p = len(phases[0].start)
    pos = np.empty((t.size, p)) if positions else None
    vel = np.empty((t.size, p))
    for i, sel in _by_phase(design, t):
        ph = phases[i]
        rho = (t[sel] - ph.t0) / ph.duration
        if ph.moving:
            x = _blend_motion(design, path, i, rho, 1)
            if positions:
                pos[sel] = x[0]
            # Outside the phase (before the first, after the last) the reference rests.
            vel[sel] = np.where(((rho < 0.0) | (rho > 1.0))[:, None], 0.0, x[1])
            continue
        S, dS = smoother_step(rho), smoother_step(rho, 1) / ph.duration
        dS = np.where((rho < 0.0) | (rho > 1.0), 0.0, dS)
        if ph.kind == "U2":
            s = ph.arc_start + S * ph.arc_length
            if positions:
                pos[sel] = path.point(s)
            vel[sel] = path.tangent(s) * (dS * ph.arc_length)[:, None]
        else:
            if positions:
                pos[sel] = blend(S, ph.end, ph.start)
            vel[sel] = dS[:, None] * np.subtract(ph.end, ph.start)
    return pos, vel


def acceleration(design: Design, path, t: np.ndarray) -> np.ndarray:
    """The second time derivative of the reference at times ``t``, analytic.

    On a straight segment ``ẍ̄_d = S″(ρ)/T² · (end − start)``; on the path, with progress
    ``σ = s + S(ρ)·δ``, ``ẍ̄_d = tangent(σ)·σ̈ + curvature_vector(σ)·σ̇²``. The reference is at rest
    before the first and after the last phase (zero acceleration there).

    Parameters
    ----------
    design : Design, the phase table
    path : the mission's path (``tangent``, ``curvature_vector``)
    t : ndarray, shape (k,), s

    Returns
    -------
    ndarray, shape (k, n), m/s² in the position components, 0 in the rest of the state
    """
    t = np.atleast_1d(np.asarray(t, float))
    phases = design.phases
    p = len(phases[0].start)
    acc = np.zeros((t.size, len(design.rest) + p))
    for i, sel in _by_phase(design, t):
        ph = phases[i]
        rho = (t[sel] - ph.t0) / ph.duration
        moving = (rho >= 0.0) & (rho <= 1.0)
        if ph.moving:
            acc[sel, :p] = np.where(moving[:, None], _blend_motion(design, path, i, rho, 2)[2], 0.0)
            continue
        dS = np.where(moving, smoother_step(rho, 1) / ph.duration, 0.0)
        ddS = np.where(moving, smoother_step(rho, 2) / ph.duration**2, 0.0)
        if ph.kind == "U2":
            s = ph.arc_start + smoother_step(rho) * ph.arc_length
            acc[sel, :p] = (path.tangent(s) * (ddS * ph.arc_length)[:, None]
                            + path.curvature_vector(s) * ((dS * ph.arc_length) ** 2)[:, None])
        else:
            acc[sel, :p] = ddS[:, None] * np.subtract(ph.end, ph.start)
    return acc
