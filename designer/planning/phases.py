"""The phase table: the contract between design, trajectory, validation and report.

A design — heuristic or optimised — is a sequence of phases. Each phase is one smoother-step
segment of the reference ``x̄_d``: its kind, when it starts, how long it lasts, where it starts and
ends, the arc of the path it follows (U2 only) and the bound ``V̄`` on the Lyapunov function at its
start and end; with ``design.junctions: free``, also its speeds at both ends (then a quintic blend,
designer.planning.quintic). Everything downstream reads only this table.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

#: Peak of S'(ρ) for the smoother step: the peak speed of a segment is PEAK_RATE · distance / duration.
PEAK_RATE = 15.0 / 8.0

#: Peak of |S″(ρ)|: the peak acceleration of a straight segment is PEAK_ACCEL · distance / duration².
PEAK_ACCEL = 10.0 / 3.0**0.5

#: Kinds of phase, in the order of one cycle (docs/design.md §3).
KINDS = ("A", "U1", "U2", "U3")

#: Names of the position axes, in the order of the state's position components.
AXES = "xyz"


#: Columns a design with moving junctions adds to its phase table (a rest-to-rest one has none).
JUNCTION_COLUMNS = ("speed_start_m_s", "speed_end_m_s")


def table_columns(p: int, junctions: bool = False) -> tuple[str, ...]:
    """Columns of the flat phase table (:meth:`Design.to_rows`, ``phases.csv``) for ``p``-D
    positions; with ``junctions``, also the speeds at each phase's ends (:data:`JUNCTION_COLUMNS`)."""
    points = tuple(f"{name}_{axis}_m" for name in ("start", "end") for axis in AXES[:p])
    return ("cycle", "kind", "t_start_s", "t_end_s", "duration_s", *points, "arc_start_m", "arc_length_m",
            "V_bar_start_m2", "V_bar_end_m2", "peak_speed_m_s", "with_gps", *(JUNCTION_COLUMNS if junctions else ()))


def as_point(values) -> tuple[float, ...]:
    """A position as a tuple of plain floats (phase tables are serialised as they are)."""
    return tuple(float(v) for v in np.ravel(values))


@dataclass(frozen=True)
class Phase:
    """One segment of the switching trajectory.

    kind : "A" (in X_a), "U1" (boundary → path), "U2" (along the path), "U3" (path → cushion)
    cycle : int, 0-based cycle index
    t0 : float, s, start time
    duration : float, s, > 0
    start, end : tuple of float, length p, metres, reference position at the start and end
    arc_start, arc_length : float, metres, the arc ``[s, s + δ]`` followed (U2; NaN otherwise)
    V_start, V_end : float, the bound ``V̄`` carried through the phase (eqs. 22, 24)
    speed_start, speed_end : float, m/s, the reference's speed at its start and end (0: at rest,
        the smoother step). A moving junction (``design.junctions: free``) joins U1 to U2 or U2 to
        U3 with the velocity ``speed · tangent`` of the path there and the acceleration
        ``speed² · curvature vector`` (the progress along U2 has no tangential acceleration at its
        ends); the segment is then the quintic blend of designer.planning.quintic
    speed_peak : float, m/s, the peak speed of a moving phase (dense samples of its blend, from the
        design's builder; NaN for a phase at rest at both ends, whose closed form is 15/8 · d / T)
    """

    kind: str
    cycle: int
    t0: float
    duration: float
    start: tuple[float, ...]
    end: tuple[float, ...]
    arc_start: float
    arc_length: float
    V_start: float
    V_end: float
    speed_start: float = 0.0
    speed_end: float = 0.0
    speed_peak: float = math.nan

    @property
    def moving(self) -> bool:
        """Whether the reference moves at either end (a quintic blend, not the smoother step)."""
        return self.speed_start != 0.0 or self.speed_end != 0.0

    @property
    def t1(self) -> float:
        """End time, s."""
        return self.t0 + self.duration

    @property
    def with_gps(self) -> bool:
        """Whether the design counts this phase as time with GPS."""
        return self.kind == "A"

    @property
    def distance(self) -> float:
        """Distance travelled by the reference, metres (arc length for U2, straight line otherwise)."""
        if self.kind == "U2":
            return self.arc_length
        return float(np.linalg.norm(np.subtract(self.end, self.start)))

    @property
    def peak_speed(self) -> float:
        """Peak speed of the reference on this phase, m/s (docs/design.md §3: 15/8 · distance / duration;
        a moving phase's from :attr:`speed_peak`)."""
        if self.moving:
            return self.speed_peak
        return PEAK_RATE * self.distance / self.duration

    def to_row(self) -> dict:
        """A flat dict for CSV and JSON."""
        row = asdict(self)
        if not self.moving:  # a rest-to-rest phase is written as it always was
            for key in ("speed_start", "speed_end", "speed_peak"):
                del row[key]
        row["start"], row["end"] = list(self.start), list(self.end)
        row["t1"], row["peak_speed"] = self.t1, self.peak_speed
        for key in ("arc_start", "arc_length"):
            if math.isnan(row[key]):
                row[key] = None
        return row


@dataclass(frozen=True)
class Design:
    """A switching trajectory as a phase table, with what the design knows about it.

    kind : "heuristic" or "optimised"
    phases : tuple of Phase, in time order, contiguous
    rest : tuple of float, reference for the non-position state components (held constant)
    feasible : bool, whether every constraint the designer imposes is met
    problems : tuple of str, why it is not feasible (empty when feasible)
    solver : dict or None, solver statistics (optimised designs)
    certified : bool, whether it was designed under the certified accounting (docs/design.md §5)
    """

    kind: str
    phases: tuple[Phase, ...]
    rest: tuple[float, ...]
    feasible: bool
    problems: tuple[str, ...] = ()
    solver: dict | None = None
    certified: bool = False

    @property
    def cycles(self) -> int:
        """Number of cycles (each A, U1, U2, U3)."""
        return 1 + max(p.cycle for p in self.phases)

    @property
    def mission_time(self) -> float:
        """Moment of the last return into X_a, the end of the last U3, s."""
        return self.phases[-1].t1

    @property
    def junctions(self) -> bool:
        """Whether some junction moves (``design.junctions: free`` used it)."""
        return any(p.moving for p in self.phases)

    @property
    def peak_speed(self) -> float:
        """Largest peak speed of the reference over all phases, m/s."""
        return max(p.peak_speed for p in self.phases)

    def to_rows(self) -> list[dict]:
        """The phase table as flat rows, one dict per phase, keys named with their units.

        Returns
        -------
        list of dict, each with the keys of :func:`table_columns` (``p`` the position dimension):
        ``cycle``, ``kind``; ``t_start_s``, ``t_end_s``, ``duration_s`` (s); ``start_x_m``,
        ``start_y_m`` [, ``start_z_m``] and ``end_x_m`` … (m); ``arc_start_m``, ``arc_length_m``
        (m, None off the path); ``V_bar_start_m2``, ``V_bar_end_m2`` (the planned bounds V̄ on the
        Lyapunov function, m²); ``peak_speed_m_s`` (m/s); ``with_gps`` (bool); and, when some
        junction moves (:attr:`junctions`), ``speed_start_m_s`` and ``speed_end_m_s`` (m/s).
        """
        p = len(self.phases[0].start)
        rows = []
        for ph in self.phases:
            row = {"cycle": ph.cycle, "kind": ph.kind, "t_start_s": ph.t0, "t_end_s": ph.t1, "duration_s": ph.duration}
            for name, point in (("start", ph.start), ("end", ph.end)):
                row.update({f"{name}_{axis}_m": float(v) for axis, v in zip(AXES[:p], point)})
            row["arc_start_m"] = None if math.isnan(ph.arc_start) else ph.arc_start
            row["arc_length_m"] = None if math.isnan(ph.arc_length) else ph.arc_length
            row.update({"V_bar_start_m2": ph.V_start, "V_bar_end_m2": ph.V_end, "peak_speed_m_s": ph.peak_speed,
                        "with_gps": ph.with_gps})
            if self.junctions:
                row.update({"speed_start_m_s": ph.speed_start, "speed_end_m_s": ph.speed_end})
            rows.append(row)
        return rows

    def to_dataframe(self):
        """The phase table as a ``pandas.DataFrame`` with the columns of :meth:`to_rows`.

        Raises
        ------
        ImportError
            When pandas is not installed (it is optional: :meth:`to_rows` needs nothing).
        """
        try:
            import pandas
        except ImportError:
            raise ImportError("Design.to_dataframe needs pandas (pip install pandas); Design.to_rows() does not") from None
        return pandas.DataFrame(self.to_rows(), columns=table_columns(len(self.phases[0].start), self.junctions))

    def bound(self, rates, t: np.ndarray) -> np.ndarray:
        """The planned bound V̄ at times ``t`` (s, shape (k,)): eq. (22) in A phases, eq. (24) elsewhere.

        rates : designer.planning.dwell.Rates of the mission. After the mission end the agent rests at the
            cushion, inside X_a, and the bound decays from the last phase's end value.
        """
        t = np.atleast_1d(np.asarray(t, float))
        end = self.mission_time
        starts = np.array([p.t0 for p in self.phases])
        index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.phases) - 1)
        out = np.empty(t.size)
        for i, ph in enumerate(self.phases):
            sel = index == i
            tau = np.maximum(t[sel] - ph.t0, 0.0)
            out[sel] = rates.decay(ph.V_start, tau) if ph.with_gps else rates.growth(ph.V_start, tau)
        after = t > end
        out[after] = rates.decay(self.phases[-1].V_end, t[after] - end)
        return out

    def path_coverage(self, path_length: float, closed: bool) -> float:
        """Fraction of the path length (0…1) traversed in U2 phases; arcs wrap on a closed path."""
        intervals = []
        for p in self.phases:
            if p.kind != "U2":
                continue
            a, b = p.arc_start, p.arc_start + p.arc_length
            if closed:
                shift = math.floor(a / path_length) * path_length
                a, b = a - shift, b - shift
                if b > path_length:
                    intervals += [(a, path_length), (0.0, min(b - path_length, path_length))]
                    continue
            intervals.append((max(a, 0.0), min(b, path_length)))
        covered, reach = 0.0, 0.0
        for a, b in sorted(intervals):
            a = max(a, reach)
            if b > a:
                covered += b - a
                reach = b
        return min(covered / path_length, 1.0)


class InfeasibleDesign(ValueError):
    """No design meets the mission's constraints; the message names the constraint and by how much."""
