"""Mutation testing of the proof's modules: plant one plausible bug at a time, see if the tests notice.

    python bench/mutation.py [--module dwell] [--list] [--timeout 600]

Each mutation is a single-line edit (an exact substring of the module, replaced) that a tired
engineer could make: a sign, a factor of two, min for max, a dropped term, an off-by-one. The
package and its tests are copied to a temporary folder; each mutant is applied to the copy, the
test modules concerned are run there (``pytest -x``, hypothesis seeded: a flaky property test
must not count as a kill), and the copy restored; the unmutated copy must pass first. A mutant is killed
when the tests fail (or time out). Prints each mutant's fate and the kill rate per module; a
survivor is either a missing test or an equivalent mutant (the docstring of the list says which
ones are known to be equivalent). Never asserts: it is a measurement, like the benchmarks.

The NLP's constraint groups (designer/planning/optimise/constraints.py) are mutated too; their tests
(tests/test_optimise.py) solve many NLPs, so ``--module constraints`` takes minutes per mutant.
"""

from __future__ import annotations

import argparse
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
    module: str  # designer/<module>.py
    old: str  # an exact substring of the module, found exactly once
    new: str
    what: str


TESTS = {
    "dwell": ["tests/test_dwell.py"],
    "trajectory": ["tests/test_trajectory.py"],
    "certificate": ["tests/test_certificate.py"],
    "validation": ["tests/test_validation.py"],
    "constraints": ["tests/test_constraints.py", "tests/test_optimise.py"],
}

#: Where each module lives under designer/.
FILES = {"dwell": "planning/dwell.py", "trajectory": "planning/trajectory.py", "certificate": "prove/certificate.py",
         "validation": "prove/validation.py", "constraints": "planning/optimise/constraints.py"}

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
    # the NLP's constraint groups (designer/planning/optimise/constraints.py; tests/test_optimise.py is slow)
    Mutant("constraints", "PEAK_ACCEL * norm(b - a) / c.a_max)", "PEAK_ACCEL * norm(b - a) / (c.a_max / 0.95))", "a_max on straight segments scaled by 0.95"),
    Mutant("constraints", "((c.delta * S(rho, 2)) ** 2", "((0.5 * c.delta * S(rho, 2)) ** 2", "the arc's S″ halved"),
    Mutant("constraints", "k = PEAK_RATE * (1.0 + MARGIN)", "k = 1.8 * (1.0 + MARGIN)", "peak speed 1.8 for 15/8"),
    Mutant("constraints", 'start = math.log(V_l) if exit_level == "fixed" else certain', "start = math.log(V_l)", "(19) from V_l whatever the exit level"),
    Mutant("constraints", "+ 0.5 * (c.ell_in - lambda_a * rho_j * c.T_A)", "+ (c.ell_in - lambda_a * rho_j * c.T_A)", "certified radius ∝ V̄ instead of √V̄"),
    Mutant("constraints", "c.ell_exit - c.ell_in + law.lambda_a * c.T_A", "c.ell_exit - c.ell_in + 2.0 * law.lambda_a * c.T_A", "decay in A twice too fast"),
    Mutant("constraints", "u_T = -ca.mtimes(ca.DM(A), full) * T", "u_T = ca.mtimes(ca.DM(A), full) * T", "u = ẋ̄_d + A x̄_d"),
]

#: Tried and left out as equivalent: the phase lookup's ``side="left"`` (at a joint both phases give
#: the same point and a zero velocity: the reference is C²) and dropping the ``rho > 1`` mask of
#: ẋ̄_d (S′ is clipped to 0 there anyway).



def run(mutants: list[Mutant], timeout: float) -> list[tuple[Mutant, str, float]]:
    out = []
    with tempfile.TemporaryDirectory(prefix="mutation-") as tmp:
        copy = Path(tmp) / "tree"
        copy.mkdir()
        for part in ("designer", "tests", "problems"):
            shutil.copytree(ROOT / part, copy / part, ignore=shutil.ignore_patterns("__pycache__", ".hypothesis"))
        for module in sorted({m.module for m in mutants}):  # the unmutated copy must pass first
            proc = subprocess.run([sys.executable, "-m", "pytest", *TESTS[module], "-x", "-q", "-p", "no:cacheprovider", "--hypothesis-seed=0"],
                                  cwd=copy, capture_output=True, timeout=timeout)
            if proc.returncode != 0:
                raise SystemExit(f"the tests of {module} fail without any mutation:\n{proc.stdout.decode()[-2000:]}")
        for m in mutants:
            path = copy / "designer" / FILES[m.module]
            original = path.read_text()
            if original.count(m.old) != 1:
                out.append((m, f"NOT APPLIED ({original.count(m.old)} matches)", 0.0))
                continue
            path.write_text(original.replace(m.old, m.new))
            start = time.perf_counter()
            try:
                proc = subprocess.run([sys.executable, "-m", "pytest", *TESTS[m.module], "-x", "-q", "-p", "no:cacheprovider", "--hypothesis-seed=0"],
                                      cwd=copy, capture_output=True, timeout=timeout)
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
    parser.add_argument("--module", choices=sorted(TESTS), help="only this module's mutants")
    parser.add_argument("--list", action="store_true", help="list the mutants and stop")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per test run (a timeout counts as killed)")
    args = parser.parse_args()
    mutants = [m for m in MUTANTS if args.module in (None, m.module)]
    if args.list:
        for m in mutants:
            print(f"{m.module:<12} {m.what}")
        return
    results = run(mutants, args.timeout)
    print()
    total_killed = total = 0
    for module in TESTS:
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
