"""The optimised design: the switching trajectory as one multi-phase NLP (docs/design.md §4).

Every cycle of the phase table (A, U1, U2, U3) becomes four phases of one nonlinear program solved
by IPOPT through CasADi. The modules, in the order a design is made:

    plan         how a cycle count treats the geometry (members, faces, held points)
    constraints  the constraint groups of one cycle, one function each
    builder      per-cycle CasADi Functions, assembled per count, and their cache
    derivatives  IPOPT's Jacobian, gradient and Hessian from per-cycle SX blocks
    guesses      start points: constructed, from a table, from a neighbouring count, consistent
    bounds       the necessary bounds (least cycle count) and the hopeless missions
    stall        the stall test that ends a solve whose objective has stopped moving
    solve        one IPOPT solve (elastic where the arcs are free), its options and progress lines
    search       the solves of one design, the coverage of a pinned count, and the phase table of the best solve
    countsearch  the search over cycle counts (least covering, steps up, bisection, neighbours)

The exit level ``V̄`` at the end of A follows ``mission.design.exit_level``:

    "fixed"      V̄_exit ≤ V_l, and the dwell outside is counted from V_l as the paper does
    "below_V_l"  V̄_exit ≤ V_l, the dwell outside counted from the actual V̄_exit
    "free"       any V̄_exit; only (19) limits it (so V̄_exit < V_u)

Where ``mission.design.certified`` is set, the certified accounting (docs/design.md §5,
designer.prove.certificate) replaces the paper's: GPS is certain in segment A only while the reference is
at least the error radius ``r(V̄)`` deep inside X_a. Per cycle a variable ``ρ*`` marks the fraction
of A up to which that holds (imposed at sampled points of ``[0, ρ*]``), and the rest of A counts,
with U1–U3, as time possibly without GPS. The table keeps the paper's accounting, with V̄
propagated exactly from V(0); the certificate is recomputed from it downstream by time stepping.
"""

from designer.planning.optimise.bounds import Bounds, necessary_bounds
from designer.planning.optimise.builder import problem
from designer.planning.optimise.derivatives import clear_cache
from designer.planning.optimise.plan import Plan, plan
from designer.planning.optimise.search import Cover, coverage, optimised_design
from designer.planning.optimise.solve import IPOPT_OPTIONS, Attempt
from designer.progress import quiet

__all__ = ["Attempt", "Bounds", "Cover", "IPOPT_OPTIONS", "Plan", "clear_cache", "coverage", "necessary_bounds", "optimised_design",
           "plan", "problem", "quiet"]
