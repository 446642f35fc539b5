"""A design with what is proven of it: its certificate and the exit level of each stay in X_a,
computed once by :func:`assess` into an :class:`Assessment`.

It sits with the proofs, below the pipeline: the pipeline, the validation campaign
(designer.simulation.montecarlo) and the falsification (designer.prove.falsify) all read it, so
that none of them has to reach up into the pipeline for it.
"""

from __future__ import annotations

from dataclasses import dataclass

from designer.mission.model import Mission
from designer.planning.phases import Design
from designer.prove import certificate
from designer.prove.validation import exit_levels


@dataclass(frozen=True)
class Assessment:
    """A mission's design with what is proven of it, computed once by :func:`assess`.

    mission : Mission; design : Design, the phase table (s, m, V̄ in m²)
    certificate : designer.prove.certificate.Certificate (the certified bound V̄_c on its time grid in s),
        or None when the design does not claim the certified accounting and none was asked for
    exit_levels : tuple of float, per cycle the level V̄ (m²) its stay in X_a is planned to reach
        (:func:`designer.prove.validation.exit_levels`)
    """

    mission: Mission
    design: Design
    certificate: certificate.Certificate | None
    exit_levels: tuple[float, ...]

    @property
    def claim(self) -> certificate.Certificate | None:
        """The certificate the design claims (its run checks judge against it), or None: a design
        without the certified accounting, or certified with a negative margin, claims none."""
        cert = self.certificate
        return cert if self.design.certified and cert is not None and cert.certified else None

    @property
    def certified_margin(self) -> float:
        """``V_u − max V̄_c`` of the certificate (m²; ≥ 0: the bound is proven)."""
        if self.certificate is None:
            raise ValueError("the design was assessed without its certificate: assess(..., certify_any=True)")
        return self.certificate.margin


def assess(mission: Mission, design: Design, *, certify_any: bool = False) -> Assessment:
    """Certify ``design`` (when it claims the certified accounting, or with ``certify_any``) and
    plan its exit levels: the one place both are computed."""
    cert = certificate.certify(mission, design) if design.certified or certify_any else None
    return Assessment(mission, design, cert, tuple(exit_levels(mission, design, cert)))
