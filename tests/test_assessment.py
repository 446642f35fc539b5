"""The assessment (designer/prove/assessment.py): a design's certificate and exit levels, each equal
to a fresh computation, made once below the pipeline that names them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from designer import pipeline
from designer.planning.heuristic import heuristic_design
from designer.prove.assessment import Assessment, assess
from designer.prove.certificate import Certificate, certify
from designer.prove.validation import exit_levels
from factories import mission


def test_an_assessment_holds_a_fresh_certificate_and_exit_levels():
    m = mission()
    d = heuristic_design(m)
    bare = assess(m, d)  # the heuristic claims no certified accounting: no certificate unless asked
    assert isinstance(bare, Assessment) and bare.certificate is None and bare.exit_levels == (m.V_l,) * d.cycles
    with pytest.raises(ValueError, match="certify_any=True"):
        bare.certified_margin
    full = assess(m, d, certify_any=True)
    fresh = certify(m, d)
    np.testing.assert_array_equal(full.certificate.V_bar, fresh.V_bar)
    assert full.certified_margin == fresh.margin and list(full.exit_levels) == exit_levels(m, d, fresh)


def test_the_pipeline_names_the_same_assessment():
    assert pipeline.assess is assess and pipeline.Assessment is Assessment


def _certificate(margin):
    t = np.array([0.0, 1.0])
    return Certificate(t, np.array([0.1, 0.1]), np.array([True]), margin)


@pytest.mark.parametrize("certified, margin, claims", [(True, 0.05, True), (True, 0.0, True), (True, -1e-9, False),
                                                       (False, 0.05, False), (False, -0.05, False)])
def test_only_a_certified_design_with_a_margin_claims_its_certificate(certified, margin, claims):
    # The runs of a design are judged against its certificate only when the design was made under
    # the certified accounting and the certificate proves the bound (V_u − max V̄ ≥ 0).
    m = mission()
    d = dataclasses.replace(heuristic_design(m), certified=certified)
    cert = _certificate(margin)
    assert (Assessment(m, d, cert, ()).claim is cert) == claims
    assert Assessment(m, d, None, ()).claim is None


def test_a_certified_design_is_assessed_with_its_certificate_unasked():
    m = mission()
    d = dataclasses.replace(heuristic_design(m), certified=True)
    own = assess(m, d)
    np.testing.assert_array_equal(own.certificate.V_bar, certify(m, d).V_bar)
    assert own.certified_margin == certify(m, d).margin
