"""Benchmark of the optimised design (designer.planning.optimise): prints, asserts nothing.

    PYTHONPATH=. python bench/bench_nlp.py

1. problems/paper.yaml: heuristic against optimised mission time (exit level fixed, below_V_l,
   free), and the solve time of the whole cycle search, cold (problems built) and warm (cached);
2. an independent search for the best 2-cycle design of the family (a dense grid for the exit
   level fixed, a multi-start SLSQP for free) and the NLP's gap to it;
3. the least v_max either kind can plan for (≤ 100 cycles);
4. certified long missions (a circle around a large disk) of 10, 20, 50, 100 and 200 cycles and
   problems/lawnmower_survey.yaml: the search's time, time per solve, iterations, the count chosen
   and the best pinned count within ±5 of it; then the pinned sweep 10, 20, …, 200 and its
   iteration-limit endings.

    PYTHONPATH=. python bench/bench_nlp.py [--quick | --survey]   (section 4 only: --quick up to 50
    cycles, --survey up to 200)

5. issue 24's bar: the certified design of a long loop of about 200 and 1000 cycles as ``designer
   run`` makes it (the cycle search, then the assessment with the digital loop's certificate),
   each in a process of its own: wall and CPU seconds of the design and of the certificate, the
   solves and iterations, the count, the margin and the process's peak memory. CPU seconds are
   what a machine shared with other work still measures of the run alone.

    PYTHONPATH=. python bench/bench_nlp.py --long [CYCLES ...] [--profile]   (section 5 only; default
    200 1000; --profile: each case under cProfile, its costliest calls after its line)

6. FATROP against IPOPT on one pinned count of the certified long loop of about that many cycles:
   the count's NLP written stage by stage (:func:`stage_form`), solved by FATROP (CasADi's plugin,
   its Riccati recursion) and by designer's own IPOPT solve, from the same start (the heuristic's
   first cycles, or with ``--from K`` the count K's solution resampled), both keeping the hold's
   a-priori allowance (the search raises it to its reference's ‖e2‖, so its mission times are
   longer): iterations, CPU seconds per iteration, the build, the mission time, the largest
   violation of the count's own rows.

    PYTHONPATH=. python bench/bench_nlp.py --fatrop CYCLES [--from K]   (section 6 only)
"""

from __future__ import annotations

import copy
import math
import resource
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import minimize

from designer.campaign.compare import min_feasible_v_max
from designer.mission.model import Mission, load_mission, parse_mission
from designer.planning import optimise
from designer.planning.dwell import rates
from designer.planning.heuristic import heuristic_design
from designer.planning.optimise import optimised_design
from designer.planning.phases import PEAK_RATE
from designer.progress import quiet
from designer.prove.validation import validate_design, validate_run
from designer.simulation.loop import simulate

ROOT = Path(__file__).resolve().parents[1]


def with_design(m: Mission, **changes) -> Mission:
    return replace(m, design=replace(m.design, **changes))


def timed(fn, *args, **kwargs):
    clock = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - clock


def grid_optimum_fixed(m: Mission, n: int = 801) -> float:
    """Best 2-cycle mission time with the exit level fixed, by a dense grid over the arc split and the
    two stays outside (every A as short as (18) and its travel allow): an independent check."""
    r = rates(m)
    v, L, depth = m.design.v_max, m.path.length, m.design.cushion_depth
    d_out, d_back = m.path.radius - m.gps.radius, m.path.radius - (m.gps.radius - depth)
    D = r.dt_u_max(m.V_l)
    k = PEAK_RATE / v
    delta0 = np.linspace(0.0, L, n)[:, None, None]
    u = np.linspace(0.0, 1.0, n // 4)
    lo0 = k * (d_out + d_back + delta0)
    lo1 = k * (d_out + d_back + (L - delta0))
    TU0 = lo0 + (D - lo0) * u[None, :, None]
    TU1 = lo1 + (D - lo1) * u[None, None, :]
    ok = (lo0 <= D) & (lo1 <= D)
    TA0 = max(r.dt_a_min(m.V0), k * (m.gps.radius - float(np.linalg.norm(m.x_hat0[:2]))))
    V_back = (m.V_l + r.c) * np.exp(r.lambda_u * TU0) - r.c
    TA1 = np.maximum(np.log(np.maximum(V_back / m.V_l, 1.0)) / r.lambda_a, k * depth)
    total = np.where(ok, TA0 + TU0 + TA1 + TU1, np.inf)
    return float(total.min())


def slsqp_optimum(m: Mission, starts: int = 60) -> float:
    """Best 2-cycle mission time of the family (least distances, so a lower bound), multi-start SLSQP
    over the eight durations and the arc split; V̄ propagated by eqs. (22), (24)."""
    r = rates(m)
    v, L, depth = m.design.v_max, m.path.length, m.design.cushion_depth
    d_out, d_back = m.path.radius - m.gps.radius, m.path.radius - (m.gps.radius - depth)
    d_a = (m.gps.radius - float(np.linalg.norm(m.x_hat0[:2])), depth)
    level = m.design.exit_level

    def cons(z):
        g, V = [z[8], L - z[8]], m.V0
        for i, arc in enumerate((z[8], L - z[8])):
            TA, U1, U2, U3 = z[4 * i: 4 * i + 4]
            g += [TA - PEAK_RATE * d_a[i] / v, U1 - PEAK_RATE * d_out / v, U2 - PEAK_RATE * arc / v,
                  U3 - PEAK_RATE * d_back / v]
            V_exit = V * math.exp(-r.lambda_a * TA)
            start = m.V_l if level == "fixed" else V_exit
            g.append(math.log((m.V_u + r.c) / (start + r.c)) / r.lambda_u - (U1 + U2 + U3))
            if level != "free":
                g.append(math.log(m.V_l / V_exit))
            V = (V_exit + r.c) * math.exp(r.lambda_u * (U1 + U2 + U3)) - r.c
        return np.array(g)

    rng, best = np.random.default_rng(7), math.inf
    for _ in range(starts):
        z0 = np.concatenate([rng.uniform(0.2, 2.0, 8), [rng.uniform(0, L)]])
        res = minimize(lambda z: float(z[:8].sum()), z0, method="SLSQP", bounds=[(1e-3, 10)] * 8 + [(0, L)],
                       constraints=[{"type": "ineq", "fun": cons}], options={"maxiter": 500, "ftol": 1e-12})
        if res.success and cons(res.x).min() > -1e-8:
            best = min(best, float(res.fun))
    return best


def long_mission(cycles: int, certified: bool = False) -> Mission:
    """A circle 1 m outside a disk, sized so that the speed limit needs ``cycles`` cycles (uncertified)."""
    data = copy.deepcopy(yaml.safe_load((ROOT / "problems" / "paper.yaml").read_text()))
    paper = load_mission(ROOT / "problems" / "paper.yaml")
    r = rates(paper)
    per_cycle = paper.design.v_max * (r.dt_u_max(paper.V_l) - PEAK_RATE * 2.9 / paper.design.v_max) / PEAK_RATE
    R_path = (cycles - 0.5) * per_cycle / (2 * math.pi)
    R_gps = R_path - 1.0
    # x̂(0) = (0.2, 0.3) lies about 0.3 m inside the boundary; a certified start needs it deeper than
    # the error radius √(2V(0)) = 0.54 m, so the certified missions put it 0.8 m inside.
    centre = [(1.0 if certified else 0.5) - R_gps, 0.3]
    data["gps"].update(center=centre, radius=R_gps)
    data["path"].update(center=centre, radius=R_path)
    data["design"].update(kind="optimised", max_cycles=min(1000, max(100, 2 * cycles + 10)), certified=certified)
    data["field"]["domain"] = [[centre[0] - R_path - 1, centre[0] + R_path + 1], [-R_path - 1, R_path + 1]]
    return parse_mission(data, source=f"long_{cycles}", name=f"long_{cycles}")


def main() -> None:
    # Sections 1-4: the paper's accounting (uncertified), as the bars of the NLP issue are stated.
    certified_paper = load_mission(ROOT / "problems" / "paper.yaml")
    paper = with_design(certified_paper, certified=False)
    h = heuristic_design(paper)
    print(f"paper.yaml heuristic: {h.cycles} cycles, mission time {h.mission_time:.4f} s")

    print("\n1. optimised designs of paper.yaml")
    for level in ("fixed", "below_V_l", "free"):
        m = with_design(paper, exit_level=level)
        optimise.clear_cache()
        d, cold = timed(optimised_design, m)
        _, warm = timed(optimised_design, m)
        failed = [c.name for c in validate_design(m, d) if not c.passed]
        print(f"  exit {level:9s}: {d.mission_time:.4f} s, {d.cycles} cycles, ratio {d.mission_time / h.mission_time:.4f}; "
              f"search {cold:.3f} s cold / {warm:.3f} s warm; candidates "
              f"{[(c['cycles'], round(c['mission_time'], 4) if c['mission_time'] else None) for c in d.solver['candidates']]}; "
              f"validate_design failures {failed or 'none'}")

    print("\n2. independent search, 2 cycles (lower bound of the design family)")
    d_fixed = optimised_design(paper)
    g = grid_optimum_fixed(paper)
    s = slsqp_optimum(paper)
    print(f"  exit fixed: NLP {d_fixed.mission_time:.6f} s, dense grid {g:.6f} s (gap {d_fixed.mission_time / g - 1:+.2e}), "
          f"SLSQP multi-start {s:.6f} s (gap {d_fixed.mission_time / s - 1:+.2e})")
    m_free = with_design(paper, exit_level="free")
    d_free = optimised_design(m_free)
    s = slsqp_optimum(m_free)
    print(f"  exit free : NLP {d_free.mission_time:.6f} s, SLSQP multi-start {s:.6f} s (gap {d_free.mission_time / s - 1:+.2e})")

    print("\n3. least feasible v_max (≤ 100 cycles)")
    v_h, t_h = timed(min_feasible_v_max, paper, "heuristic")
    v_o, t_o = timed(min_feasible_v_max, paper, "optimised")
    print(f"  heuristic {v_h:.4f} m/s ({t_h:.2f} s), optimised {v_o:.4f} m/s ({t_o:.2f} s), ratio {v_o / v_h:.4f}")

    print("\n   simulation of the optimised paper design (seeds 0-4, random; worst_e1)")
    for dist in ("random", "worst_e1"):
        run = simulate(paper, d_fixed, range(5), disturbance=dist, record=False)
        fails: dict[str, float] = {}
        for k in range(len(run.seeds)):
            for c in validate_run(paper, run, k):
                fails[c.name] = min(fails.get(c.name, math.inf), c.margin)
        print(f"  {dist:8s}: least margins " + ", ".join(f"{n} {v:+.4f}" for n, v in fails.items()))

    survey(quick=False)


def survey(quick: bool) -> None:
    """Section 4: the search at survey scale against pinned counts."""
    print("\n4. certified long missions: the search against the best pinned count within ±5")
    print("  mission        | search s | solves | s/solve | iterations | chosen | time s     | best pinned ±5 | gap")
    cases = [(f"long {n}", long_mission(n, certified=True)) for n in ((10, 20, 50) if quick else (10, 20, 50, 100, 200))]
    survey_file = ROOT / "problems" / "lawnmower_survey.yaml"
    cases.append(("lawnmower", load_mission(survey_file)))
    data = yaml.safe_load(survey_file.read_text())
    data.setdefault("dwell", {})["bound"] = "paper"  # eq. (24): short stays, so many cycles
    data["design"]["v_max"] = 12.0  # its farthest point needs ≥ 9.2 m/s under eq. (24)
    cases.append(("lawnmower (24)", parse_mission(data, source=str(survey_file), name="lawnmower_paper_bound")))
    for label, m in cases:
        optimise.clear_cache()
        with quiet():
            try:
                d, search = timed(optimised_design, m)
            except Exception as exc:  # noqa: BLE001 - report and go on
                print(f"  {label:14s} | infeasible: {str(exc)[:120]}")
                continue
            solves = d.solver["solves"]
            pinned = {}
            for k in range(max(1, d.cycles - 5), d.cycles + 6):
                try:
                    pinned[k] = optimised_design(m, cycles=k).mission_time
                except Exception:  # noqa: BLE001 - an infeasible count is simply not a candidate
                    pinned[k] = math.inf
        best = min(pinned, key=pinned.get)
        print(f"  {label:14s} | {search:8.2f} | {len(solves):6d} | {search / len(solves):7.2f} | "
              f"{sum(r['iterations'] for r in solves):10d} | {d.cycles:6d} | {d.mission_time:10.3f} | "
              f"{best:4d}: {pinned[best]:9.3f} | {d.mission_time / pinned[best] - 1:+.3%}")
    print("\n   pinned sweep: certified long mission sized for n cycles, pinned at ⌈1.17 n⌉ (about its optimum)")
    limit, total = 0, 0
    for n in range(10, 60 if quick else 210, 10):
        m = long_mission(n, certified=True)
        k = math.ceil(1.17 * n)
        with quiet():
            try:
                d, t = timed(optimised_design, m, cycles=k)
                rows, status = d.solver["solves"], f"{d.mission_time:.3f} s"
            except Exception as exc:  # noqa: BLE001
                rows, status, t = [], f"infeasible: {str(exc)[:60]}", math.nan
        hits = sum(r["status"] == "Maximum_Iterations_Exceeded" for r in rows)
        stalls = sum(r["status"].startswith("Stalled") for r in rows)
        hopeless = sum(r["status"].startswith("Hopeless") for r in rows)
        limit, total = limit + hits, total + len(rows)
        print(f"  n {n:3d} pinned {k:3d}: {len(rows)} solves, {hits} at the iteration limit, {stalls} ended by the stall test, "
              f"{hopeless} given up, "
              f"{sum(r['iterations'] for r in rows)} iterations, {t:.2f} s, {status}")
    print(f"  iteration-limit endings: {limit} of {total} solves")


#: The certified long loop sized for n cycles (uncertified) has its optimum at about this many times n.
CERTIFIED_RATIO = 1.17


def long_case(cycles: int) -> None:
    """One line of section 5: the certified design of the loop of about ``cycles`` cycles, as run makes it."""
    from designer.prove.assessment import assess

    m = long_mission(round(cycles / CERTIFIED_RATIO), certified=True)
    wall, cpu = time.perf_counter(), time.process_time()
    with quiet():
        d = optimised_design(m)
    design_wall, design_cpu = time.perf_counter() - wall, time.process_time() - cpu
    wall, cpu = time.perf_counter(), time.process_time()
    a = assess(m, d)
    cert_wall, cert_cpu = time.perf_counter() - wall, time.process_time() - cpu
    solves = d.solver["solves"]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"  {cycles:5d} | {d.cycles:6d} | {d.mission_time:10.3f} | {design_wall:7.1f} / {design_cpu:6.1f} | "
          f"{cert_wall:6.1f} / {cert_cpu:5.1f} | {design_wall + cert_wall:7.1f} / {design_cpu + cert_cpu:6.1f} | "
          f"{len(solves):6d} | {sum(r['iterations'] for r in solves):5d} | {d.solver['solve_time']:6.1f} | "
          f"{d.solver['build_time']:5.1f} | {a.certificate.margin:+.4f} | {peak:6.0f}", flush=True)


def long_loops(sizes: list[int], profile: bool = False) -> None:
    """Section 5, each size in a process of its own (its peak memory is its own); ``profile``: each
    under cProfile, its 25 costliest calls (cumulative) after its line."""
    print("\n5. certified long loops as designer run makes them (seconds wall / CPU)")
    print("  about | cycles | time s     | design s       | cert s       | total s        | solves | iter  | IPOPT  | build"
          " | margin  | peak MB")
    for n in sizes:
        subprocess.run([sys.executable, __file__, "--long-case", str(n)] + (["--profile"] if profile else []), check=False)


#: FATROP's tolerance on its (unscaled) optimality error: on these loops its dual infeasibility
#: settles near 2e-6 once the mission time has stopped moving, where IPOPT's 1e-8 on its scaled
#: error would run it to the iteration limit.
FATROP_TOL = 1e-5


def stage_form(mission: Mission, prob, pv: np.ndarray, x0: np.ndarray) -> tuple:
    """``prob`` (a pinned count whose cycles after the first are of one kind, its arcs in path order)
    as FATROP's stages: the state entering cycle k is (ℓ_in, the previous cushion, the arc's start s,
    the arc covered so far), its control the cycle's other variables; the dynamics are the builder's
    chaining (ℓ_return, cushion, s + δ) and the last state covers the path (Σδ = L). Returns the
    nlpsol's problem, its bounds, its start (``x0``, the problem's own decision vector, moved over)
    and which rows are equalities."""
    import casadi as ca

    from designer.planning.optimise.builder import PARAMS, cycle_function

    parts, N = prob.parts, prob.cycles
    if prob.plan.reverse or len(set(parts["keys"])) != 1:
        raise ValueError("stage_form: one kind of cycle, arcs in path order only")
    f = cycle_function(mission, parts["keys"][0])
    s_at, d_at, r_at = (f.offset(k).start for k in ("s", "delta", "log_V_return"))
    keep = [j for j in range(f.size) if j != s_at]
    p, off = mission.p, parts["offsets"]
    lb_rows = np.concatenate([np.full(n, lb) for _, n, lb, _, _ in f.rows])
    ub_rows = np.concatenate([np.full(n, ub) for _, n, _, ub, _ in f.rows])
    P = ca.MX.sym("p", len(pv))
    xs = [ca.MX.sym(f"x{k}", p + 3) for k in range(N + 1)]
    us = [ca.MX.sym(f"u{k}", len(keep)) for k in range(N)]
    w, g, lbg, ubg, lbx, ubx, start, total = [], [], [], [], [], [], [], 0
    free, covered = np.full(p + 3, np.inf), 0.0
    state = np.concatenate([[math.log(mission.V0)], mission.x_hat0[:p], [x0[off[0] + s_at], 0.0]])
    for k in range(N):
        x, u, z_num = xs[k], us[k], x0[off[k]: off[k + 1]]
        z = ca.vertcat(*[x[p + 1] if j == s_at else u[keep.index(j)] for j in range(f.size)])
        data = ca.DM(parts["data"][k])
        res = f.cycle(z, x[0], x[1: p + 1], P, data)
        total += res[1] + (P[PARAMS.index("energy_weight")] * res[2] if mission.design.objective == "time_energy" else 0)
        nxt = ca.vertcat(z[r_at], f.points(z, P, data)[1], x[p + 1] + z[d_at], x[p + 2] + z[d_at])
        w += [x, u]
        g += [xs[k + 1] - nxt, res[0]]
        lbg += [np.zeros(p + 3), lb_rows]
        ubg += [np.zeros(p + 3), ub_rows]
        fixed = np.r_[np.ones(p + 1, bool), False, True] if k == 0 else np.zeros(p + 3, bool)
        lbx += [np.where(fixed, state, -free), prob.lbx[off[k]: off[k + 1]][keep]]
        ubx += [np.where(fixed, state, free), prob.ubx[off[k]: off[k + 1]][keep]]
        start += [state, z_num[keep]]
        covered += z_num[d_at]
        cushion = np.array(f.points(z_num, pv, parts["data"][k])[1]).ravel()
        state = np.concatenate([[z_num[r_at]], cushion, [z_num[s_at] + z_num[d_at], covered]])
    w.append(xs[N])
    g.append(xs[N][p + 2])
    lbg.append([mission.path.length]), ubg.append([mission.path.length])
    lbx.append(-free), ubx.append(free), start.append(state)
    lbg, ubg = np.concatenate(lbg), np.concatenate(ubg)
    nlp = {"x": ca.vertcat(*w), "p": P, "f": total, "g": ca.vertcat(*g)}
    return nlp, np.concatenate(lbx), np.concatenate(ubx), lbg, ubg, np.concatenate(start), (lbg == ubg).tolist()


def fatrop_case(cycles: int, source: int | None) -> None:
    """Section 6: FATROP and IPOPT on the pinned count ``cycles`` from one start (see the docstring)."""
    import casadi as ca

    from designer.planning.optimise.builder import problem
    from designer.planning.optimise.guesses import from_design, pack, parameters, resampled, truncated
    from designer.planning.optimise.hold import allowance
    from designer.planning.optimise.plan import plan
    from designer.planning.optimise.solve import IPOPT_OPTIONS, solve_from

    m = long_mission(round(cycles / CERTIFIED_RATIO), certified=True)
    hold, geo = allowance(m), plan(m, cycles)
    h = heuristic_design(m)
    start = truncated(from_design(h, ""), min(cycles, h.cycles), "the heuristic's first cycles")
    if source is not None:  # the solution of count ``source`` resampled, as the cycle search starts a count
        with quiet():
            near = solve_from(m, plan(m, source), resampled(start, plan(m, source), m.path.length, ""), hold)
        start = resampled(near.as_start(""), geo, m.path.length, f"from {source} cycles")
    prob, _ = problem(m, geo)
    pv = parameters(m, hold)
    cpu = time.process_time()
    x0 = pack(m, prob, start, hold)
    packing = time.process_time() - cpu
    cpu = time.process_time()
    with quiet():
        a = solve_from(m, geo, start, hold)
    # less its solver's build (wall seconds, at least its CPU) and the packing of the start it repeats
    ipopt_cpu = time.process_time() - cpu - a.build_time - packing
    cpu = time.process_time()
    nlp, lbx, ubx, lbg, ubg, w0, equality = stage_form(m, prob, pv, x0)
    solver = ca.nlpsol("stages", "fatrop", nlp, {
        "structure_detection": "auto", "equality": equality, "expand": True, "print_time": False,
        "fatrop": {"print_level": 0, "max_iter": IPOPT_OPTIONS["max_iter"], "tol": FATROP_TOL}})
    build = time.process_time() - cpu
    cpu = time.process_time()
    sol = solver(x0=w0, p=pv, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    fatrop_cpu = time.process_time() - cpu
    g = np.array(sol["g"]).ravel()
    violation = float(np.max(np.maximum(lbg - g, g - ubg)))
    its = int(solver.stats().get("iter_count", -1))
    print(f"  {cycles:6d} | {start.source:28s} | IPOPT  {a.iterations:4d} it {ipopt_cpu:7.2f} s "
          f"{ipopt_cpu / max(a.iterations, 1):6.3f} s/it  {a.mission_time:11.5f} s  viol {a.violation:.1e}  {a.status}")
    print(f"  {'':6s} | {'':28s} | FATROP {its:4d} it {fatrop_cpu:7.2f} s {fatrop_cpu / max(its, 1):6.3f} s/it  "
          f"{float(sol['f']):11.5f} s  viol {violation:.1e}  {solver.stats().get('return_status')}  "
          f"(build {build:.1f} s)", flush=True)


if __name__ == "__main__":
    if "--long-case" in sys.argv and "--profile" in sys.argv:
        import cProfile
        import pstats

        with cProfile.Profile() as prof:
            long_case(int(sys.argv[sys.argv.index("--long-case") + 1]))
        pstats.Stats(prof, stream=sys.stdout).sort_stats("cumulative").print_stats(25)
    elif "--long-case" in sys.argv:
        long_case(int(sys.argv[sys.argv.index("--long-case") + 1]))
    elif "--fatrop" in sys.argv:
        print("\n6. FATROP against IPOPT on a pinned count of the certified long loop (CPU seconds; build apart)")
        at = sys.argv.index("--fatrop")
        fatrop_case(int(sys.argv[at + 1]), int(sys.argv[sys.argv.index("--from") + 1]) if "--from" in sys.argv else None)
    elif "--long" in sys.argv:
        long_loops([int(a) for a in sys.argv[sys.argv.index("--long") + 1:] if a != "--profile"] or [200, 1000],
                   profile="--profile" in sys.argv)
    elif "--quick" in sys.argv or "--survey" in sys.argv:
        survey(quick="--quick" in sys.argv)
    else:
        main()
        long_loops([200, 1000])
