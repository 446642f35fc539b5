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
    Mutant("certificate", "return rho + 0.5 * h2 * self.alpha_gamma * (self.k2_norm * rho + speed) + 0.125 * h2 * accel", "return rho", "hold: e2 only at the samples"),
    Mutant("certificate", "(self.k2_norm * rho + speed) + 0.125 * h2 * accel", "(self.k2_norm * rho + speed)", "hold: e2 without the chord's a h²/8"),
    Mutant("certificate", "return 0.5 * self.period**2 * self.alpha_gamma * speed", "return 0.25 * self.period**2 * self.alpha_gamma * speed", "hold: e2 drive halved"),
    Mutant("certificate", "rho = lfilter([0.0, 1.0], [1.0, -loop.theta], loop.drive(speed))", "rho = lfilter([0.0, 1.0], [1.0, -0.5 * loop.theta], loop.drive(speed))", "hold: e2 forgets too fast"),
    Mutant("certificate", "back = math.ceil(hold.period / h - 1e-9)", "back = 0", "hold: GPS flag not sampled"),
    Mutant("heldpass", "return worst + e if tracked else", "return worst if tracked else", "hold: radius without e2"),
    Mutant("heldpass", "best = max(r1, hold.floor)", "best = r1", "hold: decay below the floor"),
    Mutant("certificate", "V_bar = 0.5 * r1**2 + 0.5 * e2**2", "V_bar = 0.5 * r1**2", "hold: V̄ without e2"),
    Mutant("certificate", "wide = np.maximum(np.maximum(step[np.maximum(i - 1, 0) - j0], step[i - j0]), step[np.minimum(i + 1, n - 1) - j0])", "wide = step[i - j0]", "hold: peak acceleration not widened"),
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
    Mutant("falsify", "return dist.low + (dist.high - dist.low) * y", "return (dist.high - dist.low) * y", "box signal without its lower end"),
    Mutant("falsify", "z = 2.0 * y - 1.0", "z = y - 1.0", "ball: only the negative half-cube"),
    Mutant("falsify", "z / np.maximum(np.linalg.norm(z, axis=-1, keepdims=True), 1.0)", "z / np.linalg.norm(z, axis=-1, keepdims=True)", "ball: every candidate pushed onto the sphere"),
    Mutant("falsify", 'out[0][a + i] = summary["max_V_ratio"]', 'out[0][a + i] = summary["max_V"]', "V/V_u without the division"),
    Mutant("falsify", 'out[1][a + i] = -min((row["margin"]', 'out[1][a + i] = min((row["margin"]', "overrun of the wrong sign"),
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
    Mutant("hold", "return 0.5 * (self.e2 if self.dwell_e2 is None else self.dwell_e2) ** 2", "return (self.e2 if self.dwell_e2 is None else self.dwell_e2) ** 2", "hold_V = e2² (no ½)"),
    Mutant("hold", "return keeps_hold(mission) and mission.design.a_max is None", "return keeps_hold(mission) and mission.design.a_max is not None", "e2 from the reference when a_max is set"),
    Mutant("hold", 'return mission.design.certified and mission.simulation.loop == "digital"', 'return mission.simulation.loop == "digital"', "uncertified designs keep the hold"),
    Mutant("hold", "if loop is not None and loop.too_slow:", "if False:", "a too slow loop not refused"),
    Mutant("hold", "if lag is not None and not math.isfinite(e2):", "if False:", "a vehicle too weak for the lag not refused"),
    Mutant("hold", "decay = decay_law(rates(mission).lambda_a, loop)", "decay = decay_law(rates(mission).lambda_a, None)", "digital decay without the floor"),
    Mutant("hold", "e2 = 0.0 if e2_from_reference(mission) else", "e2 = 0.0 if not e2_from_reference(mission) else", "a priori bound dropped when a_max is set"),
    Mutant("hold", "Radius(error_radius(mission, 1.0), decay,", "Radius(error_radius(mission, 0.5), decay,", "radius scale at V = ½"),
    # outputs: which folders are designer's, and the error log
    Mutant("ownership", "stat.S_ISDIR(os.lstat(path).st_mode) and", "path.is_dir() and", "is_results_folder without its symlink check"),
    Mutant("ownership", "stat.S_ISREG(os.lstat(path / MARKER).st_mode)", "os.path.lexists(path / MARKER)", "a marker that is a folder or a link marks"),
    Mutant("ownership", "return want is not None and record(Path(folder) / name) == want", "return want is not None", "a file changed since designer wrote it counts as designer's"),
    Mutant("ownership", 'if text.startswith(_LEGACY_NOTE) and "\\n{" not in text:', "if text.startswith(_LEGACY_NOTE):", "a marker with records read as an old one"),
    Mutant("ownership", "if isinstance(name, str) and \"/\" not in name and", "if isinstance(name, str) and", "a marker entry with a path recorded"),
    Mutant("outputs", "or (dest.force and full.is_dir() and not full.is_symlink())", "or (full.is_dir() and not full.is_symlink())", "error log into a user's folder without --force"),
    Mutant("outputs", "if entry.is_dir(follow_symlinks=False):", "if entry.is_dir():", "a kept link to a folder copied as a folder"),
    Mutant("outputs", 'if match["kind"] == "old" and not os.path.lexists(full):', 'if match["kind"] == "old":', "an old version moved back over the result"),
    Mutant("outputs", 'temp_owner(entry) != int(match["pid"]) or _alive', "_alive", "a leftover-named folder without designer's temporary marker removed"),
    Mutant("outputs", 'or _alive(int(match["pid"])):', ":", "a live process's temporary folder removed"),
    Mutant("outputs", "drop |= {name for name in owned if is_designers(full, name, before)}", "drop |= set()", "owned files not written again are kept"),
    Mutant("outputs", "if entries and not force and not is_results_folder(path):", "if entries and not force:", "designer's own results folder refused without --force"),
    # the NLP's constraint groups (designer/planning/optimise/constraints.py)
    Mutant("constraints", "PEAK_ACCEL * norm(b - a) / c.a_max)", "PEAK_ACCEL * norm(b - a) / (c.a_max / 0.95))", "a_max on straight segments scaled by 0.95"),
    Mutant("constraints", "((c.delta * S(rho, 2)) ** 2", "((0.5 * c.delta * S(rho, 2)) ** 2", "the arc's S″ halved"),
    Mutant("constraints", "k = PEAK_RATE * (1.0 + MARGIN)", "k = 1.8 * (1.0 + MARGIN)", "peak speed 1.8 for 15/8"),
    Mutant("constraints", 'start = decay.floored(math.log(V_l) if exit_level == "fixed" else certain)', "start = decay.floored(math.log(V_l))", "(19) from V_l whatever the exit level"),
    Mutant("constraints", "exp(0.5 * ell_in - d.rate * (t - h - d.lag))", "exp(ell_in - d.rate * (t - h - d.lag))", "certified radius ∝ V̄ instead of √V̄"),
    Mutant("constraints", "c.ell_exit - c.ell_in + law.lambda_a * c.T_A", "c.ell_exit - c.ell_in + 2.0 * law.lambda_a * c.T_A", "decay in A twice too fast"),
    Mutant("constraints", "u_T = -ca.mtimes(ca.DM(A), full) * T", "u_T = ca.mtimes(ca.DM(A), full) * T", "u = ẋ̄_d + A x̄_d"),
    # components: the held correction component by component (designer/prove/components.py)
    Mutant("components", "beta = np.exp(a * h) - k * phi", "beta = np.exp(a * h) - k * h", "β with h for φ(h)"),
    Mutant("components", "floor = float(np.sqrt(np.sum((2.0 * r.gbar * phi) ** 2)))", "floor = float(np.sqrt(np.sum((r.gbar * phi) ** 2)))", "R_c without the 2"),
    Mutant("components", "self.beta ** (2.0 * np.asarray(periods, float)) * start**2", "self.beta ** np.asarray(periods, float) * start**2", "within: β^j for β^{2j}"),
    Mutant("components", "return max(math.sqrt(window**2 + self.floor**2), self.entry)", "return max(window, self.entry)", "entering: the straddling period's R_c dropped"),
    Mutant("components", "if np.any(beta < 0.0) or np.any(beta >= 1.0):", "if np.any(beta >= 1.0):", "a negative β accepted"),
    Mutant("components", "if r.grow < 0.0:", "if False:", "a negative growth rate accepted"),
    Mutant("components", "if np.any(A != np.diag(np.diag(A))) or np.any(", "if np.any(", "a non-diagonal A accepted"),
    Mutant("components", "return -math.log(self.beta) / self.period if", "return -math.log(self.beta) / (2.0 * self.period) if", "rate halved"),
    Mutant("components", "Rc2 = (2.0 * r.gbar * _phi(a, s)) ** 2", "Rc2 = (r.gbar * _phi(a, s)) ** 2", "r_*: R_c(s) without the 2"),
    Mutant("components", "lo, hi = (lo, mid) if holds(mid) else (mid, hi)", "lo, hi = (mid, hi) if holds(mid) else (lo, mid)", "r_*: bisection inverted"),
    # lag: what a lagged vehicle adds to ‖e2‖ (designer/prove/lag.py)
    Mutant("lag", "Phi[:, :n] += E[:, 2 * n : 3 * n]", "Phi[:, :n] += 0.0", "the held δ_k not folded into δ"),
    Mutant("lag", "[Z, -I / tau, -(A + k2) / tau, -I / tau, I],", "[Z, -I / tau, -(A + k2) / tau, -I / tau, I / tau],", "φ's drive divided by τ"),
    Mutant("lag", "return self.gamma * d_s + h * self.gamma * (M + self.level)", "return self.gamma * d_s + h * (M + self.level)", "Grönwall without γ"),
    Mutant("lag", "if saturation and self.command_gap(speed, accel, e2_hold) > self.tau * self.a_max:", "if saturation and self.command_gap(speed, accel, e2_hold) > self.a_max:", "saturation judged against a_max for τ·a_max"),
    Mutant("lag", "return self.gap.bound(*inputs) + self.level + self.tau * inputs[1]", "return self.gap.bound(*inputs) + self.tau * inputs[1]", "command gap W without B"),
    Mutant("lag", "return self.level, accel + self.alpha * speed, self.jump", "return self.level, accel, self.jump", "Q without α v"),
    Mutant("lag", "float(g.sum() + x * tail * own[0].sum())", "float(g.max() + x * tail * own[0].sum())", "level gain: the largest term for the sum"),
    Mutant("lag", "math.sqrt(2.0 * mission.V_u) + gbar * math.sqrt(n)", "math.sqrt(2.0 * mission.V_u) + gbar", "B: ḡ for ḡ√n"),
    Mutant("lag", "M = max(self.m.bound(*inputs), self.level + self.closed * d_s + self.tau * inputs[1])", "M = self.m.bound(*inputs)", "M: m's drift target dropped"),
    Mutant("lag", "de2 = h * self.k2_norm * e2_hold + 0.5", "de2 = 0.5", "D: Δe2 without h‖k2‖E"),
    # confidence: the Clopper–Pearson bound (designer/prove/confidence.py)
    Mutant("confidence", "beta.ppf(confidence, failures + 1, runs - failures)", "beta.ppf(confidence, failures + 1, runs - failures + 1)", "Beta(k + 1, n − k + 1)"),
    Mutant("confidence", "beta.ppf(confidence, failures + 1", "beta.ppf(1.0 - confidence, failures + 1", "the lower quantile"),
    Mutant("confidence", "if failures == runs:", "if False:", "every run failed: no bound of 1"),
    Mutant("confidence", "n = max(1, math.ceil(", "n = 1 + max(1, math.ceil(", "runs needed: one too many"),
    Mutant("confidence", "if not 0.0 < value < 1.0:", "if not 0.0 <= value <= 1.0:", "probability 0 or 1 accepted"),
    Mutant("confidence", "if not 0 <= failures <= runs or runs < 1:", "if not 0 <= failures or runs < 1:", "more failures than runs accepted"),
    # assessment: the certificate a design claims (designer/prove/assessment.py)
    Mutant("assessment", "return cert if self.design.certified and cert is not None", "return cert if cert is not None", "an uncertified design claims its certificate"),
    Mutant("assessment", "and cert is not None and cert.certified else None", "and cert is not None else None", "a negative margin claims its certificate"),
    Mutant("assessment", "if design.certified or certify_any else None", "if certify_any else None", "a certified design assessed without its certificate"),
    # processes: the disturbance processes (designer/simulation/processes.py)
    Mutant("processes", "a = math.exp(-dt / tau)", "a = math.exp(-dt * tau)", "OU pole e^{−dt·τ}"),
    Mutant("processes", "drive[1:] *= math.sqrt(1.0 - a * a)", "drive[1:] *= 1.0 - a", "OU innovation scale 1 − a"),
    Mutant("processes", "drive[1:] *= math.sqrt(1.0 - a * a)", "drive *= math.sqrt(1.0 - a * a)", "OU not started from its stationary law"),
    Mutant("processes", "gap = rng.exponential(1.0 / rate, 64)", "gap = rng.exponential(rate, 64)", "Poisson gaps of mean rate, not 1/rate"),
    Mutant("processes", "return _held(rng.uniform(low, high, n), out)", "return _white(low, high, rng, out)", "constant redrawn every step"),
    Mutant("processes", "cdf = np.cumsum([w for _, w in process.weights])", "cdf = np.cumsum([1.0 for _ in process.weights])", "mixture ignores its weights"),
    Mutant("processes", "    ndtr(z, out=z)\n", "", "OU mapped without Φ"),
    Mutant("processes", " or abs(sum(probabilities) - 1.0) > 1e-9", "", "weights not summing to 1 accepted"),
    Mutant("processes", 'kind=override or (process.kind if named else "mixture")', "kind=override or process.kind", "validate keeps white noise when the file names no process"),
    # degenerate: hop cycles of an elastic solve (designer/planning/optimise/degenerate.py)
    Mutant("degenerate", "return np.flatnonzero(delta < MIN_ARC)", "return np.flatnonzero(delta < 0.1 * MIN_ARC)", "degenerate below 0.1 mm"),
    Mutant("degenerate", "if drop.size == 0 or drop.size == attempt.cycles:", "if drop.size == 0:", "a start of no cycles rebuilt"),
    Mutant("degenerate", "if pinned is not None and hops and all(hops):", "if pinned is not None and hops and any(hops):", "one hop-free solve ignored"),
    Mutant("degenerate", "pin {pinned - min(hops)} cycles", "pin {pinned - 1} cycles", "the count to pin: one fewer, not fewer by the hops"),
    # fillet: clothoid-rounded corners (designer/geometry/fillet.py)
    Mutant("fillet", "float(X + Y * math.tan(turn / 2.0))", "float(X + Y * math.tan(turn))", "tangent distance with tan θ"),
    Mutant("fillet", "half, c = turn * r, 1.0 / (turn * r * r)", "half, c = turn * r, 1.0 / (turn * r)", "clothoid sharpness 1/(θr)"),
    Mutant("fillet", "share = 0.5 * lens", "share = lens", "a shared segment given whole to both corners"),
    Mutant("fillet", "r = min(self.radius, min(share[v - 1], share[v % m]) / g)", "r = self.radius", "radius never fitted to short segments"),
    Mutant("fillet", "r * math.hypot(X1 - g, Y1)", "r * math.hypot(X1, Y1)", "deviation measured from the tangent point"),
    Mutant("fillet", "sign = -1.0 if (k // 2) % 2 else 1.0", "sign = -1.0 if k % 2 else 1.0", "Fresnel series signs by parity"),
    Mutant("fillet", "term = term * u / k", "term = term * u / (k + 1)", "Fresnel series: wrong factorial"),
    Mutant("fillet", "side = np.where(kind == EXIT, -1.0, 1.0)", "side = np.where(kind == EXIT, 1.0, -1.0)", "tangent's normal part of the wrong sign"),
    Mutant("fillet", 'return t["c"] * tau', 'return t["c"] * tau / 2.0', "curvature halved"),
    Mutant("fillet", "return v_max**2 / a_max", "return v_max / a_max", "default radius v/a"),
    Mutant("fillet", "out = out + ca.mtimes(u, sig)", "out = out + ca.mtimes(u, 0.5 * sig)", "CasADi point: lines at half length"),
    # peaks: what a vehicle must do to fly the reference (designer/planning/peaks.py)
    Mutant("peaks", "axis=1))) / (t[1] - t[0]))", "axis=1))) / (2.0 * (t[1] - t[0])))", "jerk halved"),
    Mutant("peaks", "kappa * (distance * smoother_step(rho, 1) / duration) ** 2", "kappa * distance * smoother_step(rho, 1) / duration", "normal acceleration κṡ for κṡ²"),
    Mutant("peaks", "np.max(np.hypot(tangential, normal))", "np.max(np.abs(tangential))", "segment peak without its normal part"),
    Mutant("peaks", "(corners > lo + 1e-9) & (corners < hi - 1e-9)", "(corners >= lo - 1e-9) & (corners <= hi + 1e-9)", "corners at an arc's ends counted"),
    Mutant("peaks", 'turning = np.einsum("ij,ij->i", units[:-1], units[1:]) < 1.0 - 1e-12', 'turning = np.einsum("ij,ij->i", units[:-1], units[1:]) < 0.0', "only turns over 90° are corners"),
    Mutant("peaks", "if path.closed and float(units[-1] @ units[0]) < 1.0 - 1e-12:", "if path.closed:", "a closed polyline's straight joint counted"),
    Mutant("peaks", "laps = np.arange(math.floor(lo / length) - 1, math.ceil(hi / length) + 2)", "laps = np.arange(0, 1)", "corners of other laps missed"),
    Mutant("peaks", "float(np.max(np.linalg.norm(v, axis=1)))", "float(np.max(np.abs(v)))", "speed as the largest component"),
    # geodetic: ENU to WGS-84 (designer/geometry/geodetic.py)
    Mutant("geodetic", "WGS84_E2 = WGS84_F * (2.0 - WGS84_F)", "WGS84_E2 = 2.0 * WGS84_F", "e² ≈ 2f"),
    Mutant("geodetic", "(N * (1.0 - WGS84_E2) + height) * np.sin(phi)", "(N + height) * np.sin(phi)", "ECEF z with N for N(1 − e²)"),
    Mutant("geodetic", "new = np.arctan2(z, p * (1.0 - WGS84_E2 * N / (N + h)))", "new = np.arctan2(z, p * (1.0 - WGS84_E2))", "Bowring without its height term"),
    Mutant("geodetic", "np.degrees(np.arctan2(y, x))", "np.degrees(np.arctan2(x, y))", "longitude atan2(x, y)"),
    Mutant("geodetic", "[-math.sin(phi) * math.cos(lam), -math.sin(phi) * math.sin(lam), math.cos(phi)]", "[math.sin(phi) * math.cos(lam), -math.sin(phi) * math.sin(lam), math.cos(phi)]", "north vector: a sign"),
    Mutant("geodetic", "np.asarray(enu, float) @ enu_rotation(lat0, lon0)", "np.asarray(enu, float) @ enu_rotation(lat0, lon0).T", "ENU rotation transposed"),
    Mutant("geodetic", "if not -89.0 < lat < 89.0:", "if not -90.0 <= lat <= 90.0:", "a pole accepted as origin"),
    Mutant("geodetic", "if not abs(alt) <= 1e5:", "if abs(alt) > 1e6:", "altitude bound 1000 km"),
    Mutant("geodetic", "done = np.max(np.abs(new - phi)) < 1e-13", "done = np.max(np.abs(new - phi)) < 1e-3", "iteration stops at a milliradian"),
    Mutant("geodetic", "if np.any(p < 1e3):", "if np.any(p < 0.0):", "points on the Earth's axis accepted"),
    # loop: the digital loop's chord feed-forward and the lag's (designer/simulation/loop.py)
    Mutant("loop", "ahead, _ = reference(design, mission.path, samples + h)", "ahead, _ = reference(design, mission.path, samples + 0.5 * h)", "chord over half the period"),
    Mutant("loop", "held = loop.sample(x, xh, xd_half[2 * k], chord[k // loop.every], on)", "held = loop.sample(x, xh, xd_half[2 * k], vd_half[2 * k], on)", "feed-forward ẋ̄_d(t_k), not the chord"),
    Mutant("loop", "samples = np.arange(t[:: mission.simulation.substeps].size + 1) * h", "samples = np.arange(t[:: mission.simulation.substeps].size + 1) * mission.simulation.dt", "chords at plant steps, not samples"),
    Mutant("loop", "phi = (chord[i + 1] - chord[i]) / h - chord[i] @ self.A.T", "phi = (chord[i + 1] - chord[i]) / h", "lag feed-forward without −A c"),
    Mutant("loop", "return held[0] + self.tau * phi, held[1]", "return held[0] + phi, held[1]", "lag feed-forward without τ"),
    Mutant("loop", "h = self.every * self.dt", "h = self.dt", "lag feed-forward over a plant step, not a period"),
    Mutant("loop", "v = held[0].copy() if v is None else v", "v = np.zeros_like(held[0]) if v is None else v", "the vehicle starts at rest, not at u(0)"),
    # quintic: the free junctions' blends and their proven peak bound (designer/planning/quintic.py)
    Mutant("quintic", "[0.0, 1.0, 0.0, -6.0, 8.0, -3.0],", "[0.0, 1.0, 0.0, -6.0, 8.0, -2.0],", "H1's top coefficient"),
    Mutant("quintic", "[0.0, 0.0, 0.5, -1.5, 1.5, -0.5],", "[0.0, 0.0, 1.0, -1.5, 1.5, -0.5],", "H2 without the ½ of the acceleration"),
    Mutant("quintic", "GRID_WEIGHT = (GRID[1] - GRID[0]) ** 2 / 8.0", "GRID_WEIGHT = (GRID[1] - GRID[0]) ** 2 / 16.0", "the lemma's weight h²/16"),
    Mutant("quintic", "math.comb(j, i) / math.comb(n, i) if i <= j else 0.0", "math.comb(j, i) / math.comb(n, i) if i < j else 0.0", "Bernstein matrix without its diagonal"),
    Mutant("quintic", "out = out[..., 1:] * np.arange(1, n)", "out = out[..., 1:]", "derivative without the power factors"),
    Mutant("quintic", "for c in row[-2::-1]:", "for c in row[-2:0:-1]:", "Horner's rule drops the constant"),
    Mutant("quintic", "table = THIRD_BERNSTEIN if derivative == 1 else FOURTH_BERNSTEIN", "table = FOURTH_BERNSTEIN if derivative == 1 else THIRD_BERNSTEIN", "curvature from the wrong derivative's table"),
    Mutant("quintic", "curvature = max(control_norms(", "curvature = min(control_norms(", "the least control point for the largest"),
    Mutant("quintic", "return float(np.max(np.linalg.norm(samples, axis=1)))", "return float(np.max(np.abs(samples)))", "peak speed as the largest component"),
    # junctions: the constraint rows of free junctions (designer/planning/optimise/junctions.py)
    Mutant("junctions", "margin = ACCEL_WEIGHT * (M[3] + 2.0 * kappa * (M[1] ** 2 + M[0] * M[2]))", "margin = ACCEL_WEIGHT * (M[3] + kappa * (M[1] ** 2 + M[0] * M[2]))", "U2's normal margin without its factor 2"),
    Mutant("junctions", "(kappa * _value(dd, float(r), 1) ** 2) ** 2", "(kappa * _value(dd, float(r), 1)) ** 2", "normal acceleration κσ′ for κσ′²"),
    Mutant("junctions", "margin = quintic.GRID_WEIGHT * _spread(dd, 3, magnitude)", "margin = quintic.GRID_WEIGHT * _spread(dd, 2, magnitude)", "speed margin from x″, not x‴"),
    Mutant("junctions", "(c.T_U1 * c.u_in) ** 2 * k_q", "c.T_U1 * c.u_in**2 * k_q", "U1's end acceleration scaled by T, not T²"),
    Mutant("junctions", "5.0 * c.delta - 2.0 * c.T_U2 * (c.u_in + c.u_out)", "5.0 * c.delta - c.T_U2 * (c.u_in + c.u_out)", "monotone row: the middle coefficient without its 2s"),
    Mutant("junctions", "ca.vertcat(*points[3:])", "ca.vertcat(*points[4:])", "U1's fourth control point not kept outside"),
    Mutant("junctions", "for r, w in zip(GAUSS_RHO, GAUSS_W)) / T", "for r, w in zip(GAUSS_RHO, GAUSS_W)) * T", "energy times T, not over T"),
    Mutant("junctions", "** (1.0 / SMOOTH_MAX_POWER)", "** (2.0 / SMOOTH_MAX_POWER)", "smooth maximum below the maximum"),
    Mutant("junctions", "np.polynomial.legendre.leggauss(5)", "np.polynomial.legendre.leggauss(3)", "Gauss–Legendre not exact for ‖x′‖²"),
    # heldpass: the certificate's step recursion in stretches (designer/prove/heldpass.py)
    Mutant("heldpass", "* down ** (n + 1.0)", "* down ** (n + 2.0)", "certain stretch: one decay step too many"),
    Mutant("heldpass", "jumps = up >= 1.0 and push >= 0.0 and math.isfinite(c)", "jumps = math.isfinite(c)", "the filter also where the growth law shrinks"),
    Mutant("heldpass", "zi=[up * q0]", "zi=[q0]", "the filter's first step not grown"),
    Mutant("heldpass", "new = np.maximum(np.sqrt(2.0 * np.maximum(q ** (1.0 / power) / scale, 0.0)), start)", "new = np.sqrt(2.0 * np.maximum(q ** (1.0 / power) / scale, 0.0))", "growth below its start"),
    Mutant("heldpass", "B = np.sqrt(law.beta ** (2.0 * periods) * stretch[0] ** 2 + law.floor**2)", "B = np.sqrt(law.beta ** periods * stretch[0] ** 2 + law.floor**2)", "component law: β per period, not β²"),
    Mutant("heldpass", "np.maximum(lo + 1, np.ceil(t1 / period) + 1)", "np.maximum(lo + 1, np.ceil(t1 / period))", "e2 window one period short"),
    Mutant("heldpass", "u = np.maximum(np.concatenate([[r1[k]], B[:-1]]) - R, 0.0)", "u = np.maximum(np.concatenate([[r1[k]], B[1:]]) - R, 0.0)", "component bounds a step ahead"),
    Mutant("heldpass", "stretch = (worst, math.floor(", "stretch = (float(r1[k]), math.floor(", "stretch's entry bound at the step, not over the period"),
    # lagtrack: the lag's Δ followed in time, and the NLP's envelope of it (designer/prove/lagtrack.py)
    Mutant("lagtrack", "conv[1:] = np.maximum(fftconvolve(B[:-1], g[: P - 1])", "conv[1:] = np.maximum(fftconvolve(B[1:], g[: P - 1])", "convolution a period ahead (future inputs)"),
    Mutant("lagtrack", "W = gap + B + lag.tau * feed", "W = gap + lag.tau * feed", "command gap without the input's own level"),
    Mutant("lagtrack", "M = np.maximum(m_s, B + lag.closed * d_s + lag.tau * feed)", "M = m_s", "between samples: M without its excursion bound"),
    Mutant("lagtrack", "delta = lag.gamma * d_s + lag.period * lag.gamma * (M + B)", "delta = lag.gamma * d_s", "Δ at the samples only, not between them"),
    Mutant("lagtrack", "over = np.flatnonzero(W > lag.tau * lag.a_max)", "over = np.flatnonzero(W > 2.0 * lag.tau * lag.a_max)", "saturation at twice a_max"),
    Mutant("lagtrack", "r = np.maximum(r1[lo], r1[hi])", "r = np.minimum(r1[lo], r1[hi])", "r̄1 at a sample: the smaller grid end"),
    Mutant("lagtrack", "return np.where(out > r + e2, 0.0, B)", "return np.where(out > r, 0.0, B)", "no-GPS classification without e2's bound"),
    Mutant("lagtrack", "B = kappa1 * r + mission.disturbance.gbar * math.sqrt(mission.n)", "B = kappa1 * r", "input level without the disturbance's ḡ√n"),
    Mutant("lagtrack", "return lag_start(mission), lag.tau * float(np.linalg.norm(phi))", "return lag_start(mission), 0.0", "start's feed-forward share dropped"),
    Mutant("lagtrack", "first = np.minimum(s * (start[0] + start[1]), rest * start[0] + s * start[1])", "first = rest * start[0]", "start term without τφ_0"),
    Mutant("lagtrack", "return Envelope(gamma * kappa1 * G * math.exp(2.0 * nu * h)", "return Envelope(gamma * kappa1 * G", "envelope without its in-period factor e^{2νh}"),
    Mutant("lagtrack", "return 2.0 * max(15.0 * d / (8.0 * v_max)", "return 4.0 * max(15.0 * d / (8.0 * v_max)", "least stay doubled"),
    Mutant("lagtrack", "return float(np.max(tails * np.exp(mu * h * np.arange(N)))), mu", "return float(tails[0]), mu", "tail envelope's constant from the first sum only"),
    Mutant("lagtrack", "return nu, float(max(0.0, np.max(nu * sk**2 / L - sk)))", "return nu, float(max(0.0, np.min(nu * sk**2 / L - sk)))", "decay envelope's t0 from the least k"),
]

#: Tried and left out as equivalent: the phase lookup's ``side="left"`` (at a joint both phases give
#: the same point and a zero velocity: the reference is C²) and dropping the ``rho > 1`` mask of
#: ẋ̄_d (S′ is clipped to 0 there anyway); in exit_levels, certain steps of earlier cycles counted
#: (``ends > 0``: the last certain step of an A lies in that A); in outputs, a kept link hard-linked
#: instead of re-made (Linux's link(2) links the symlink itself, not its target).
#: In assess, exit levels planned from ``exit_levels(mission, design, None)``: equivalent (exit_levels
#: certifies the design itself when given no certificate, to the same numbers). In the lag's gains,
#: the tail ``q`` for ``q/(1 − q)``: changes a gain by at most TAIL = 1e-9 of it, below any test's reach.
#: In lagtrack, dropping the unstored tail ``g_tail`` (from the convolution or the envelope), or ``q`` for
#: ``q/(1 − q)`` in it, is equivalent
#: for the same reason: the powers are stored until ``‖Φ^N‖ ≤ TAIL``, so the tail is 1e-9 of the sums.
#: In heldpass, the filter's guard ``up >= 1 and push >= 0`` and the max with the start in _uncertain_run are
#: equivalent: without GPS r̄1 never falls (each step takes the max with its start), and the iterates of
#: q ↦ q·up + push are monotone, so the first start's max gives the same sequence. The stretch's entry bound
#: taken at the step (r1[k]) for the period's max survives: they differ only when a certain stretch starts
#: again within one control period of the last one's end, which no test mission does (a known gap).
#: In write_error_log, ``exists`` for ``lexists`` (a dangling link taken as free): equivalent since
#: replace() fails on the link itself (its temporary marker cannot be written through it), leaving it.



def run(mutants: list[Mutant], timeout: float) -> list[tuple[Mutant, str, float]]:
    out = []
    with tempfile.TemporaryDirectory(prefix="mutation-") as tmp:
        copy = Path(tmp) / "tree"
        copy.mkdir()
        for part in ("designer", "tests", "problems", "results"):  # results: tests compare with the committed tables
            shutil.copytree(ROOT / part, copy / part, ignore=shutil.ignore_patterns("__pycache__", ".hypothesis"))
        shutil.copy(ROOT / "pyproject.toml", copy)  # pytest's settings and markers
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
