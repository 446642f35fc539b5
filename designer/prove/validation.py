"""Validation: of a design from its phase table alone, and of simulated runs (docs/design.md §5).

The design checks recompute every constraint from the phase table — the bound ``V̄`` is propagated
again in the logarithmic form of eqs. (18)–(19), speeds are measured by finite differences of the
sampled reference — and never call the code that produced the design. The run checks read only the
simulated signals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from designer.mission.model import Mission
from designer.planning.dwell import Rates, rates
from designer.planning.phases import KINDS, Design
from designer.planning.trajectory import reference
from designer.prove.certificate import Certificate, certify
from designer.simulation.loop import Run

#: A stay in one region shorter than this (s) between two stays in the other is a GPS flicker at the
#: boundary: it is counted, and the stays on either side of it are judged as one.
FLICKER = 0.02

#: Samples per phase for the finite-difference speed and region checks.
SAMPLES = 2001

_TOL = 1e-7
#: Relative tolerance of the acceleration and nominal-control checks: the NLP imposes a_max on the
#: path and u_max at sampled ρ only, so a peak between its samples may lie a little above the limit
#: (0.3 % for u_max = 6 on paper.yaml). A wrong constant (5 % and more) still fails.
SAMPLED_TOL = 1e-2


@dataclass(frozen=True)
class Check:
    """One validated claim.

    name : str
    passed : bool
    margin : float, how far inside the limit (negative when broken), in the unit of ``detail``
    detail : str, what was compared
    """

    name: str
    passed: bool
    margin: float
    detail: str

    def to_dict(self) -> dict:
        return {"name": self.name, "passed": self.passed, "margin": self.margin, "detail": self.detail}


def _check(name: str, margin: float, detail: str, scale: float = 1.0) -> Check:
    return Check(name, bool(margin >= -_TOL * scale), float(margin), detail)


# --------------------------------------------------------------------------- the design


def validate_design(mission: Mission, design: Design, certificate: Certificate | None = None) -> list[Check]:
    """Recompute every constraint of the design from its phase table.

    certificate : the design's certificate (designer.pipeline.assess), read when the design claims
        the certified accounting; computed here when not given
    """
    checks = _structure_checks(mission, design) + _dwell_checks(mission, design)
    checks += _reference_checks(mission, design) + _point_checks(mission, design)
    if design.junctions:  # only a design with moving junctions has these rows (rest tables stay as they were)
        checks += _junction_checks(mission, design)
    if design.certified:
        cert = certify(mission, design) if certificate is None else certificate
        checks.append(_check("certified", cert.margin, f"V_u − max certified bound V̄_c (max {cert.V_bar.max():.4g})"))
    return checks


def _structure_checks(mission: Mission, design: Design) -> list[Check]:
    """The phases repeat A, U1, U2, U3, follow on from x̂(0) without gaps and last a positive time."""
    phases = design.phases
    kinds_ok = len(phases) % 4 == 0 and all(ph.kind == KINDS[i % 4] and ph.cycle == i // 4 for i, ph in enumerate(phases))
    gaps_t = [abs(phases[0].t0)] + [abs(b.t0 - a.t1) for a, b in zip(phases, phases[1:])]
    gaps_x = [float(np.linalg.norm(np.subtract(phases[0].start, mission.x_hat0[: mission.p])))]
    gaps_x += [float(np.linalg.norm(np.subtract(b.start, a.end))) for a, b in zip(phases, phases[1:])]
    return [
        Check("cycle_structure", kinds_ok, 0.0, "phases repeat A, U1, U2, U3 with cycle numbers 0, 1, …"),
        _check("continuity", -max(max(gaps_t), max(gaps_x)), "largest gap in time (s) or position (m) between phases, starting at x̂(0)"),
        _check("durations_positive", min(ph.duration for ph in phases), "shortest phase, s"),
    ]


def _dwell_checks(mission: Mission, design: Design) -> list[Check]:
    """The bound V̄ carried from V(0) through the table, in the logarithmic form of (18)–(19)."""
    r = rates(mission)
    phases = design.phases
    V = mission.V0
    # The level V̄ must reach before A ends: V_l, unless the mission frees it (then (19), from the
    # actual V̄, is the whole constraint and any level up to V_u will do).
    level = mission.V_u if mission.design.exit_level == "free" else mission.V_l
    dwell_a, dwell_u, table = [], [], []
    for ph in phases:
        table.append(abs(ph.V_start - V) / max(V, 1e-300))
        if ph.kind == "A":
            dwell_a.append(ph.duration - r.dt_a_min(V, level))  # eq. (18)
            V = r.decay(V, ph.duration)
        else:
            if ph.kind == "U1":
                group = [q for q in phases if q.cycle == ph.cycle and q.kind != "A"]
                allowed = r.dt_u_max(V)  # eq. (19), under the mission's growth bound
                dwell_u.append(allowed - sum(q.duration for q in group))
            V = r.growth(V, ph.duration)
        table.append(abs(ph.V_end - V) / max(V, 1e-300))
    return [
        _check("dwell_a", min(dwell_a), f"least Δt_a − (1/λ_a) ln(max(V̄/{'V_u' if level == mission.V_u else 'V_l'}, 1)), s (eq. 18)"),
        _check("dwell_u", min(dwell_u), f"least Δt_u,max(V̄) − Δt_u, s (eq. 19, {r.bound} bound)"),
        _check("V_bar_table", -max(table), "largest relative difference of the table's V̄ from the recomputed one", 10.0),
    ]


def _reference_checks(mission: Mission, design: Design) -> list[Check]:
    """Speeds, accelerations (second differences) and the nominal control ẋ̄_d − A x̄_d (central
    differences) of the sampled reference, and where each segment lies."""
    peak, peak_a, peak_u, inside_a, outside_a = 0.0, 0.0, 0.0, [], []
    A = np.array(mission.A, float)
    for ph in design.phases:
        t = np.linspace(ph.t0, ph.t1, SAMPLES)
        full = reference(design, mission.path, t)[0]
        pos, h = full[:, : mission.p], t[1] - t[0]
        peak = max(peak, float(np.max(np.linalg.norm(np.diff(pos, axis=0), axis=1)) / h))
        peak_a = max(peak_a, float(np.max(np.linalg.norm(pos[2:] - 2.0 * pos[1:-1] + pos[:-2], axis=1))) / h**2)
        velocity = np.zeros_like(full[1:-1])
        velocity[:, : mission.p] = (pos[2:] - pos[:-2]) / (2.0 * h)
        peak_u = max(peak_u, float(np.max(np.linalg.norm(velocity - full[1:-1] @ A.T, axis=1))))
        sd = mission.gps.signed_distance(pos)
        if ph.kind == "A":
            inside_a.append(-float(np.max(sd)))
        elif ph.kind in ("U1", "U2"):
            outside_a.append(float(np.min(sd)))
    checks = [_check("v_max", mission.design.v_max - peak, f"v_max − peak speed by finite differences (peak {peak:.4g} m/s)")]
    for name, limit, value, unit in (("a_max", mission.design.a_max, peak_a, "m/s²"), ("u_max", mission.design.u_max, peak_u, "")):
        if limit is not None:
            checks.append(_check(name, limit - value, f"{name} − peak by finite differences (peak {value:.4g}{' ' + unit if unit else ''})", limit * SAMPLED_TOL / _TOL))
    checks.append(_check("A_in_X_a", min(inside_a), "least depth of segments A inside X_a, m"))
    checks.append(_check("U1_U2_in_X_u", min(outside_a), "least distance of segments U1, U2 outside X_a, m"))
    return checks


#: Relative tolerance of the velocity jump at a junction, of v_max: the one-sided differences
#: (second order, step T/SAMPLES) err by about the jerk times the step squared; a real jump (the
#: corner of a velocity, of order the junction speed) is many times larger.
JUMP_TOL = 1e-3


def _junction_checks(mission: Mission, design: Design) -> list[Check]:
    """The junction speeds of the table agree (A at rest, U1 from rest, U3 to rest, each junction's
    speed the same on both sides, none negative), and the sampled reference's velocity, by
    one-sided differences on either side of every junction, does not jump."""
    phases, worst = design.phases, 0.0
    for a, b in zip(phases, phases[1:]):
        worst = max(worst, abs(a.speed_end - b.speed_start))
    for ph in phases:
        still = {"A": (ph.speed_start, ph.speed_end), "U1": (ph.speed_start,), "U3": (ph.speed_end,)}.get(ph.kind, ())
        worst = max(worst, *(abs(v) for v in still), -min(ph.speed_start, ph.speed_end), 0.0)
    jump = 0.0
    for a, b in zip(phases, phases[1:]):
        h = min(a.duration, b.duration) / SAMPLES
        t = a.t1 + h * np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
        x = reference(design, mission.path, t)[0][:, : mission.p]
        left = (3.0 * x[2] - 4.0 * x[1] + x[0]) / (2.0 * h)
        right = (-3.0 * x[2] + 4.0 * x[3] - x[4]) / (2.0 * h)
        jump = max(jump, float(np.linalg.norm(right - left)))
    v_max = mission.design.v_max
    return [_check("junction_speeds", -worst, "largest disagreement of the table's junction speeds (U1 from rest, U3 to "
                   "rest, A at rest, equal on both sides of a junction, ≥ 0), m/s"),
            _check("velocity_continuity", -jump, f"largest jump of the reference's velocity at a junction by one-sided "
                   f"differences, m/s (tolerance {JUMP_TOL:g}·v_max)", v_max * JUMP_TOL / _TOL)]


def _point_checks(mission: Mission, design: Design) -> list[Check]:
    """Exits on ∂X_a, cushions deep enough, U2 on its arc of the path, the whole path covered."""
    phases = design.phases
    exits = [ph.end for ph in phases if ph.kind == "A"]
    checks = [_check("exit_on_boundary", -float(np.max(np.abs(mission.gps.signed_distance(np.array(exits))))), "largest distance of an exit point from ∂X_a, m")]
    cushions = np.array([ph.end for ph in phases if ph.kind == "U3"])
    depth = float(np.min(-mission.gps.signed_distance(cushions)))
    need = 2.0 * math.sqrt(mission.V_u)
    checks.append(_check("cushion_depth", depth - need, f"least cushion depth − 2√V_u = {need:.4g} m"))

    on_path = []
    for ph in phases:
        if ph.kind == "U2":
            ends = mission.path.point(np.array([ph.arc_start, ph.arc_start + ph.arc_length]))
            on_path.append(float(np.max(np.linalg.norm(ends - np.array([ph.start, ph.end]), axis=1))))
    checks.append(_check("U2_on_path", -max(on_path), "largest distance of a U2 end from its arc's ends on the path, m"))
    coverage = design.path_coverage(mission.path.length, mission.path.closed)
    checks.append(_check("path_coverage", coverage - 1.0, "fraction of the path's length followed in U2, minus 1"))
    return checks


def exit_levels(mission: Mission, design: Design, certificate: Certificate | None = None) -> list[float]:
    """The level V̄ each cycle's stay in X_a is planned to reach before GPS may be lost.

    V_l, unless the mission frees the level. Then, for a design under the paper's accounting, the
    table's V̄ at the end of A; for a certified design, the certified bound at the last moment of
    each A at which GPS is certain: the real agent may leave X_a there (that is what the
    certificate allows), and its stay then lasts at least the certain stretch, in which the
    certified bound falls from above the real V to this level.

    certificate : the design's certificate (designer.pipeline.assess), read for a certified design
        under a free level; computed here when not given
    """
    if mission.design.exit_level != "free":
        return [mission.V_l] * design.cycles
    a_phases = [ph for ph in design.phases if ph.kind == "A"]
    if not design.certified:
        return [ph.V_end for ph in a_phases]
    cert = certify(mission, design) if certificate is None else certificate
    ends = cert.t[1:]
    levels = []
    for ph in a_phases:
        certain = np.nonzero(cert.with_gps & (ends <= ph.t1 + 1e-9) & (ends > ph.t0 + 1e-9))[0]
        levels.append(float(cert.V_bar[certain[-1] + 1]) if certain.size else ph.V_end)
    return levels


# --------------------------------------------------------------------------- the run


@dataclass(frozen=True)
class Stay:
    """A real stay in one region: ``[t0, t1)`` with V at its start."""

    with_gps: bool
    t0: float
    t1: float
    V_start: float

    @property
    def duration(self) -> float:
        return self.t1 - self.t0


def stays(t: np.ndarray, gps: np.ndarray, V: np.ndarray) -> tuple[list[Stay], int]:
    """Split one run into stays in X_a and X_u, merging across GPS flickers.

    Returns the stays and the number of flickers (stays shorter than :data:`FLICKER` s that lie
    between two stays in the other region).
    """
    change = np.nonzero(np.diff(gps.astype(np.int8)))[0] + 1
    bounds = np.concatenate([[0], change, [t.size - 1]])
    raw = [(bool(gps[a]), a, b) for a, b in zip(bounds[:-1], bounds[1:])]
    merged: list[list] = []
    flickers = 0
    for i, (flag, a, b) in enumerate(raw):
        inner = 0 < i < len(raw) - 1
        if inner and t[b] - t[a] < FLICKER and merged:
            flickers += 1
            merged[-1][2] = b  # the flicker joins the stay before it, as does the stay after it
            continue
        if merged and merged[-1][0] == flag:
            merged[-1][2] = b
        else:
            merged.append([flag, a, b])
    return [Stay(f, float(t[a]), float(t[b]), float(V[a])) for f, a, b in merged], flickers


def stay_margins(mission: Mission, periods: list[Stay], levels: list[float] | None = None,
                 covered: bool = False) -> list[dict]:
    """Each real stay against its dwell bound, recomputed from the real V at its start.

    A stay in X_u may last at most the time the mission's growth bound takes from V to V_u (eq. 19);
    the k-th stay in X_a that ends (every one but an open last one) must last at least
    (1/λ_a) ln(max(V/level_k, 1)) (eq. 18), with ``levels`` from :func:`exit_levels` (default V_l).

    covered : the design is certified (designer.prove.certificate). Its bound V̄_c never relies on
        eq. (18): it carries whatever V a stay in X_a ends with into the stay in X_u that follows. So
        a stay in X_a shorter than (18) asks — an early exit, or a brief re-entry at the boundary
        while the reference is still outside — is judged by what (18) protects: it passes when the
        stay in X_u after it keeps (19) from the V that stay really starts with. Such rows say
        ``"early": True`` and carry that stay's margin.
    """
    r: Rates = rates(mission)
    rows = []
    k = 0
    for i, s in enumerate(periods):
        if not s.with_gps:
            bound = r.dt_u_max(s.V_start)
            margin = bound - s.duration
        elif i < len(periods) - 1:
            level = levels[min(k, len(levels) - 1)] if levels else mission.V_l
            k += 1
            bound = r.dt_a_min(s.V_start, level)
            margin = s.duration - bound
        else:
            continue
        rows.append({"region": "X_a" if s.with_gps else "X_u", "t0": s.t0, "t1": s.t1, "duration": s.duration,
                     "V_start": s.V_start, "bound": bound, "margin": margin, "passed": margin >= -_TOL})
    if covered:
        for row, after in zip(rows, rows[1:]):
            if row["region"] == "X_a" and not row["passed"]:
                row.update(early=True, margin=after["margin"], passed=after["passed"])
    return rows


def validate_run(mission: Mission, run: Run, index: int = 0, levels: list[float] | None = None,
                 certificate: Certificate | None = None) -> list[Check]:
    """Check one simulated run (``index`` into the run's batch) against the dwell-time theory.

    levels : the planned exit level of each cycle (:func:`exit_levels`; default V_l)
    certificate : the certificate of a design that claims it (designer.prove.assessment.Assessment.claim);
        then stays in X_a are judged as :func:`stay_margins` says with ``covered``, and the run is
        checked against the certificate itself (:func:`certificate_checks`)
    """
    summary = run_summary(mission, run, index, levels, certificate)
    max_V, rows, flickers = summary["max_V"], summary["stays"], summary["gps_flickers"]
    checks = [_check("V_below_V_u", mission.V_u - max_V, f"V_u − max V after the first exit (max V = {max_V:.4g})")]
    for region, law in (("X_u", "least dwell bound − real stay in X_u, s"), ("X_a", "least real stay in X_a − its dwell bound, s")):
        mine = [row["margin"] for row in rows if row["region"] == region]
        extra = f", {flickers} GPS flickers" if region == "X_u" else ""
        if region == "X_a" and certificate is not None:
            extra = f", {summary['early_exits']} shorter than eq. 18 judged by the stay in X_u after them"
        checks.append(_check(f"stays_in_{region}", min(mine) if mine else 0.0, f"{law} ({len(mine)} stays{extra})"))
    if certificate is not None:
        checks += certificate_checks(mission, run, index, certificate)
    if run.x is not None:
        tol = 2.0 * math.sqrt(mission.V_u)
        samples = mission.path.samples(1000)
        dist, _ = cKDTree(run.x[index, :, : mission.p]).query(samples)
        checks.append(_check("path_covered", tol - float(dist.max()), f"2√V_u − farthest path point from the real trajectory, m (farthest {dist.max():.3g} m)"))
    return checks


#: Relative tolerance of the run's V against the certified bound V̄_c: the integrator's error (RK4,
#: and the chattering of sgn(e1) in the continuous loop) against a bound that is exact in continuous time.
CERTIFIED_RTOL = 1e-6


def certified_envelope(run: Run, certificate: Certificate) -> tuple[np.ndarray, np.ndarray]:
    """The simulated samples within the certificate's time grid (indices into ``run.t``) and, at
    each, the larger of V̄_c at the two ends of the certificate's step holding it (V̄_c is monotone
    within a step: it either decays or grows)."""
    t, ct = run.t, certificate.t
    inside = np.nonzero(t <= ct[-1] + 1e-9)[0]
    step = np.clip(np.searchsorted(ct, t[inside], side="right") - 1, 0, ct.size - 2)
    return inside, np.maximum(certificate.V_bar[step], certificate.V_bar[step + 1])


def certificate_checks(mission: Mission, run: Run, index: int, certificate: Certificate) -> list[Check]:
    """The run against what its design's certificate claims (designer.prove.certificate).

    ``V_below_certified``: ``V(t) ≤ V̄_c(t)`` at every sample of the mission (the claim the error
    bound rests on). ``gps_where_certain``: on every step the certificate counts as certainly with
    GPS, the real position is inside X_a (the lemma that lets V̄_c decay there): its margin is the
    least depth of the real position inside X_a on those steps, m.
    """
    inside, envelope = certified_envelope(run, certificate)
    V = run.V[index][inside]
    excess = V - envelope * (1.0 + CERTIFIED_RTOL)
    worst = int(np.argmax(excess))
    checks = [Check("V_below_certified", bool(excess[worst] <= 0.0), float(-excess[worst]),
                    f"least V̄_c − V over the mission (V/V̄_c at most {float(np.max(V / envelope)):.6g}, "
                    f"relative tolerance {CERTIFIED_RTOL:g})")]
    ct, certain = certificate.t, certificate.with_gps
    # A sample on the grid point between two steps belongs to both: it must be inside if either is certain.
    before = np.clip(np.searchsorted(ct, run.t[inside], side="left") - 1, 0, ct.size - 2)
    after = np.clip(np.searchsorted(ct, run.t[inside], side="right") - 1, 0, ct.size - 2)
    sure = inside[certain[before] | certain[after]]
    if run.x is not None:
        depth = -mission.gps.signed_distance(run.x[index, sure, : mission.p]) if sure.size else np.zeros(0)
        least = float(depth.min()) if depth.size else 0.0
        detail = f"least depth inside X_a of the real position on the {int(certain.sum())} steps certain of GPS, m"
        checks.append(_check("gps_where_certain", least, detail))
    else:
        out = int(np.count_nonzero(~run.gps[index][sure]))
        checks.append(Check("gps_where_certain", out == 0, -float(out), "samples outside X_a on steps certain of GPS"))
    return checks


def run_summary(mission: Mission, run: Run, index: int = 0, levels: list[float] | None = None,
                certificate: Certificate | None = None) -> dict:
    """Figures of one run that the checks are about: worst V after the first exit (over the whole
    run if it never leaves X_a), each stay against its bound (judged as :func:`stay_margins` says,
    ``covered`` when the design's ``certificate`` is given), flickers, and the largest V/V̄_c."""
    periods, flickers = stays(run.t, run.gps[index], run.V[index])
    first_exit = next((s.t0 for s in periods if not s.with_gps), 0.0)
    max_V = float(run.V[index][run.t >= first_exit].max())
    rows = stay_margins(mission, periods, levels, covered=certificate is not None)
    summary = {
        "max_V": max_V,
        "V_u": mission.V_u,
        "max_V_ratio": max_V / mission.V_u,
        "dwell_violations": sum(not row["passed"] for row in rows),
        "gps_flickers": flickers,
        "early_exits": sum(bool(row.get("early")) for row in rows),
        "stays": rows,
    }
    if certificate is not None:
        inside, envelope = certified_envelope(run, certificate)
        summary["max_V_over_certified"] = float(np.max(run.V[index][inside] / envelope))
    return summary
