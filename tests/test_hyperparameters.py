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


@pytest.mark.parametrize("field", ["length_scale", "signal_variance", "noise_variance"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_a_prior_refuses_a_value_not_positive_and_finite_naming_it(field, value):
    from designer.mapping.hyperparameters import Prior

    good = {"length_scale": 1.0, "signal_variance": 4.0, "noise_variance": 0.01}
    with pytest.raises(ValueError, match=f"Prior.{field} must be finite and > 0"):
        Prior(**{**good, field: value})


def test_a_prior_is_the_hyperparameters_of_its_square_roots():
    from designer.mapping.hyperparameters import Hyperparameters, Prior

    assert Prior(1.5, 4.0, 0.0025).as_hyperparameters() == Hyperparameters(2.0, 1.5, 0.05)
