"""designer's limits (designer/mission/limits.py): every range of LIMITS is enforced on its key and stated
in the README, memory is refused before it is taken, and a mission name is one safe folder name."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from designer.mission.errors import MissionError
from designer.mission.limits import LIMITS, MAX_NAME, MEMORY_BUDGET, check_memory, folder_name
from designer.mission.model import parse_mission
from designer.mission.section import Section
from factories import ROOT, paper_dict, with_overrides

LAWNMOWER = ROOT / "problems" / "lawnmower_field.yaml"
#: The one a mission must hold for its key to be read at all (the paper has no lawn mower and fits its map).
NEEDS = {"path.spacing": LAWNMOWER, "bounds.max_position_error": "no V_u",
         **{f"map.hyperparameters.{k}": "fixed" for k in ("amplitude", "length_scale", "noise")},
         **{f"map.prior.{k}": "prior" for k in ("length_scale", "signal_variance", "noise_variance")},
         "vehicle.velocity_lag": "lagged", "vehicle.a_max": "lagged"}


def _base(key: str) -> dict:
    need = NEEDS.get(key)
    if need == "fixed":
        return with_overrides(paper_dict(), {"map.hyperparameters": {"amplitude": 1.0, "length_scale": 1.0, "noise": 0.1}})
    if need == "prior":
        return with_overrides(paper_dict(), {"map.prior": {"length_scale": 1.0, "signal_variance": 1.0, "noise_variance": 0.01}})
    if need == "lagged":
        return with_overrides(paper_dict(), {"vehicle": {"velocity_lag": 0.05, "a_max": 100.0}})
    if need == "no V_u":  # max_position_error stands for V_u
        return with_overrides(paper_dict(), {"bounds.V_u": ...})
    return yaml.safe_load(need.read_text()) if need else paper_dict()


@pytest.mark.parametrize("key", sorted(LIMITS))
def test_every_limit_is_enforced_on_its_key_with_its_range(key):
    lo, hi = LIMITS[key]
    value = 2 * hi + 1  # an integer key stays an integer
    with pytest.raises(MissionError) as info:
        parse_mission(with_overrides(_base(key), {key: value}), source="x.yaml")
    assert str(info.value) == f"x.yaml: {key}: must lie in [{lo:g}, {hi:g}] (designer's limits), got {value:g}"
    # ... and both ends of the range are allowed.
    head, short = key.rsplit(".", 1)
    for end in (lo, hi):
        reader = Section({short: end}, head, "x.yaml")
        assert (reader.integer(short) if isinstance(end, int) else reader.number(short)) == end


def test_memory_beyond_the_budget_is_refused_with_the_figure():
    check_memory("x.yaml", "the map", MEMORY_BUDGET, "use a coarser map.grid")  # the budget itself is allowed
    with pytest.raises(MissionError) as info:
        check_memory("x.yaml", "the map", 1.5 * MEMORY_BUDGET, "use a coarser map.grid")
    assert str(info.value) == "x.yaml: the map needs 6.0 GiB (designer allows 4 GiB): use a coarser map.grid"


@pytest.mark.parametrize("name, problem", [
    ("paper", None), ("a b", None), ("x" * MAX_NAME, None),
    ("", "must be a non-empty string"), (3, "must be a non-empty string"),
    ("x" * (MAX_NAME + 1), f"must be at most {MAX_NAME} characters (it names the results folder), got {MAX_NAME + 1}"),
    ("..", "names the results folder: must not start with '.', nor start or end with a space or end with '.', got '..'"),
    ("a/b", "names the results folder: must not hold / \\ : * ? \" < > | or control characters, got 'a/b'"),
])
def test_folder_name_says_what_is_wrong(name, problem):
    assert folder_name(name) == problem


@given(st.text(max_size=120))
def test_an_accepted_name_is_one_folder_inside_results(name):
    if folder_name(name) is None:
        path = Path("results") / name
        assert path.parent == Path("results") and path.name == name
        assert os.path.normpath(path) == str(path) and name not in (".", "..")


def test_the_readme_states_every_limit():
    text = (ROOT / "README.md").read_text()
    rows = text[text.index("### Limits"):].split("\n\n")[2].splitlines()[2:]
    numbers = lambda cell: {float(x) for x in re.findall(r"-?\d+(?:\.\d*)?(?:e[-+]?\d+)?", cell)}  # noqa: E731
    for key, (lo, hi) in LIMITS.items():
        head, short = key.rsplit(".", 1)
        cells = next(c for c in (r.split("|") for r in rows)
                     if f"`{key}`" in c[1] or (f"`{head}." in c[1] and f"`.{short}`" in c[1]))
        _, keys, least, most, _ = cells
        row = "|".join(cells)
        assert lo in numbers(least) and hi in numbers(most), (key, row)


def test_work_is_estimated_from_the_work_table_and_refused_beyond_it():
    from designer.mission.limits import WORK, campaign_work, check_work

    run = WORK["run"]
    assert check_work("m.yaml", "run", run.most, "x") == pytest.approx(run.most / run.per_second)
    with pytest.raises(MissionError, match=r"^m\.yaml: 2 × 3 = 5\.1e\+06 plant steps, about .* on one core "
                                           r"\(designer allows 5e\+06\): raise simulation.dt"):
        check_work("m.yaml", "run", run.most + 1e5, "2 × 3")
    seconds = campaign_work("m.yaml", 10, 1000, budget=20)
    assert seconds == pytest.approx(10_000 / WORK["campaign"].per_second + 20_000 / WORK["falsify"].per_second)
    with pytest.raises(MissionError, match="lower --budget"):
        campaign_work("m.yaml", 1, 1000, budget=10**7)
    with pytest.raises(MissionError, match="inf rows"):  # an integer past any float is still refused
        check_work("", "sweep", 10**400, "C(1e+300, 2) points")


def test_the_readme_states_the_work_table():
    from designer.mission.limits import WORK

    text = (ROOT / "README.md").read_text()
    for kind, work in WORK.items():
        assert f"| {kind} | {work.unit} | {work.most:.3g} |" in text, kind


def test_validate_admits_a_million_runs_of_the_papers_design_and_refuses_ten_million():
    # The batched loop's work (issue 25): 10⁶ seeds and the two worst cases of paper.yaml's design
    # (6751 plant steps) are admitted with their estimate; 10⁷ are refused with it.
    from designer.mission.limits import WORK, campaign_work

    seconds = campaign_work("paper.yaml", 1_000_002, 6751, kind="validate")
    assert seconds == pytest.approx(1_000_002 * 6751 / WORK["validate"].per_second)
    with pytest.raises(MissionError, match=r"10000002 runs × 6751 plant steps = 6\.75e\+10 run-steps .*lower --seeds"):
        campaign_work("paper.yaml", 10_000_002, 6751, kind="validate")
    with pytest.raises(MissionError, match="designer allows 2e"):  # the per-run loop's campaigns keep their limit
        campaign_work("paper.yaml", 1_000_002, 6751)


def test_the_optimisers_solves_are_counted_as_its_search_makes_them():
    # A pinned count: its starts; a search up to N: three counts per doubling of [1, N], four
    # neighbours, two solves a count, four re-solves for the hold (by hand for 1000: ⌈log₂⌉ = 10).
    from designer.mission.limits import PINNED_SOLVES, design_solves

    assert design_solves(12345, pinned=True) == PINNED_SOLVES == 8
    assert design_solves(1000, pinned=False) == 2 * (3 * 10 + 4) + 4 == 72
    assert design_solves(1024, pinned=False) == 72 and design_solves(1025, pinned=False) == 78
    assert design_solves(1, pinned=False) == design_solves(2, pinned=False) == 2 * (3 + 4) + 4


def test_a_1000_cycle_search_is_admitted_and_a_pinned_100000_cycles_refused():
    # The cycle search of a 1000 m perimeter loop (design.max_cycles at its most, 1000) is admitted
    # with its estimate: 72 solves × 1000 cycles at the table's speed; 10⁵ pinned cycles need
    # 10⁵ × 0.5 MiB = 48.8 GiB and are refused with the key to change.
    from designer.mission.limits import NLP_BYTES_PER_CYCLE, WORK, design_work

    assert design_work("loop.yaml", 1000, pinned=False) == pytest.approx(72_000 / WORK["design"].per_second)
    assert 1000 * NLP_BYTES_PER_CYCLE <= MEMORY_BUDGET  # the most the search may try fits
    with pytest.raises(MissionError, match=r"^loop\.yaml: design\.cycles 100000: an NLP of 100000 cycles × 13 variables "
                                           r"needs 48\.8 GiB \(designer allows 4 GiB\): lower design\.cycles$"):
        design_work("loop.yaml", 100_000, pinned=True)
    with pytest.raises(MissionError, match=r"design\.max_cycles 5000: .* lower design\.max_cycles$"):
        design_work("loop.yaml", 5000, pinned=False)


def test_the_optimisers_work_beyond_the_table_is_refused_with_the_key():
    from designer.mission.limits import WORK, check_work

    most = WORK["design"].most
    with pytest.raises(MissionError, match=r"= 2\.01e\+05 cycle-solves .* \(designer allows 2e\+05\): lower design\.cycles$"):
        check_work("m.yaml", "design", most + 1000, "x", "lower design.cycles")
    assert check_work("m.yaml", "design", most, "x") == pytest.approx(most / WORK["design"].per_second)
