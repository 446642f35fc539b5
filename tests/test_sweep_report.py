"""The sweep's report (designer.campaign.sweep_report): the fastest point per design, its Markdown summary and
the weight simplex's coordinates, checked on hand-made rows."""

from __future__ import annotations

import math
import re

import numpy as np

from designer.campaign.sweep import Sweep, make_spec
from designer.campaign.sweep_report import best, markdown, ternary
from designer.cluster import Losses
from factories import mission


def _row(point: int, design: str, v_max: float, feasible: bool, time: float = math.nan, speed: float = 1.0, **kw) -> dict:
    return {"point": point, "design": design, "design.v_max": v_max, "feasible": feasible, "reason": kw.pop("reason", ""),
            "mission_time": time, "peak_speed": speed, "cycles": 2, "validation_passed": True, **kw}


def _sweep(rows) -> Sweep:
    return Sweep(make_spec(["design.v_max=4,6,8"], design="both"), tuple(rows), len(rows), Losses(0, 0))


def test_best_is_the_fastest_feasible_row_then_the_slower_peak_then_the_first_point():
    rows = [_row(0, "heuristic", 4.0, False, reason="too slow"), _row(1, "heuristic", 6.0, True, 9.0, 5.0),
            _row(2, "heuristic", 8.0, True, 9.0 + 1e-12, 4.0), _row(0, "optimised", 4.0, True, 7.0),
            _row(1, "optimised", 6.0, True, 6.0), _row(2, "optimised", 8.0, True, 6.0)]
    sweep = _sweep(rows)
    assert best(sweep, "heuristic") is rows[2]  # as fast to 1 ns, a lower peak speed
    assert best(sweep, "optimised") is rows[4]  # a tie: the earlier point
    assert best(_sweep(rows[:1]), "heuristic") is None


def test_markdown_names_the_fastest_point_and_shortens_repeated_reasons():
    rows = [_row(0, "heuristic", 4.0, False, reason="cycle 1 too long; cycle 2 too long; cycle 3 too long"),
            _row(0, "optimised", 4.0, True, 6.25)]
    text = markdown(mission(), _sweep(rows))
    assert "| optimised | 4 | 6.250 | 2 | yes |" in text
    assert "| heuristic | — | infeasible everywhere | — | — |" in text
    assert "heuristic: cycle 1 too long; and 2 more alike (all in sweep.csv)" in text
    assert "rows: 2: 1 feasible, 1 infeasible, 0 not computed" in text


def test_ternary_puts_the_corners_and_the_centre_where_the_docstring_says():
    np.testing.assert_allclose(ternary(np.eye(3)), [[0.0, 0.0], [1.0, 0.0], [0.5, math.sqrt(3) / 2]], atol=1e-15)
    np.testing.assert_allclose(ternary([1 / 3, 1 / 3, 1 / 3])[0], [0.5, math.sqrt(3) / 6])  # the centroid
    # a point on the edge w2 = 0 lies on the base, at the fraction w1 of the way
    np.testing.assert_allclose(ternary([0.3, 0.7, 0.0])[0], [0.7, 0.0])


def test_markdown_shows_user_strings_as_text_never_as_markup():
    from designer.mission.model import parse_mission
    from factories import paper_dict

    inject = "<script>alert(1)</script> | # h [x](javascript:alert(1)) **b** `c`"
    m = parse_mission(paper_dict(), source=f"problems/{inject}.yaml", name="paper <img src=x onerror=alert(1)> | [y](javascript:z)")
    rows = [_row(0, "heuristic", inject, False, reason=f"error: design.v_max: must be a number, got {inject!r}"),
            _row(0, "optimised", inject, True, 6.25, failed_checks=inject)]
    text = markdown(m, _sweep(rows))
    for raw in ("<script", "<img", "**b**", "`c`"):
        assert raw not in text, raw
    assert not re.search(r"(?<!\\)\]\(", text)  # no link
    assert len([line for line in text.splitlines() if line.startswith("# ")]) == 1
    tables = [block.splitlines() for block in text.split("\n\n") if block.startswith("|")]
    assert tables and all(len({len(re.findall(r"(?<!\\)\|", line)) for line in table}) == 1 for table in tables)
    assert "&lt;script&gt;alert(1)&lt;/script&gt; \\| \\# h" not in text  # mid-line: the # needs no escape
    assert "&lt;script&gt;alert(1)&lt;/script&gt; \\| # h \\[x\\](javascript:alert(1)) \\*\\*b\\*\\* \\`c\\`" in text


def test_time_figure_names_the_unit_and_no_design_that_was_never_feasible():
    from designer.campaign.sweep_report import time_figure

    rows = [_row(i, "heuristic", v, False, reason="too slow") for i, v in enumerate((4.0, 6.0, 8.0))] + \
           [_row(i, "optimised", v, True, 9.0 - i) for i, v in enumerate((4.0, 6.0, 8.0))]
    (ax,) = np.ravel(time_figure(_sweep(rows)))
    assert ax.get_xlabel() == "design.v_max (m/s)"
    labels = ax.get_legend_handles_labels()[1]
    assert "optimised" in labels and "heuristic infeasible" in labels and "heuristic" not in labels
