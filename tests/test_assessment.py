"""The assessment (designer/prove/assessment.py): a design's certificate and exit levels, each equal
to a fresh computation, made once below the pipeline that names them."""

from __future__ import annotations

import numpy as np
import pytest

from designer import pipeline
from designer.planning.heuristic import heuristic_design
from designer.prove.assessment import Assessment, assess
from designer.prove.certificate import certify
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
