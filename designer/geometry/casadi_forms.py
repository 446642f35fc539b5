"""CasADi helpers of the shapes' NLP forms.

Only the shapes' ``casadi_*`` methods import this module, inside the method, so that CasADi loads
when an NLP is built and not when a mission is read.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def as_casadi(x):
    """A CasADi matrix from a symbol or numbers (a 1-D array becomes a column)."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return x
    return ca.DM(np.asarray(x, float))


def casadi_columns(x, dim: int, who: str):
    """``x`` as a CasADi matrix of ``dim`` rows (one point a column), or a ValueError naming ``who``."""
    x = as_casadi(x)
    if x.shape[0] != dim:
        raise ValueError(f"{who}: casadi_depth needs a ({dim}, k) point, got {x.shape}")
    return x


def fmin_all(terms):
    """The elementwise least of CasADi expressions of equal shape."""
    out = terms[0]
    for t in terms[1:]:
        out = ca.fmin(out, t)
    return out


def casadi_wrap(s, length: float, closed: bool):
    """Arc length ``s`` wrapped into ``[0, length)`` by ``fmod`` (closed) or clamped to ``[0, length]`` (open)."""
    s = as_casadi(s)
    if closed:
        return ca.fmod(ca.fmod(s, length) + length, length)
    return ca.fmin(ca.fmax(s, 0.0), length)
