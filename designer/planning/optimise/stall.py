"""The stall test of an IPOPT solve: stop when the objective has stopped moving.

Near its optimum IPOPT may walk for hundreds of iterations along a direction of negative
curvature, its iterates a little infeasible, the objective changing in the seventh digit (on
survey-scale certified problems: the long loops of bench/bench_nlp.py, where a solve of 117
cycles converged in 90 iterations and then walked 185 more for 6e-5 of the mission time).
:class:`Stall`, IPOPT's iteration callback, keeps the best iterate that holds every row within the
feasibility tolerance. It stops the solve once the objective has moved by less than
:data:`STALL_RTOL` (relative) over the last :data:`STALL_ITERATIONS` iterations and that best
iterate is as good within the same margin; the solve then returns that iterate. In an elastic
solve (designer.planning.optimise.solve) an iterate that also keeps the rows relaxed (its arcs
cover the path) is better than any that does not, and the test stops only on such an iterate: a
solve whose arcs fall short, however little, runs to IPOPT's own end (it may be about to cover
the path, and whether it does decides the cycle search).

A solve that finds no feasible iterate at all is given up (:attr:`Stall.hopeless`) once its
infeasibility has not fallen below :data:`HOPELESS_FACTOR` of its best over the last
:data:`HOPELESS_ITERATIONS` iterations: a problem with no feasible point (a speed below the least
feasible one, even with empty arcs) otherwise wanders in IPOPT's restoration phase to the
iteration limit, 400 iterations of seconds each at survey scale, where the search only needs to
know that the start failed.

A solve that runs long says so: at an iteration that comes :data:`designer.progress.HEARTBEAT` s
or more after the last progress line, one line with the iteration, the objective and the
largest violation (the solve's own line comes at its end, designer.planning.optimise.solve).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from designer.progress import HEARTBEAT, since_said, say

#: The window of iterations, and the relative change of the objective over it, that make a stall.
STALL_ITERATIONS = 20
STALL_RTOL = 1e-6

#: The window of iterations without a feasible iterate, and the fall of the least constraint
#: violation it must bring (a fraction of the least before it), below which a solve is hopeless.
HOPELESS_ITERATIONS = 100
HOPELESS_FACTOR = 0.5


@dataclass
class Iterate:
    """A feasible iterate: decision vector, constraint values, their multipliers, objective, iteration."""

    x: np.ndarray
    g: np.ndarray
    lam_g: np.ndarray
    f: float
    iteration: int
    shortfall: float  # by how much it misses the rows the solve relaxed (0: it keeps them)

    @property
    def strict(self) -> bool:
        return self.shortfall == 0.0


class Stall(ca.Callback):
    """IPOPT's iteration callback for one problem (sizes ``nx``, ``ng``): arm it with a solve's
    bounds (:meth:`arm`), then :attr:`best` is the best feasible iterate, :attr:`stopped` says
    whether the stall test ended the solve and :attr:`hopeless` whether it gave the solve up."""

    def __init__(self, name: str, nx: int, ng: int, tolerance: float):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.tolerance = nx, ng, tolerance
        self.arm(np.full(ng, -np.inf), np.full(ng, np.inf))
        self.construct(name, {})

    def arm(self, lbg: np.ndarray, ubg: np.ndarray, strict_lbg: np.ndarray | None = None,
            first_feasible: bool = False) -> None:
        """Forget the last solve; judge feasibility against ``lbg ≤ g ≤ ubg``, and prefer iterates
        that keep ``strict_lbg ≤ g`` too (the bounds before an elastic solve relaxed them).
        ``first_feasible``: stop at the first iterate that keeps them (a question of feasibility,
        not of the optimum)."""
        self.first_feasible = first_feasible
        self.lbg, self.ubg = np.asarray(lbg, float), np.asarray(ubg, float)
        self.strict_lbg = self.lbg if strict_lbg is None else np.asarray(strict_lbg, float)
        self.best: Iterate | None = None
        self.objective: list[float] = []  # per iteration
        self.violation: list[float] = []  # per iteration: the largest violation of the solve's rows
        self.stopped = self.hopeless = False
        self.started = time.monotonic()

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        k = len(self.objective)
        f = float(arg[1])
        self.objective.append(f)
        g = np.array(arg[2]).ravel()
        violation = float(np.max(np.maximum(self.lbg - g, g - self.ubg), initial=0.0))
        self.violation.append(violation)
        if since_said() >= HEARTBEAT:
            say(f"  optimise: {self.name().removeprefix('stall_'):>4s} cycles  iteration {k}, objective {f:.6g}, "
                f"largest violation {violation:.3g}, {time.monotonic() - self.started:.0f} s so far")
        if violation <= self.tolerance:
            miss = float(np.max(self.strict_lbg - g, initial=0.0))
            shortfall = miss if miss > self.tolerance else 0.0
            if self.best is None or (shortfall == 0.0, -f) > (self.best.strict, -self.best.f):
                self.best = Iterate(np.array(arg[0]).ravel(), g, np.array(arg[4]).ravel(), f, k,
                                    shortfall)
        margin = STALL_RTOL * max(1.0, abs(f))
        best = self.best
        self.stopped = (self.first_feasible and best is not None and best.strict) or (k >= STALL_ITERATIONS and abs(f - self.objective[k - STALL_ITERATIONS]) <= margin
                        and best is not None and best.strict and best.f <= f + margin)
        window = HOPELESS_ITERATIONS
        self.hopeless = (best is None and k >= window
                         and min(self.violation[-window:]) > HOPELESS_FACTOR * min(self.violation[:-window]))
        return [1 if self.stopped or self.hopeless else 0]
