"""The settings of a mission (designer/mission/settings.py): each tuple of words is exactly what the file's
reader accepts and what the rest of designer offers, and the settings' derived values."""

from __future__ import annotations

from dataclasses import fields

import pytest

from designer.mission.errors import MissionError
from designer.mapping.gp import HyperparameterBounds, Hyperparameters
from designer.mission.model import parse_mission
from designer.mission.settings import (
    CERTIFICATES, DESIGN_KINDS, DWELL_BOUNDS, EXIT_LEVELS, HYPERPARAMETERS, INPUT_NOISES, LOOPS, MEANS, OBJECTIVES,
    SimulationSettings,
)
from factories import paper_dict, with_overrides

#: Mission-file key → its words, and what else the key needs for every word to be valid.
WORDS = [
    ("design.kind", DESIGN_KINDS, {}), ("design.exit_level", EXIT_LEVELS, {}),
    ("design.objective", OBJECTIVES, {"design.energy_weight": 0.1}), ("design.certificate", CERTIFICATES, {}),
    ("simulation.loop", LOOPS, {}), ("map.mean", MEANS, {}), ("map.input_noise", INPUT_NOISES, {}),
    ("dwell.bound", DWELL_BOUNDS, {}),
]


#: What one word needs besides: objective: map its goal and the prior it judges designs with.
FOR_WORD = {("design.objective", "map"): {
    "design.map_objective": {"time_budget": 10.0},
    "map.prior": {"length_scale": 1.0, "signal_variance": 1.0, "noise_variance": 0.0025}}}


@pytest.mark.parametrize("key, words, extra", WORDS, ids=[w[0] for w in WORDS])
def test_the_reader_accepts_exactly_the_words(key, words, extra):
    section, short = key.split(".")
    for word in words:
        m = parse_mission(with_overrides(paper_dict(), {**extra, **FOR_WORD.get((key, word), {}), key: word}), source="x.yaml")
        assert getattr(getattr(m, section) if section != "dwell" else m, short if section != "dwell" else "dwell_bound") == word
    with pytest.raises(MissionError) as info:
        parse_mission(with_overrides(paper_dict(), {**extra, key: "bogus"}), source="x.yaml")
    assert str(info.value) == f"x.yaml: {key}: must be one of {', '.join(words)}, got 'bogus'"


def test_the_design_kinds_are_the_ones_designer_offers(capsys):
    from designer.campaign.sweep import DESIGN_CHOICES, Spec
    from designer.cli import main

    assert DESIGN_KINDS == ("heuristic", "optimised")
    assert tuple(DESIGN_CHOICES) == (*DESIGN_KINDS, "both") and DESIGN_CHOICES["both"] == DESIGN_KINDS
    assert Spec(()).designs == DESIGN_KINDS
    for command, offered in (("run", DESIGN_KINDS), ("validate", DESIGN_KINDS), ("map", DESIGN_KINDS),
                             ("sweep", (*DESIGN_KINDS, "both"))):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert f"--design {{{','.join(offered)}}}" in capsys.readouterr().out, command


def test_hyperparameters_are_the_fields_of_the_gp():
    assert HYPERPARAMETERS == ("amplitude", "length_scale", "noise")
    assert HYPERPARAMETERS == tuple(f.name for f in fields(Hyperparameters)) == tuple(f.name for f in fields(HyperparameterBounds))


def test_the_control_period_is_a_whole_number_of_steps():
    s = SimulationSettings(dt=1e-3, seed=0, settle=0.5, control_rate=250.0)
    assert s.control_period == 0.004 and s.substeps == 4
    assert SimulationSettings(dt=0.01, seed=0, settle=0.0, control_rate=1000.0).substeps == 1  # never below one
