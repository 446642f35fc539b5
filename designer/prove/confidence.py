"""A stated confidence in a Monte Carlo: how large the failure probability may still be.

After ``k`` failures in ``n`` independent runs, the one-sided Clopper–Pearson upper bound at
confidence ``c`` is the ``p`` with ``P(Bin(n, p) ≤ k) = 1 − c``, i.e. the ``c`` quantile of
``Beta(k + 1, n − k)`` (Clopper & Pearson 1934); for ``k = 0`` it is ``1 − (1 − c)^{1/n}``, about
``3/n`` at 95 % (0 of 10⁶ gives 3.0·10⁻⁶). The bound is on the probability that a run of the
sampled disturbance process fails; it says nothing of disturbances the process does not draw, so a
certified design is certified by its certificate, not by the sample.
"""

from __future__ import annotations

import math
from argparse import ArgumentTypeError

#: The default confidence of ``designer validate --confidence``.
CONFIDENCE = 0.95


def upper_bound(failures: int, runs: int, confidence: float = CONFIDENCE) -> float:
    """The one-sided Clopper–Pearson upper bound on the failure probability.

    failures : int, k ≥ 0 runs that failed
    runs : int, n ≥ 1 runs
    confidence : float in (0, 1)

    Returns
    -------
    float in (0, 1], the bound (1 when every run failed)
    """
    if not (isinstance(confidence, float | int) and 0.0 < confidence < 1.0):
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")
    if not 0 <= failures <= runs or runs < 1:
        raise ValueError(f"need 0 ≤ failures ≤ runs and runs ≥ 1, got {failures} of {runs}")
    if failures == runs:
        return 1.0
    from scipy.stats import beta  # here: the command line imports this module for probability()

    return float(beta.ppf(confidence, failures + 1, runs - failures))


def runs_needed(target: float, confidence: float = CONFIDENCE) -> int:
    """The fewest failure-free runs whose bound is below ``target`` (``1 − (1−c)^{1/n} < P``)."""
    if not (isinstance(target, float | int) and 0.0 < target < 1.0):
        raise ValueError(f"target must lie in (0, 1), got {target!r}")
    n = max(1, math.ceil(math.log1p(-confidence) / math.log1p(-target)))
    while upper_bound(0, n, confidence) >= target:  # the closed form's rounding, at most a step or two
        n += 1
    return n


def probability(text: str) -> float:
    """A probability in the open interval (0, 1), read from the command line (the argparse
    ``type`` of ``--confidence`` and ``--target``: 0, 1, nan and words are refused, exit code 2)."""
    try:
        value = float(text)
    except ValueError:
        raise ArgumentTypeError(f"must be a probability in (0, 1), got {text!r}") from None
    if not 0.0 < value < 1.0:  # nan fails this too
        raise ArgumentTypeError(f"must lie in (0, 1), got {text}")
    return value
