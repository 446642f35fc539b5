"""What a certified NLP keeps for the digital loop's hold (designer.prove.certificate, docs/design.md §5).

The certificate of the digital loop adds three things to the continuous accounting: ‖e1‖'s bound
falls with GPS only down to a floor R and at the rate ℓ (:class:`~designer.planning.optimise.constraints.Decay`);
the error radius grows by the bound on ‖e2‖ and by the reference's travel over a control period
and a step (the flag is decided up to one period earlier; :class:`~designer.planning.optimise.constraints.Radius`);
and ``V̄ = ½r1² + ½‖e2‖²``. The bound on ‖e2‖ entering A depends on the reference's peak
acceleration: a priori from ``design.a_max`` when the mission bounds it, else from a design's own
reference (the search then re-solves its winner until the design keeps the allowance it was
solved with, designer.planning.optimise.search).

A lagged vehicle (designer.prove.lag) with ``design.a_max`` set: ``hold_e2`` is the hold's own bound,
the radius adds the lag's envelope in A (designer.prove.lagtrack.Envelope, decaying with r̄1 through a
stay with GPS), and ``hold_V`` keeps the uniform ``½(E + Δ)²`` (at the end of a stay in X_u the
flag may already have turned: the return's jump is not yet behind the agent).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from designer.mission.model import Mission
from designer.planning.dwell import rates
from designer.planning.optimise.constraints import Decay, Radius, decay_law
from designer.planning.phases import InfeasibleDesign
from designer.prove.certificate import error_radius, loop_constants
from designer.prove.lagtrack import envelope


@dataclass(frozen=True)
class Allowance:
    """The hold's allowance of one NLP (none for the continuous loop or an uncertified design).

    decay : how V̄ falls with GPS certain
    radius : the error radius the certified depth asks for
    e2 : float, m, the bound on ‖e2‖ kept (the ``hold_e2`` parameter)
    dwell_e2 : float, m, the bound on ‖e2‖ at the end of a stay in X_u when it differs from ``e2``
        (a lagged vehicle: ``e2`` is then the hold's own, and the radius adds the lag's envelope)
    """

    decay: Decay
    radius: Radius
    e2: float = 0.0
    dwell_e2: float | None = None

    @property
    def V(self) -> float:
        """½ e2² (of ``dwell_e2`` when set), kept below V_u (the ``hold_V`` parameter)."""
        return 0.5 * (self.e2 if self.dwell_e2 is None else self.dwell_e2) ** 2


def keeps_hold(mission: Mission) -> bool:
    """Whether ``mission``'s NLP keeps the hold's allowance: a certified design under the digital loop."""
    return mission.design.certified and mission.simulation.loop == "digital"


def e2_from_reference(mission: Mission) -> bool:
    """Whether the bound on ‖e2‖ must come from a design's reference (no a-priori ``a_max``)."""
    return keeps_hold(mission) and mission.design.a_max is None


def forms(mission: Mission) -> tuple[Decay, Radius]:
    """The decay and the error radius of ``mission``'s NLP (the continuous loop's for an
    uncertified design or the continuous loop)."""
    loop = loop_constants(mission) if keeps_hold(mission) else None
    if loop is not None and loop.too_slow:
        raise InfeasibleDesign(
            f"the digital loop at simulation.control_rate {mission.simulation.control_rate:g} Hz is too slow "
            f"for gains k1, k2 to certify a design: raise the control rate or certify the continuous loop")
    decay = decay_law(rates(mission).lambda_a, loop)
    return decay, Radius(error_radius(mission, 1.0), decay, loop, mission.simulation.dt)


def allowance(mission: Mission, e2: float | None = None) -> Allowance:
    """The allowance for ``mission`` keeping the bound ``e2`` (m) on ‖e2‖; None: the a-priori
    bound at ``design.a_max`` (with v_max), or 0 when the mission leaves acceleration free."""
    decay, radius = forms(mission)
    if radius.loop is None:
        return Allowance(decay, radius)
    d = mission.design
    if e2 is None:
        e2 = 0.0 if e2_from_reference(mission) else radius.loop.e2_bound(d.v_max, d.a_max)
    lag = radius.loop.lag
    if lag is not None and not math.isfinite(e2):  # designer.prove.lag §5: the saturation could bind
        need = lag.a_needed(d.v_max, d.a_max or 0.0, 0.0)
        raise InfeasibleDesign(
            f"vehicle.a_max {lag.a_max:g} m/s² is below the {need:.4g} m/s² the lagged vehicle may be asked for "
            f"(‖u − v‖/τ when the command jumps): raise vehicle.a_max or lower design.a_max and design.v_max")
    if lag is not None and d.a_max is not None:  # the radius follows the lag in time (designer.prove.lagtrack)
        loop = replace(radius.loop, lag=None)
        base = loop.e2_bound(d.v_max, d.a_max)
        if e2 > base:
            env = envelope(mission, lag, decay.rate, decay.floor, d.v_max, d.a_max, base)
            return Allowance(decay, replace(radius, vehicle=env), base, e2)
    return Allowance(decay, radius, e2)
