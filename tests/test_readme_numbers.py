"""Every number the README quotes from a committed result matches that result (results/ is made by
`designer run`, `validate` and `compare` of each mission of problems/; the lead regenerates it).

Each check reads the README's text and the committed JSON, so a README left behind by a new
result, or a number typed by hand, fails here."""

from __future__ import annotations

import json
import re

import pytest

from factories import ROOT

README = (ROOT / "README.md").read_text(encoding="utf-8")
RESULTS = ROOT / "results"


def _json(mission: str, name: str) -> dict:
    return json.loads((RESULTS / mission / f"{name}.json").read_text())


def _table_after(marker: str) -> list[str]:
    """The rows of the first Markdown table after ``marker`` in the README."""
    rest = README[README.index(marker):].splitlines()[1:]
    rows = []
    for line in rest:
        if line.startswith("|"):
            rows.append(line)
        elif rows or line.strip() and not line.startswith("|"):
            if rows:
                break
    return rows


def test_the_paper_comparison_is_the_committed_compare_md():
    rows = _table_after("`designer compare problems/paper.yaml` (3 seeds; `results/paper/compare.md`):")
    committed = [line for line in (RESULTS / "paper" / "compare.md").read_text().splitlines() if line.startswith("|")]
    assert rows == committed


def test_the_quick_start_table_is_the_paper_result():
    s = _json("paper", "summary")
    d, v, mp = s["design"], s["validation"], s["map"]
    block = README[README.index("## Quick start"):README.index("## Commands")]
    assert (f"design      {d['kind']}, {d['cycles']} cycles, mission time {d['mission_time']:.3f} s, "
            f"peak speed {d['peak_speed']:.3f} m/s") in block
    assert (f"simulation  max V/V_u {v['max_V_ratio']:.3f}, {v['dwell_violations']} dwell violations, "
            f"{v['gps_flickers']} GPS flickers") in block
    models = ", ".join(f"{k} {mp[k]['nrmse']:.3f}/{mp[k]['nrmse_band']:.3f}" for k in mp if isinstance(mp[k], dict))
    assert f"map         {mp['measurements']} samples; nRMSE grid/band: {models}" in block
    assert ("validation  PASSED" if v["passed"] else "validation  FAILED") in block


def test_the_paper_speeds_quoted_beside_check_are_the_comparison():
    c = _json("paper", "compare")
    found = _paper_speeds()
    below, least, heuristic = float(found.group(1)), found.group(2), found.group(5)
    assert below < c["optimised"]["min_feasible_v_max"]  # infeasible below its least feasible speed
    assert least == f"{c['optimised']['min_feasible_v_max']:.3f}"
    assert heuristic == f"{c['heuristic']['min_feasible_v_max']:.3g}"


def _paper_speeds() -> re.Match:
    found = re.search(r"\(The optimised, certified design of the paper is infeasible at ([\d.]+) m/s \(it needs ([\d.]+) m/s,"
                      r"\s+`results/paper/compare.md`\), and at 3 m/s flies (\d+) cycles in ([\d.]+) s; the heuristic "
                      r"needs ([\d.]+) m/s\.\)", README)
    assert found, "the sentence under `designer check`'s example"
    return found


@pytest.mark.slow
def test_the_paper_at_3_m_s_flies_what_the_readme_says():
    # Not among the committed results (they fly the paper at 10 m/s): designed here, about a minute.
    import designer
    from factories import PAPER

    found = _paper_speeds()
    d = designer.design(designer.load_mission(PAPER).replace("design.v_max", 3.0))
    assert (str(d.cycles), f"{d.mission_time:.3f}") == (found.group(3), found.group(4))


MISSIONS = ["paper", "lawnmower_field", "pipeline_inspection", "urban_canyon", "underwater_thermal", "current_drift",
            "lawnmower_survey", "perimeter_loop"]


def _mission_row(mission: str) -> list[str]:
    rows = _table_after("| mission | what it models | optimised (certified, sharp bound)")
    (row,) = [r for r in rows if r.startswith(f"| `{mission}` |")]
    return [cell.strip() for cell in row.strip("|").split("|")]


@pytest.mark.parametrize("mission", MISSIONS)
def test_the_missions_table_is_the_committed_results(mission):
    _, _, optimised, paper_bound, least, heuristic, validated = _mission_row(mission)
    s, c, val = _json(mission, "summary"), _json(mission, "compare"), _json(mission, "validation")
    design = lambda e: f"{e['cycles']}, {e['mission_time']:.3f} s"  # noqa: E731
    assert s["design"]["kind"] == "optimised" and optimised == design(s["design"])
    assert optimised == design(c["optimised"])
    assert paper_bound == (design(c["optimised_paper_bound"]) if "cycles" in c["optimised_paper_bound"] else "—")
    paper_least = c["optimised_paper_bound"]["min_feasible_v_max"]
    assert least == f"{c['optimised']['min_feasible_v_max']:.3f} / {paper_least:.3f} (≤ {c['max_cycles']})"
    assert heuristic == design(c["heuristic"])
    runs = sum(case["runs"] for case in val["cases"].values())
    passed = sum(case["passed"] for case in val["cases"].values())
    worst = max(case["max_V_ratio"]["max"] for case in val["cases"].values())
    assert validated.startswith(f"{passed}/{runs} passed (worst V/V_u {worst:.3f}, "
                                f"certified margin {val['certified_margin']:.3g})")
