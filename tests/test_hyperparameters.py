"""Tests of designer.mapping.hyperparameters: bad values are refused with the field named."""

from __future__ import annotations

import numpy as np
import pytest

from designer.mapping.hyperparameters import HyperparameterBounds, Hyperparameters


def test_bad_hyperparameters_name_the_field():
    with pytest.raises(ValueError, match="length_scale"):
        Hyperparameters(1.0, -1.0, 0.1)
    with pytest.raises(ValueError, match="noise"):
        Hyperparameters(1.0, 1.0, np.nan)
    assert Hyperparameters(1.0, 2.0, 0.0).as_array().tolist() == [1.0, 2.0, 0.0]  # zero noise is allowed


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(amplitude=(0.0, 1.0)), "amplitude"),
        (dict(length_scale=(2.0, 1.0)), "length_scale"),
        (dict(noise=(1e-3, np.inf)), "noise"),
        (dict(noise=(1.0, 1.0)), "noise"),
    ],
)
def test_bounds_validation_names_the_field(kwargs, name):
    with pytest.raises(ValueError, match=name):
        HyperparameterBounds(**kwargs)
