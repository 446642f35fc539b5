"""Mutation testing of the proof's modules: plant one plausible bug at a time, see if the tests notice.

    python bench/mutation.py [--module dwell [--module hold ...]] [--match TEXT] [--list] [--timeout 600]

Each mutation is a single edit (an exact substring of the module, found exactly once, replaced)
that a tired engineer could make: a sign, a factor of two, min for max, a dropped term, an
off-by-one, swapped arguments, ``<`` for ``<=``. The substrings are short pieces of one line, so
edits elsewhere in a file leave them applicable; one that no longer matches is reported as not
applied (update it), never silently skipped. The package and its tests are copied to a temporary
folder; each mutant is applied to the copy and the module's OWN test file (``tests/test_<module>.py``,
the layout rule of tests/test_layout.py) is run there (``pytest -x``, hypothesis seeded: a flaky
property test must not count as a kill), and the copy restored; the unmutated copy must pass
first. A mutant is killed when the tests fail (or time out). Prints each mutant's fate and the kill
rate per module; a survivor is either a missing test or an equivalent mutant (the comment after the
list says which ones are known to be equivalent). Never asserts: it is a measurement, like the
benchmarks.

Slow files: tests/test_certificate.py takes minutes per surviving mutant (it simulates), and
tests/test_falsify.py about a minute; ``--module`` (repeatable) runs one module at a time.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutant:
    module: str  # the module's name: designer/**/<module>.py (module names are unique)
    old: str  # an exact substring of the module, found exactly once
    new: str
    what: str


def source(module: str) -> Path:
    """The module's file under designer/, relative to the package (``planning/dwell.py``)."""
    found = sorted((ROOT / "designer").rglob(f"{module}.py"))
    if len(found) != 1:
        raise SystemExit(f"module {module!r}: {len(found)} files designer/**/{module}.py, expected one")
    return found[0].relative_to(ROOT / "designer")


def tests_of(module: str) -> str:
    """The module's own test file."""
    return f"tests/test_{module}.py"


MUTANTS = [
    # dwell: rates and the two growth laws
    Mutant("dwell", "np.max(np.linalg.eigvalsh(0.5 * (m + m.T)))", "np.min(np.linalg.eigvalsh(0.5 * (m + m.T)))", "log norm: λ_min for λ_max"),
    Mutant("dwell", "np.max(np.linalg.eigvalsh(0.5 * (m + m.T)))", "float(np.linalg.norm(m, 2))", "log norm replaced by the spectral norm"),
    Mutant("dwell", "1.0 + 0.5 * x, np.expm1(safe)", "1.0 + x, np.expm1(safe)", "φ near 0: 1 + x"),
    Mutant("dwell", "np.expm1(safe) / safe", "np.exp(safe) / safe", "φ: e^x/x"),
    Mutant("dwell", "** (1.0 / self.power) / self.scale", "** (1.0 / self.power) * self.scale", "level: times the scale"),
    Mutant("dwell", "return V * np.exp(-self.lambda_a * dt)", "return V * np.exp(-0.5 * self.lambda_a * dt)", "decay at half rate"),
    Mutant("dwell", "self.push * dt * expm1_ratio(self.grow * dt)", "self.push * dt", "growth: drive without φ"),
    Mutant("dwell", "max(V_entry / target, 1.0)", "max(target / V_entry, 1.0)", "(18) inverted (the paper's typo)"),
    Mutant("dwell", "offset = self.push / self.grow", "offset = self.grow / self.push", "(19): offset inverted"),
    Mutant("dwell", "lambda_a = 2.0 * min(lam1 - mission.L_f, lam2)", "lambda_a = 2.0 * max(lam1 - mission.L_f, lam2)", "λ_a: max for min"),
    Mutant("dwell", "lambda_u = 2.0 * mission.L_f + 1.0", "lambda_u = 2.0 * mission.L_f", "λ_u without the 1"),
    Mutant("dwell", "c = gbar**2 / (2.0 * lambda_u)", "c = gbar**2 / lambda_u", "c twice as large"),
    Mutant("dwell", "lambda_a = -2.0 * log_norm(A - np.array(mission.k1, float))", "lambda_a = -log_norm(A - np.array(mission.k1, float))", "sharp λ_a halved"),
    Mutant("dwell", "2.0, 0.5, log_norm(A), gbar)", "2.0, 0.5, mission.L_f, gbar)", "sharp growth at ‖A‖₂ instead of μ(A)"),
    Mutant("dwell", "lambda_u, 0.5 * gbar**2)", "lambda_u, gbar**2)", "paper drive ḡ² for ḡ²/2"),
    # trajectory: the smoother step and the reference
    Mutant("trajectory", "r**3 * (10.0 + r * (-15.0 + 6.0 * r))", "r**3 * (10.0 + r * (-15.0 + 5.0 * r))", "S: 5ρ⁵"),
    Mutant("trajectory", "30.0 * r**2 * (1.0 - r) ** 2", "30.0 * r**2 * (1.0 - r)", "S′ wrong power"),
    Mutant("trajectory", "60.0 * r * (1.0 - r) * (1.0 - 2.0 * r)", "30.0 * r * (1.0 - r) * (1.0 - 2.0 * r)", "S″ halved"),
    Mutant("trajectory", "S * np.asarray(q, float) + (1.0 - S) * np.asarray(r, float)", "S * np.asarray(r, float) + (1.0 - S) * np.asarray(q, float)", "blend reversed"),
    Mutant("trajectory", "S, dS = smoother_step(rho), smoother_step(rho, 1) / ph.duration", "S, dS = smoother_step(rho), smoother_step(rho, 1)", "ẋ̄_d not divided by T"),
    Mutant("trajectory", "vel[sel] = dS[:, None] * np.subtract(ph.end, ph.start)", "vel[sel] = dS[:, None] * np.subtract(ph.start, ph.end)", "straight velocity reversed"),
    Mutant("trajectory", "np.hstack([vel, np.zeros_like(rest)])", "np.hstack([vel, rest])", "the resting components move"),
    Mutant("trajectory", "path.tangent(s) * (dS * ph.arc_length)[:, None]", "path.tangent(s) * dS[:, None]", "path speed without δ"),
    Mutant("trajectory", "s = ph.arc_start + S * ph.arc_length", "s = ph.arc_start + rho * ph.arc_length", "path progress linear in ρ"),
    # certificate: the continuous accounting and the hold
    Mutant("certificate", "shallow = np.minimum(depth[:-1], depth[1:])", "shallow = np.maximum(depth[:-1], depth[1:])", "a step safe if either end is deep"),
    Mutant("certificate", "safe = shallow[k] >= error_radius(mission, V)", "safe = shallow[k] >= 0.0", "no error radius"),
    Mutant("certificate", "return math.sqrt(2.0 * V) if", "return math.sqrt(V) if", "tracked radius √V"),
    Mutant("certificate", "else 2.0 * math.sqrt(V)", "else math.sqrt(2.0 * V)", "worst-case radius √(2V)"),
    Mutant("certificate", "Certificate(t, V_bar, with_gps, float(mission.V_u - V_bar.max()))", "Certificate(t, V_bar, with_gps, float(mission.V_u - V_bar[-1]))", "margin at the end only"),
    Mutant("certificate", "down = math.exp(-r.lambda_a * h)", "down = math.exp(-2.0 * r.lambda_a * h)", "decay twice too fast"),
    Mutant("certificate", "b = r.gbar * (1.0 + math.sqrt(n))", "b = r.gbar", "hold: sign term's √n dropped"),
    Mutant("certificate", "floor = (c + math.sqrt(c * c + 4.0 * ell * kappa * b * b)) / (2.0 * ell)", "floor = (c + math.sqrt(c * c + 4.0 * ell * kappa * b * b)) / (4.0 * ell)", "hold: floor halved"),
    Mutant("certificate", "return rho + 0.5 * self.period**2 * self.alpha_gamma * self.k2_norm * rho + drive", "return rho", "hold: e2 only at the samples"),
    Mutant("certificate", "return 0.5 * self.period**2 * (self.alpha_gamma * speed + accel)", "return 0.25 * self.period**2 * (self.alpha_gamma * speed + accel)", "hold: e2 drive halved"),
    Mutant("certificate", "rho = lfilter([0.0, 1.0], [1.0, -loop.theta], drive)", "rho = lfilter([0.0, 1.0], [1.0, -0.5 * loop.theta], drive)", "hold: e2 forgets too fast"),
    Mutant("certificate", "back = math.ceil(hold.period / h - 1e-9)", "back = 0", "hold: GPS flag not sampled"),
    Mutant("certificate", "radius = worst + e2[k] if tracked", "radius = worst if tracked", "hold: radius without e2"),
    Mutant("certificate", "start = max(float(r1[k]), hold.floor)", "start = float(r1[k])", "hold: decay below the floor"),
    Mutant("certificate", "V_bar = 0.5 * r1**2 + 0.5 * e2**2", "V_bar = 0.5 * r1**2", "hold: V̄ without e2"),
    Mutant("certificate", "accel = np.maximum(np.maximum(accel[:-2], accel[1:-1]), accel[2:])", "accel = accel[1:-1]", "hold: peak acceleration not widened"),
    # validation: the design checks and the run checks
    Mutant("validation", 'level = mission.V_u if mission.design.exit_level == "free" else mission.V_l', "level = mission.V_l", "free exit judged at V_l"),
    Mutant("validation", "V = r.decay(V, ph.duration)", "V = r.growth(V, ph.duration)", "A phases grow"),
    Mutant("validation", "allowed = r.dt_u_max(V)", "allowed = r.dt_u_max(r.V_l)", "(19) from V_l, not the carried V̄"),
    Mutant("validation", "for q in phases if q.cycle == ph.cycle and q.kind != \"A\"]", "for q in phases if q.cycle == ph.cycle and q.kind == \"U1\"]", "(19) on U1 alone"),
    Mutant("validation", "axis=1)) / h))", "axis=1)) / (2 * h)))", "speed halved"),
    Mutant("validation", "pos[2:] - 2.0 * pos[1:-1] + pos[:-2]", "pos[2:] - pos[1:-1]", "acceleration by a first difference"),
    Mutant("validation", "velocity - full[1:-1] @ A.T", "velocity + full[1:-1] @ A.T", "u = ẋ̄_d + A x̄_d"),
    Mutant("validation", "need = 2.0 * math.sqrt(mission.V_u)", "need = math.sqrt(mission.V_u)", "cushion 2√V_u halved"),
    Mutant("validation", "if inner and t[b] - t[a] < FLICKER and merged:", "if t[b] - t[a] < FLICKER and merged:", "the last stay can be a flicker"),
    Mutant("validation", "bound = r.dt_u_max(s.V_start)", "bound = r.dt_u_max(r.V_l)", "stay in X_u judged from V_l"),
    Mutant("validation", "margin = s.duration - bound", "margin = bound - s.duration", "stay in X_a inverted"),
    Mutant("validation", "return Check(name, bool(margin >= -_TOL * scale)", "return Check(name, bool(margin >= -_TOL * scale - 1e-3)", "checks tolerate 1e-3"),
    Mutant("validation", 'checks.append(_check("path_coverage", coverage - 1.0,', 'checks.append(_check("path_coverage", coverage - 0.9,', "90 % coverage passes"),
    Mutant("validation", "first_exit = next((s.t0 for s in periods if not s.with_gps), 0.0)", "first_exit = 0.0", "max V counted from t = 0"),
    Mutant("validation", "tol = 2.0 * math.sqrt(mission.V_u)", "tol = 4.0 * math.sqrt(mission.V_u)", "path covered within twice the radius"),
    Mutant("validation", "float(cert.V_bar[certain[-1] + 1])", "float(cert.V_bar[certain[-1]])", "free exit level one step early"),
    Mutant("validation", "float(cert.V_bar[certain[-1] + 1])", "float(cert.V_bar[certain[0] + 1])", "free exit level at the first certain step of A"),
    Mutant("validation", "return [ph.V_end for ph in a_phases]", "return [ph.V_start for ph in a_phases]", "free exit level of the paper's accounting at A's start"),
    Mutant("validation", "level = levels[min(k, len(levels) - 1)] if levels", "level = levels[min(k + 1, len(levels) - 1)] if levels", "stay in X_a judged at the next cycle's level"),
    Mutant("validation", "elif i < len(periods) - 1:", "elif i < len(periods):", "the open last stay in X_a judged"),
    Mutant("validation", "float(np.min(-mission.gps.signed_distance(cushions)))", "float(np.max(-mission.gps.signed_distance(cushions)))", "cushion depth of the deepest cushion"),
    Mutant("validation", 'elif ph.kind in ("U1", "U2"):', 'elif ph.kind == "U2":', "U1 not checked outside X_a"),
    # falsify: the signals searched and their scores
    Mutant("falsify", "return lo + (hi - lo) * y", "return (hi - lo) * y", "box signal without its lower end"),
    Mutant("falsify", "z = 2.0 * y - 1.0", "z = y - 1.0", "ball: only the negative half-cube"),
    Mutant("falsify", "z / np.maximum(norm, 1.0)", "z / norm", "ball: every candidate pushed onto the sphere"),
    Mutant("falsify", 'ratio[i] = summary["max_V_ratio"]', 'ratio[i] = summary["max_V"]', "V/V_u without the division"),
    Mutant("falsify", 'overrun[i] = -min((row["margin"]', 'overrun[i] = min((row["margin"]', "overrun of the wrong sign"),
    Mutant("falsify", "- cert.V_bar)) / mission.V_u", "- cert.V_bar)) / mission.V_l", "excess over V̄ scaled by V_l"),
    Mutant("falsify", "return self.excess <= 1e-9", "return self.excess <= 1e-3", "V above V̄ by 1e-3 V_u tolerated"),
    Mutant("falsify", "self.overrun > TOLERANCE or not self.within_certified_bound", "self.overrun > TOLERANCE", "failed ignores the certified bound"),
    Mutant("falsify", 'verdict = "FAILED" if result.failed else "passed"', 'verdict = "FAILED" if not result.failed else "passed"', "verdict inverted"),
    # phases: the planned bound
    Mutant("phases", "tau = np.maximum(t[sel] - ph.t0, 0.0)", "tau = np.maximum(1.05 * (t[sel] - ph.t0), 0.0)", "Design.bound: elapsed time scaled by 1.05"),
    Mutant("phases", 'index = np.clip(np.searchsorted(starts, t, side="right") - 1,', 'index = np.clip(np.searchsorted(starts, t, side="right"),', "Design.bound: the next phase's law"),
    Mutant("phases", "out[after] = rates.decay(self.phases[-1].V_end, t[after] - end)", "out[after] = rates.growth(self.phases[-1].V_end, t[after] - end)", "Design.bound grows after the mission"),
    # model: a checked replace
    Mutant("model", "data = copy.deepcopy(self.raw) if", "data = copy.copy(self.raw) if", "Mission.replace: a shallow copy"),
    # hold: the certified NLP's allowance for the digital loop
    Mutant("hold", "radius.loop.e2_bound(d.v_max, d.a_max)", "radius.loop.e2_bound(d.a_max, d.v_max)", "a priori ‖e2‖ bound: v_max and a_max swapped"),
    Mutant("hold", "return 0.5 * self.e2**2", "return self.e2**2", "hold_V = e2² (no ½)"),
    Mutant("hold", "return keeps_hold(mission) and mission.design.a_max is None", "return keeps_hold(mission) and mission.design.a_max is not None", "e2 from the reference when a_max is set"),
    Mutant("hold", 'return mission.design.certified and mission.simulation.loop == "digital"', 'return mission.simulation.loop == "digital"', "uncertified designs keep the hold"),
    Mutant("hold", "if loop is not None and not math.isfinite(loop.floor):", "if False:", "a too slow loop not refused"),
    Mutant("hold", "decay = decay_law(rates(mission).lambda_a, loop)", "decay = decay_law(rates(mission).lambda_a, None)", "digital decay without the floor"),
    Mutant("hold", "e2 = 0.0 if e2_from_reference(mission) else", "e2 = 0.0 if not e2_from_reference(mission) else", "a priori bound dropped when a_max is set"),
    Mutant("hold", "Radius(error_radius(mission, 1.0), decay,", "Radius(error_radius(mission, 0.5), decay,", "radius scale at V = ½"),
    # outputs: which folders are designer's, and the error log
    Mutant("outputs", "if path.is_symlink() or not path.is_dir():", "if not path.is_dir():", "is_results_folder without its symlink check"),
    Mutant("outputs", "return all(entry.name in KNOWN_FILES for entry", "return any(entry.name in KNOWN_FILES for entry", "results folder: any for all"),
    Mutant("outputs", "or (dest.force and full.is_dir() and not full.is_symlink())", "or (full.is_dir() and not full.is_symlink())", "error log into a user's folder without --force"),
    Mutant("outputs", "if writable or not os.path.lexists(full):", "if writable or not os.path.exists(full):", "error log replaces a dangling link"),
    Mutant("outputs", "if entry.is_dir() and not entry.is_symlink():", "if entry.is_dir():", "a kept link to a folder copied as a folder"),
    Mutant("outputs", 'if match["kind"] == "old" and not os.path.lexists(full):', 'if match["kind"] == "old":', "an old version moved back over the result"),
    Mutant("outputs", "time.time() - entry.lstat().st_mtime > LEGACY_AGE", "time.time() - entry.lstat().st_mtime < LEGACY_AGE", "fresh legacy leftovers removed, old ones kept"),
    Mutant("outputs", "_keep(full, new, set(os.listdir(new)) | set(owned))", "_keep(full, new, set(os.listdir(new)))", "owned files not written again are kept"),
    # the NLP's constraint groups (designer/planning/optimise/constraints.py)
    Mutant("constraints", "PEAK_ACCEL * norm(b - a) / c.a_max)", "PEAK_ACCEL * norm(b - a) / (c.a_max / 0.95))", "a_max on straight segments scaled by 0.95"),
    Mutant("constraints", "((c.delta * S(rho, 2)) ** 2", "((0.5 * c.delta * S(rho, 2)) ** 2", "the arc's S″ halved"),
    Mutant("constraints", "k = PEAK_RATE * (1.0 + MARGIN)", "k = 1.8 * (1.0 + MARGIN)", "peak speed 1.8 for 15/8"),
    Mutant("constraints", 'start = decay.floored(math.log(V_l) if exit_level == "fixed" else certain)', "start = decay.floored(math.log(V_l))", "(19) from V_l whatever the exit level"),
    Mutant("constraints", "exp(0.5 * ell_in - d.rate * (t - h))", "exp(ell_in - d.rate * (t - h))", "certified radius ∝ V̄ instead of √V̄"),
    Mutant("constraints", "c.ell_exit - c.ell_in + law.lambda_a * c.T_A", "c.ell_exit - c.ell_in + 2.0 * law.lambda_a * c.T_A", "decay in A twice too fast"),
    Mutant("constraints", "u_T = -ca.mtimes(ca.DM(A), full) * T", "u_T = ca.mtimes(ca.DM(A), full) * T", "u = ẋ̄_d + A x̄_d"),
]

#: Tried and left out as equivalent: the phase lookup's ``side="left"`` (at a joint both phases give
#: the same point and a zero velocity: the reference is C²) and dropping the ``rho > 1`` mask of
#: ẋ̄_d (S′ is clipped to 0 there anyway); in exit_levels, certain steps of earlier cycles counted
#: (``ends > 0``: the last certain step of an A lies in that A); in outputs, a kept link hard-linked
#: instead of re-made (Linux's link(2) links the symlink itself, not its target).



def run(mutants: list[Mutant], timeout: float) -> list[tuple[Mutant, str, float]]:
    out = []
    with tempfile.TemporaryDirectory(prefix="mutation-") as tmp:
        copy = Path(tmp) / "tree"
        copy.mkdir()
        for part in ("designer", "tests", "problems"):
            shutil.copytree(ROOT / part, copy / part, ignore=shutil.ignore_patterns("__pycache__", ".hypothesis"))
        env = {**os.environ, "PYTHONPATH": str(copy)}  # the copy's package, not an installed one
        for module in dict.fromkeys(m.module for m in mutants):  # the unmutated copy must pass first
            try:
                proc = subprocess.run([sys.executable, "-m", "pytest", tests_of(module), "-x", "-q", "-p", "no:cacheprovider", "--hypothesis-seed=0"],
                                      cwd=copy, env=env, capture_output=True, timeout=timeout)
            except subprocess.TimeoutExpired:
                raise SystemExit(f"the tests of {module} take more than --timeout {timeout:g} s without any mutation: raise it") from None
            if proc.returncode != 0:
                raise SystemExit(f"the tests of {module} fail without any mutation:\n{proc.stdout.decode()[-2000:]}")
        for m in mutants:
            path = copy / "designer" / source(m.module)
            original = path.read_text()
            if original.count(m.old) != 1:
                out.append((m, f"NOT APPLIED ({original.count(m.old)} matches)", 0.0))
                continue
            path.write_text(original.replace(m.old, m.new))
            start = time.perf_counter()
            try:
                proc = subprocess.run([sys.executable, "-m", "pytest", tests_of(m.module), "-x", "-q", "-p", "no:cacheprovider", "--hypothesis-seed=0"],
                                      cwd=copy, env=env, capture_output=True, timeout=timeout)
                fate = "killed" if proc.returncode != 0 else "SURVIVED"
            except subprocess.TimeoutExpired:
                fate = "killed (timeout)"
            finally:
                path.write_text(original)
            out.append((m, fate, time.perf_counter() - start))
            print(f"  {fate:<18} {time.perf_counter() - start:6.1f} s  {m.module:<12} {m.what}", flush=True)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    modules = sorted({m.module for m in MUTANTS})
    parser.add_argument("--module", action="append", choices=modules, help="only this module's mutants (repeatable; run in the order given)")
    parser.add_argument("--match", help="only the mutants whose description contains this text")
    parser.add_argument("--list", action="store_true", help="list the mutants (flagging any that no longer apply) and stop")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per test run (a timeout counts as killed)")
    args = parser.parse_args()
    mutants = [m for m in MUTANTS if (args.module is None or m.module in args.module) and (args.match or "") in m.what]
    if args.module:  # in the order asked for (the slow modules last, or first)
        mutants.sort(key=lambda m: args.module.index(m.module))
    if args.list:
        for m in mutants:  # and whether each still applies to the working tree
            count = (ROOT / "designer" / source(m.module)).read_text().count(m.old)
            print(f"{m.module:<12} {'' if count == 1 else f'NOT APPLICABLE ({count} matches) '}{m.what}")
        return
    results = run(mutants, args.timeout)
    print()
    total_killed = total = 0
    for module in dict.fromkeys(m.module for m in mutants):
        mine = [(m, f) for m, f, _ in results if m.module == module and not f.startswith("NOT")]
        if not mine:
            continue
        killed = sum(f.startswith("killed") for _, f in mine)
        total_killed, total = total_killed + killed, total + len(mine)
        print(f"{module:<12} {killed}/{len(mine)} killed ({100 * killed / len(mine):.0f} %)")
        for m, f in mine:
            if f == "SURVIVED":
                print(f"    survivor: {m.what}")
    missing = [m for m, f, _ in results if f.startswith("NOT")]
    for m in missing:
        print(f"    not applied: {m.module}: {m.what}")
    if total:
        print(f"total        {total_killed}/{total} killed ({100 * total_killed / total:.0f} %)")


if __name__ == "__main__":
    main()
