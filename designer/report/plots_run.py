"""Figures of a simulated run: the errors (paper Fig. 4), V(t) against its bounds, and the phase
timeline."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.ticker import MaxNLocator

from designer.mission.model import Mission
from designer.planning.dwell import Rates
from designer.planning.phases import Design
from designer.report.plots import PHASE_COLOURS, legend_outside, new_axes, plt, shade_gps
from designer.simulation.loop import Run


#: e2 counts as identically zero when it stays below this fraction of the largest ‖e1‖ (what is left
#: is the integrator's rounding).
E2_ZERO = 1e-6


def errors(run: Run, p: int | None = None, axes=None, bound=None, certified: bool = False):
    """Fig. 4: the estimation error e1 = x − x̂ (position, metres; the other state components apart,
    in their own units) and the tracking error e2 = x̂ − x̄_d, GPS phases shaded.

    p : number of position components of the state (default: all of it). e2 is drawn only when it
    is not identically zero: the controller makes ė2 = −k2 e2, so e2 ≡ 0 whenever x̂ starts on x̄_d.
    bound : (t, r), s and m, shapes (k,): the bound √(2V̄) on ‖e1‖ that shows the error staying
    bounded (V ≥ ½‖e1‖²), drawn when given: the certified one (``certified``, a guarantee) or the
    design's planned one (a plan only).
    """
    n = run.e1.shape[-1]
    p = n if p is None else p
    rest = n > p
    if axes is None:
        _, axes = plt.subplots(2 if rest else 1, 1, figsize=(8, 6.2 if rest else 4), sharex=True,
                               constrained_layout=True, squeeze=False)
        axes = axes[:, 0]
    axes = np.atleast_1d(axes)
    ax = axes[0]
    shade_gps(ax, run.t, run.gps[0])
    ax.plot(run.t, np.linalg.norm(run.e1[0][:, :p], axis=1), label=r"position error $\|x - \hat{x}\|$")
    e2 = float(np.max(np.linalg.norm(run.e2[0], axis=1)))
    note = ""
    if e2 > E2_ZERO * max(float(np.max(np.linalg.norm(run.e1[0], axis=1))), 1e-300):
        ax.plot(run.t, np.linalg.norm(run.e2[0][:, :p], axis=1), label=r"tracking error $\|\hat{x} - \bar{x}_d\|$")
    else:
        note = ("\n" + r"tracking error $e_2 = \hat{x} - \bar{x}_d \equiv 0$ ($\hat{x}$ starts on $\bar{x}_d$ and $\dot{e}_2 = -k_2 e_2$;"
                + f" at most {e2:.1e} here, from the integrator): not drawn")
    if bound is not None:
        label = (r"certified bound $\sqrt{2\bar{V}_c}$ on $\|x - \hat{x}\|$" if certified
                 else r"planned bound $\sqrt{2\bar{V}}$ (a plan, not proven)")
        ax.plot(bound[0], bound[1], color="tab:purple" if certified else "k", ls="-." if certified else "--", lw=1.0, label=label)
        ax.set_yscale("log")
        floor = float(np.max(np.linalg.norm(run.e1[0][:, :p], axis=1))) * 1e-4  # below: only the rounding of the sliding mode
        ax.set_ylim(bottom=floor)
    ax.set(ylabel="position error (m)", title="Estimation and tracking errors" + note, xlim=(run.t[0], run.t[-1]))
    ax.title.set_fontsize(10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    if rest:
        ax = axes[1]
        shade_gps(ax, run.t, run.gps[0])
        heading = p == 2 and n == 3  # the paper's state [px, py, θ]
        for k in range(p, n):
            what = "the heading θ, rad" if heading else f"state component {k + 1}, its own unit"
            ax.plot(run.t, np.abs(run.e1[0][:, k]), label=f"$|e_{{1,{k + 1}}}|$ ({what})")
        ax.set(ylabel="heading error |θ − θ̂| (rad)" if heading else "non-position error (each in its own unit)",
               xlim=(run.t[0], run.t[-1]))
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    axes[-1].set_xlabel("t (s)")
    return axes


def _V_floor(mission: Mission, run: Run) -> float:
    """The bottom of a V axis, m²: half the run's least positive V, but never below V_l / 1000, under
    which lies only the sliding mode's rounding noise."""
    positive = run.V[0][run.V[0] > 0]
    return max(mission.V_l * 1e-3, float(positive.min()) / 2 if positive.size else 0.0)


def lyapunov(mission: Mission, design: Design, run: Run, rates: Rates, ax=None):
    """V(t) of the run against V_u, V_l and the design's planned bound V̄(t), GPS phases shaded."""
    ax = new_axes(ax, figsize=(8, 4.4))
    shade_gps(ax, run.t, run.gps[0])
    ax.semilogy(run.t, np.maximum(run.V[0], 1e-16), color="tab:blue", label="V(t), simulated")
    planned = design.bound(rates, run.t)
    ax.semilogy(run.t, planned, color="k", ls="--", lw=1.0, label=r"planned bound $\bar{V}(t)$")
    ax.axhline(mission.V_u, color="tab:red", label="$V_u$")
    ax.axhline(mission.V_l, color="tab:green", label="$V_l$")
    ax.set(xlabel="t (s)", ylabel="V (m²)", title="Lyapunov function against its bounds", xlim=(run.t[0], run.t[-1]),
           ylim=(_V_floor(mission, run), 2 * mission.V_u))
    if np.any(run.V[0] > planned * (1.0 + 1e-9)):
        ax.text(0.01, 0.02, ("V rises above the planned V̄ where the agent leaves GPS before its reference does:\n"
                             "the planned V̄ is the paper's accounting, a plan; "
                             + ("the certified V̄_c is the guarantee" if design.certified else "this design is not certified")),
                transform=ax.transAxes, fontsize=7, va="bottom", bbox=dict(fc="w", ec="0.7", alpha=0.9, pad=2))
    legend_outside(ax)
    return ax


def worst_run(mission: Mission, design: Design, run: Run, rates: Rates, certified_t=None, certified_V=None, ax=None,
              title: str | None = None):
    """V(t) of one run against V_u, the planned bound and (where given) the certified bound."""
    ax = lyapunov(mission, design, run, rates, ax=ax)
    if certified_t is not None:
        ax.semilogy(certified_t, certified_V, color="tab:purple", ls="-.", lw=1.0, label=r"certified bound $\bar{V}_c(t)$")
        ax.set_ylim(top=max(2 * mission.V_u, 1.5 * float(np.max(certified_V))))
        legend_outside(ax)
    ax.set_title(title or f"Worst run: seed {run.seeds[0]}, {run.disturbance} disturbance")
    return ax


#: Past this many cycles the timeline's V(t) and GPS panels show a window of three cycles around
#: the critical one (where V comes closest to V_u); the strip above still shows the whole mission.
TIMELINE_CYCLES = 8


#: Least distance between two cycle labels on the timeline's strip, as a fraction of its width.
LABEL_GAP = 0.07


def _cycle_spans(design: Design) -> list[tuple[float, float]]:
    """Start and end time (s) of each cycle."""
    return [(min(ph.t0 for ph in design.phases if ph.cycle == c), max(ph.t1 for ph in design.phases if ph.cycle == c))
            for c in range(design.cycles)]


def timeline_window(design: Design, run: Run) -> tuple[float, float, int]:
    """The time window (s) the timeline's V(t) and GPS panels show, and the critical cycle (0-based):
    the whole run for a short mission; past :data:`TIMELINE_CYCLES` cycles, three median cycle
    lengths from one before the excursion of the cycle in which the run's V peaks highest away
    from GPS."""
    spans = _cycle_spans(design)
    # The peak of V away from GPS: from each cycle's U1 to its end (V0 at t = 0 is not a peak).
    away = [min(ph.t0 for ph in design.phases if ph.cycle == c and ph.kind != "A") for c in range(design.cycles)]
    peaks = [float(np.max(run.V[0][(run.t >= a) & (run.t < b)], initial=0.0)) for a, (_, b) in zip(away, spans)]
    worst = int(np.argmax(peaks))
    if design.cycles <= TIMELINE_CYCLES:
        return float(run.t[0]), float(run.t[-1]), worst
    # Three cycles of the median length, the critical excursion in the middle one (a cycle's A
    # phase can be far longer than the rest: the first often flies out from deep inside X_a).
    typical = float(np.median([b - a for a, b in spans]))
    start = max(float(run.t[0]), away[worst] - typical)
    return start, min(float(run.t[-1]), start + 3 * typical), worst


def phase_timeline(mission: Mission, design: Design, run: Run, rates: Rates, certified_t=None, certified_V=None, axes=None):
    """The phase timeline: the phases A/U1/U2/U3 over the mission (top), V̄(t) and the simulated
    V(t) against V_u and V_l (middle), and the GPS flag of the run beside the design's A phases
    (bottom); at the right, cycle by cycle, each phase over the time since the cycle began. A
    mission of more than :data:`TIMELINE_CYCLES` cycles shows V(t) and the GPS flag over three
    cycles' time around the critical one (:func:`timeline_window`), boxed on the strip above."""
    if axes is None:
        fig = plt.figure(figsize=(13, 7.2), constrained_layout=True)
        grid = fig.add_gridspec(3, 2, width_ratios=(2.4, 1), height_ratios=(0.7, 2.2, 0.8))
        strip = fig.add_subplot(grid[0, 0])
        v_ax = fig.add_subplot(grid[1, 0])
        axes = [strip, v_ax, fig.add_subplot(grid[2, 0], sharex=v_ax), fig.add_subplot(grid[:, 1])]
    strip, v_ax, gps_ax, cyc_ax = axes
    t0, t1, worst = timeline_window(design, run)
    long = design.cycles > TIMELINE_CYCLES
    for ph in design.phases:
        strip.broken_barh([(ph.t0, ph.duration)], (0, 1), color=PHASE_COLOURS[ph.kind], lw=0)
    if not long:
        # Numbered from 0, as phases.csv; a cycle starting too close to the last label numbered is
        # left to the panel on the right, so that no two labels overlap.
        last = -math.inf
        for c, (start, _) in enumerate(_cycle_spans(design)):
            if start - last >= LABEL_GAP * (run.t[-1] - run.t[0]):
                strip.text(start, 1.08, f"cycle {c}" if c == 0 else str(c), fontsize=7, va="bottom")
                last = start
    else:
        strip.add_patch(plt.Rectangle((t0, -0.04), t1 - t0, 1.08, fill=False, ec="k", lw=1.2, clip_on=False))
        strip.text(t1, 1.08, f" boxed, below: around cycle {worst}, where V peaks highest without GPS",
                   fontsize=7, va="bottom", ha="right" if t1 > 0.6 * run.t[-1] else "left")
    strip.set(ylim=(0, 1.45), yticks=[], xlim=(run.t[0], run.t[-1]), xlabel="t (s)" if long else None,
              title=f"Phase timeline: {design.kind} design, {design.cycles} cycle{'s' if design.cycles != 1 else ''}, "
                    f"{design.mission_time:.2f} s")
    handles = [plt.Rectangle((0, 0), 1, 1, color=PHASE_COLOURS[k]) for k in PHASE_COLOURS]
    names = ["A (in GPS)", "U1 (out to the path)", "U2 (along the path)", "U3 (back to the cushion)"]
    strip.legend(handles, names, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    if not long:
        plt.setp(strip.get_xticklabels(), visible=False)
    shade_gps(v_ax, run.t, run.gps[0])
    v_ax.semilogy(run.t, np.maximum(run.V[0], 1e-16), color="tab:blue", lw=1.0, label="V(t), simulated")
    v_ax.semilogy(run.t, design.bound(rates, run.t), color="k", ls="--", lw=1.0, label=r"planned $\bar{V}(t)$")
    if certified_t is not None:
        v_ax.semilogy(certified_t, certified_V, color="tab:purple", ls="-.", lw=1.0, label=r"certified $\bar{V}_c(t)$")
    v_ax.axhline(mission.V_u, color="tab:red", lw=1.0, label="$V_u$")
    v_ax.axhline(mission.V_l, color="tab:green", lw=1.0, label="$V_l$")
    v_ax.set(ylabel="V (m²)", ylim=(_V_floor(mission, run), 3 * mission.V_u))
    legend_outside(v_ax)
    plt.setp(v_ax.get_xticklabels(), visible=False)
    planned = np.zeros(run.t.size, bool)
    for ph in design.phases:
        if ph.with_gps:
            planned |= (run.t >= ph.t0) & (run.t < ph.t1)
    planned |= run.t >= design.mission_time
    gps_ax.fill_between(run.t, 0, planned.astype(float), step="post", color=PHASE_COLOURS["A"], alpha=0.3, lw=0,
                        label="planned (A phases)")
    gps_ax.step(run.t, run.gps[0].astype(float), where="post", color="k", lw=1.0, label="simulated GPS flag")
    gps_ax.set(ylim=(-0.1, 1.25), yticks=[0, 1], yticklabels=["no", "yes"], ylabel="GPS", xlabel="t (s)", xlim=(t0, t1))
    legend_outside(gps_ax)
    spans = _cycle_spans(design)
    for ph in design.phases:
        cyc_ax.broken_barh([(ph.t0 - spans[ph.cycle][0], ph.duration)], (ph.cycle - 0.4, 0.8), color=PHASE_COLOURS[ph.kind], lw=0)
    cyc_ax.set(ylim=(design.cycles - 0.5, -0.5), xlabel="time since the cycle began (s)", ylabel="cycle (from 0)",
               title="Phases cycle by cycle")
    cyc_ax.yaxis.set_major_locator(MaxNLocator(integer=True, nbins=12))
    lengths = np.array([b - a for a, b in spans])
    typical = float(np.sort(lengths)[-2]) if lengths.size > 2 else float(lengths.max())
    if lengths.max() > 1.5 * typical:
        # One cycle (often the first, flying out from deep inside the GPS region) far longer than
        # the rest would squash them all: cut it at the axis and say how long it is.
        cyc_ax.set_xlim(0, 1.15 * typical)
        for c in np.flatnonzero(lengths > 1.15 * typical):
            cyc_ax.text(1.13 * typical, c, f"{lengths[c]:.1f} s →", fontsize=7, ha="right", va="center",
                        bbox=dict(fc="w", ec="none", pad=0.5))
    else:
        cyc_ax.set_xlim(left=0)
    return axes
