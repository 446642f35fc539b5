"""Benchmark designer.mapping.gp against scikit-learn's GaussianProcessRegressor.

For each data set size m, samples lie near a circle of radius 2 m through a
sum-of-Gaussians field; both libraries fit a SE kernel plus white noise by
maximum marginal likelihood with 3 random restarts (same bounds, same first
start) and predict mean and std on a 50 x 50 grid over [-5, 5]^2 m. Prints a
table of wall-clock times and log marginal likelihoods; asserts nothing.

Usage::

    python bench/bench_gp.py [--sizes 500 2000 5000] [--blas-threads N] [--no-exact-large]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from threadpoolctl import threadpool_info, threadpool_limits

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from designer.mapping.gp import HyperparameterBounds, fit_gp  # noqa: E402
from designer.mapping.likelihood import initial_guess  # noqa: E402
from designer.mission.model import load_mission  # noqa: E402

PAPER_FIELD = load_mission(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "problems", "paper.yaml")).field

RESTARTS = 3


def field(P: np.ndarray) -> np.ndarray:
    """The paper's field (problems/paper.yaml) at P, shape (k, 2)."""
    return PAPER_FIELD.value(P)


def circle_data(m: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0.0, 2 * np.pi, m))  # ordered along the path
    X = 2.0 * np.c_[np.cos(t), np.sin(t)] + 0.1 * rng.standard_normal((m, 2))
    return X, field(X) + 0.05 * rng.standard_normal(m)


def grid() -> np.ndarray:
    g = np.linspace(-5.0, 5.0, 50)
    gx, gy = np.meshgrid(g, g)
    return np.c_[gx.ravel(), gy.ravel()]


def run_ours(X, y, Xs, approximation: str):
    t0 = time.perf_counter()
    gp = fit_gp(X, y, restarts=RESTARTS, approximation=approximation)
    gp.predict(Xs)
    return time.perf_counter() - t0, gp.log_marginal_likelihood_, gp.approximation_


def run_sklearn(X, y, Xs, bounds: HyperparameterBounds):
    b = bounds.as_array()
    start = initial_guess(X, y, b[:, 0], b[:, 1])  # our first start, for a like-for-like race
    kernel = ConstantKernel(start[0] ** 2, tuple(b[0] ** 2)) * RBF(start[1], tuple(b[1])) + WhiteKernel(
        start[2] ** 2, tuple(b[2] ** 2)
    )
    t0 = time.perf_counter()
    sk = GaussianProcessRegressor(kernel=kernel, n_restarts_optimizer=RESTARTS, random_state=0)
    sk.fit(X, y)
    sk.predict(Xs, return_std=True)
    return time.perf_counter() - t0, sk.log_marginal_likelihood_value_


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[500, 2000, 5000])
    parser.add_argument("--blas-threads", type=int, default=None, help="limit BLAS threads")
    parser.add_argument(
        "--no-exact-large", action="store_true", help="skip our exact path where 'auto' uses SoR"
    )
    args = parser.parse_args()

    blas = [(i["internal_api"], i["num_threads"]) for i in threadpool_info() if i["user_api"] == "blas"]
    print(f"BLAS: {blas}, limit: {args.blas_threads}, load average: {os.getloadavg()[0]:.2f}")
    Xs = grid()
    bounds = HyperparameterBounds()
    header = f"{'m':>6} {'ours':>6} {'ours s':>9} {'sklearn s':>10} {'ratio':>7} {'our LML':>13} {'sk LML':>13} {'rel diff':>9}"
    print(header)
    print("-" * len(header))
    with threadpool_limits(limits=args.blas_threads, user_api="blas"):
        for m in args.sizes:
            X, y = circle_data(m)
            t_sk, lml_sk = run_sklearn(X, y, Xs, bounds)
            runs = [run_ours(X, y, Xs, "auto")]
            if runs[0][2] == "sor" and not args.no_exact_large:
                runs.append(run_ours(X, y, Xs, "exact"))
            for t_ours, lml_ours, kind in runs:
                rel = abs(lml_ours - lml_sk) / abs(lml_sk)
                print(
                    f"{m:>6} {kind:>6} {t_ours:>9.2f} {t_sk:>10.2f} {t_ours / t_sk:>7.3f} "
                    f"{lml_ours:>13.6f} {lml_sk:>13.6f} {rel:>9.2e}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
