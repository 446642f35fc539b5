"""Data sets and checks shared by the tests of the GP modules (gp, kernels, likelihood, sor, nigp)."""

from __future__ import annotations

import numpy as np

from factories import paper_field


def circle_data(m: int, seed: int, noise: float = 0.05, jitter: float = 0.1):
    """m noisy samples of the paper's field along the radius-2 circle (inputs jittered off it), in path order."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0.0, 2 * np.pi, m))  # ordered along the path
    X = 2.0 * np.c_[np.cos(t), np.sin(t)] + jitter * rng.standard_normal((m, 2))
    y = paper_field(X) + noise * rng.standard_normal(m)
    return X, y


def random_data(m: int, p: int, seed: int):
    """m samples of sum(sin(x)) + 1.5 plus noise at uniform inputs in [-3, 3]^p."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-3.0, 3.0, (m, p))
    y = np.sin(X).sum(axis=1) + 0.1 * rng.standard_normal(m) + 1.5
    return X, y


def assert_rel(a, b, rtol):
    """max |a - b| <= rtol * max |b|."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(float(np.max(np.abs(b))), 1e-300)
    assert float(np.max(np.abs(a - b))) <= rtol * scale, (a, b)
