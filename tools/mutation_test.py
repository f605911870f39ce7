#!/usr/bin/env python3
"""Mutation testing: small deliberate bugs planted one at a time, each run against its tests.

Each mutation names a snippet of one source file (``anchor``) and what to write instead
(``replacement``); :mod:`mutation_anchors` finds the snippet by its tokens (comments, layout and
the spelling of numbers and strings do not matter), optionally only inside one function
(``within``). The file is found by its name (or the tail of its path, ``"harness/report.py"``)
anywhere under ``src/tmpjump/``, so the list survives files moving between packages. For each
mutation the script writes the mutant into a scratch copy of the repository, runs the tests that
should notice it, restores the file, and records whether they did:

* ``killed``      -- at least one test failed (or the C code no longer compiles);
* ``survived``    -- every selected test passed: the suite misses this bug;
* ``timeout``     -- the tests ran longer than ``--timeout`` (counted as killed: a hang is noticed);
* ``not applied`` -- the anchor does not occur as listed (the code was rewritten: see the note of
  the mutation for what it meant, and write a new anchor). ``tests/test_mutation_tool.py`` fails
  on any such mutation, so the list cannot rot silently;
* ``equivalent``  -- listed with ``equivalent=...``: a mutation known not to change any result
  beyond the tolerance; it is run and reported but not scored.

Usage (not part of the default test suite)::

    python tools/mutation_test.py --rev main --out build/mutation/main.jsonl --report build/mutation/main.md
    python tools/mutation_test.py --source . --only c-liftoff-acceptance    # the working tree
    python tools/mutation_test.py --source . --layer harness studies --fmu-dir build/fmus
    python tools/mutation_test.py --list
    python tools/mutation_test.py --check      # every mutation applies to the working tree (no tests run)

The scratch copy (``git archive`` of ``--rev``, or a copy of ``--source``) is made once; the tests
import it through ``PYTHONPATH`` (no virtual environment, no install), so a mutant costs only its
tests. ``--fmu-dir`` hands prebuilt FMUs to the mutants of the layers no FMU carries (harness,
studies, measurements, report, commands), which then skip the FMU builds. Results are appended to
the JSON-lines file as they come; ``--report`` writes a Markdown table with the kill ratio per
layer and per part.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mutation_anchors import NotApplied, apply_anchor, language_of  # noqa: E402

REPO = Path(__file__).resolve().parent.parent

# -- test groups (file names under tests/, run in this order; -x stops at the first failure; a file that
# does not exist is left out, so the groups survive renames). Each group is the few files that test
# the part directly (the oracle comparisons first); a surviving mutation costs the whole group's
# time. ---------------------------------------------------------------------------------------------
C_PHYSICS = ["test_native_oracle.py", "test_native_physics.py", "test_free_run_oracle.py"]
C_EVENTS = ["test_free_run_oracle.py", "test_native_oracle.py", "test_fmi3_cs_events.py"]
C_ODE = ["test_native_oracle.py", "test_free_run_oracle.py", "test_native_physics.py"]
C_FMU = ["test_free_run_oracle.py", "test_native_fmu_behaviour.py"]
PY_PHYSICS = ["test_force.py", "test_bellow_force.py", "test_kinematics.py", "test_native_physics.py",
              "test_free_run_oracle.py"]
PY_DYNAMICS = ["test_free_run_oracle.py", "test_native_physics.py", "test_linearize.py"]
PY_SOLVER = ["test_free_run_oracle.py", "test_solver.py"]
PY_BATCH = ["test_batch_lanes.py", "test_free_run_oracle.py", "test_batch.py"]
BATCH_LANES = ["test_batch_lanes.py", "test_batch.py"]
FMI3_CS = ["test_fmi3_cs_events.py"]
XC = "harness/crosscheck.py"
XC_TESTS = ["test_crosscheck_kit.py", "test_crosscheck.py"]
CHECK_ROWS = ["test_check_rows.py", "test_harness_checks.py"]
STUDY_TESTS = ["test_study_internals.py", "test_dask.py"]
CAL_TESTS = ["test_study_internals.py", "test_calibrate.py"]
CHECKPOINT_TESTS = ["test_checkpoint.py"]
UNIT_TESTS = ["test_measurement_units.py", "test_cli_outputs.py"]
DISPLAY_MESSAGES = ["test_display_units.py"]
DISPLAY_FMU = ["test_display_units.py"]
XC_VERIFY = ["test_crosscheck.py"]
XC_VERIFY_FAST = ("verify_fails_a_result or skip_or_overrun or refuses or linked or band_is or pinned or "
                  "readme_states or half_an_interval")
"""pytest -k of the verifier's mutants: its tests that need no exported tree (those take a minute)."""
ARCHIVE_GATE = ["test_archive_safety.py"]
ARCHIVE_GATE_FAST = "not real_fmus"
"""pytest -k of the gate's mutants: its crafted archives, not the check that the real FMUs pass (which
builds them)."""
NOT_PYTHONFMU = "not pythonfmu"
"""pytest -k of the C mutations: the pythonfmu FMUs carry no C code of ours (and take long to build)."""

PREBUILT_FMU_LAYERS = frozenset({"harness", "studies", "measurements", "report", "commands", "cli"})
"""Layers no FMU carries or builds from: their mutants may use ``--fmu-dir``'s prebuilt FMUs (the
pythonfmu FMUs carry a copy of the whole package, but import only the model, simulation and fmi
layers; the native ones are generated from fmi/, native/, units and the C sources)."""


@dataclass(frozen=True)
class Mutation:
    """One deliberate bug: in the file named one of ``files``, ``anchor`` -> ``replacement``."""

    name: str
    module: str  # the part of the code, for the report ("C physics", "harness", ...)
    files: tuple[str, ...]
    anchor: str
    replacement: str
    tests: tuple[str, ...]
    note: str
    count: int = 1  # how many times the anchor must occur (inside ``within``); all are replaced
    within: str = ""  # a Python def/class (qualified name) or a C function the anchor must lie in
    select: str = ""  # pytest -k expression (empty: every test of the files)
    equivalent: str = ""  # why this mutation changes no result beyond the tolerance (not scored)


def m(name: str, module: str, files: str | tuple[str, ...], anchor: str, replacement: str,
      tests: list[str], note: str, **kw: object) -> Mutation:
    """A :class:`Mutation`; the C ones skip the pythonfmu tests unless ``select`` says otherwise."""
    files = (files,) if isinstance(files, str) else tuple(files)
    if module.startswith("C "):
        kw.setdefault("select", NOT_PYTHONFMU)
    return Mutation(name, module, files, anchor, replacement, tuple(tests), note, **kw)  # type: ignore[arg-type]


PHYS_C = "tmp_physics.c"
MUTATIONS: list[Mutation] = [
    # ---------------- C physics: bellow, crease law, damping ----------------
    m("c-main-fold-N-over-N", "C physics", PHYS_C,
      "const double main = lever * d->main_fold_coefficient * (double)(d->N - 1)",
      "const double main = lever * d->main_fold_coefficient * (double)d->N",
      C_PHYSICS, "(N-1)/N -> N/N in the force of the simulation (force_of)"),
    m("c-main-fold-N-over-N-curve", "C physics", PHYS_C,
      "out->F_main = lever * d->main_fold_coefficient * (double)(d->N - 1)",
      "out->F_main = lever * d->main_fold_coefficient * (double)d->N",
      C_PHYSICS, "(N-1)/N -> N/N in the force curve (tmp_bellow_evaluate)"),
    m("c-crease-low-exponent", "C physics", PHYS_C,
      "M_PI / (3.5 * theta_1)", "M_PI / (3.0 * theta_1)", C_PHYSICS, "sec^2 low-branch rate 3.5 -> 3"),
    m("c-crease-high-exponent", "C physics", PHYS_C,
      "2.0 * M_PI - 3.5 * theta_2", "2.0 * M_PI - 3.0 * theta_2", C_PHYSICS, "sec^2 high-branch rate 3.5 -> 3"),
    m("c-crease-low-bound", "C physics", PHYS_C,
      "*low = th < c->theta_1;", "*low = th < c->theta_2;", C_PHYSICS,
      "low stiffening branch below theta_2 instead of theta_1"),
    m("c-crease-high-branch-dropped", "C physics", PHYS_C,
      "c->k0 * (1.0 + tl * tl + th_ * th_)", "c->k0 * (1.0 + tl * tl)", C_PHYSICS,
      "k(theta) without the high stiffening branch"),
    m("c-secant-moment-linear", "C physics", PHYS_C,
      "return crease_stiffness(c, th) * (th - c->theta0);", "return c->k0 * (th - c->theta0);",
      C_PHYSICS, "secant moment with the base stiffness only"),
    m("c-tangent-moment-offset", "C physics", PHYS_C,
      "return crease_stiffness_integral(c, th) - c->K_theta0;",
      "return crease_stiffness_integral(c, th) - 0.5 * c->K_theta0;", C_PHYSICS, "tangent moment not zero at rest"),
    m("c-lever-sin-curve", "C physics", PHYS_C,
      "lever = -1.0 / (d->d * f.c);", "lever = -1.0 / (d->d * f.s);", C_PHYSICS,
      "lever arm 1/(d cos theta_M) -> 1/(d sin theta_M) in the force curve", within="tmp_bellow_evaluate"),
    m("c-sub-fold-coefficient", "C physics", "tmp_physics.h",
      "#define TMP_SUB_FOLD_COEFFICIENT 32.0", "#define TMP_SUB_FOLD_COEFFICIENT 31.0", C_PHYSICS,
      "A_S = 32 -> 31 (3 %)"),
    m("c-energy-sub-N", "C physics", PHYS_C,
      "+ TMP_SUB_FOLD_COEFFICIENT * (double)d->N", "+ TMP_SUB_FOLD_COEFFICIENT * (double)(d->N - 1)", C_PHYSICS,
      "stored energy: A_S N -> A_S (N-1) (tmp_bellow_energy)", within="tmp_bellow_energy"),
    m("c-energy-secant-log-term", "C physics", PHYS_C,
      "return k0 * (d * tl / a1 + lc / (a1 * a1)", "return k0 * (d * tl / a1 + lc / a1", C_PHYSICS,
      "secant crease energy, low branch: ln cos / a^2 -> ln cos / a"),
    m("c-H0-cos", "C physics", PHYS_C,
      "b->H0 = (double)d->N * d->d * sin(d->theta_M0);", "b->H0 = (double)d->N * d->d * cos(d->theta_M0);",
      C_PHYSICS, "H0 = N d cos(theta_M0)"),
    m("c-damping-ratio", "C physics", PHYS_C,
      "const double zeta = 0.25 * (1.0 - eta) / M_PI;", "const double zeta = 0.3 * (1.0 - eta) / M_PI;",
      C_PHYSICS, "zeta = 0.25 (1-eta)/pi -> 0.3 (1-eta)/pi"),
    m("c-damping-omega", "C physics", PHYS_C,
      "sqrt(k_eq * (m1 + m2) / (m1 * m2))", "sqrt(k_eq * (m1 + m2) / (m1 * m1))", C_PHYSICS,
      "omega_n with m1 m1 instead of m1 m2 (m1 ~ m2 in the presets: 0.3 %)"),
    m("c-R_n-half", "C physics", "tmp_simulate.c",
      "r->R_n = r->stored_energy / (0.5 * r->F_max * u);", "r->R_n = r->stored_energy / (r->F_max * u);",
      C_PHYSICS, "R_n of the release jump without the 1/2"),
    m("c2-lever-cos", "C physics", PHYS_C,
      "const double lever = -1.0 / (d->d * f->c);", "const double lever = -1.0 / (d->d * f->s);", C_PHYSICS,
      "lever arm 1/(d cos theta_M) -> 1/(d sin theta_M) in the simulation's force", within="force_of"),
    m("c2-cos-theta-M", "C physics", PHYS_C,
      "f->c = sqrt((1.0 - s) * (1.0 + s));", "f->c = sqrt((1.0 - s) * (1.0 + 0.99 * s));", C_PHYSICS,
      "cos theta_M slightly wrong (1 - 0.99 s^2 under the root)"),
    m("c2-theta-S-sin-alpha", "C physics", PHYS_C,
      "return atan(b->cos_alpha * s / c);", "return atan(b->sin_alpha * s / c);", C_PHYSICS,
      "tan theta_S = sin(alpha) tan theta_M"),
    m("c2-sub-fold-factor-sign", "C physics", PHYS_C,
      "return b->cos_alpha / (1.0 - q * q);", "return b->cos_alpha / (1.0 + q * q);", C_PHYSICS,
      "d theta_S / d theta_M denominator sign"),
    m("c2-stiffness-dlever-sign", "C physics", PHYS_C,
      "const double dlever = -f.s /", "const double dlever = f.s /", C_PHYSICS,
      "tangent stiffness: sign of d(lever)/d theta_M"),
    m("c2-curvature", "C physics", PHYS_C,
      "(2.0 * s * c) / (denom * denom)", "(s * c) / (denom * denom)", C_PHYSICS,
      "d2 theta_S / d theta_M2 halved (stiffness, Jacobian)"),
    # ---------------- C jumper dynamics and events ----------------
    m("c-damper-sign", "C dynamics", PHYS_C,
      "return -j->C * (x[3] - x[1]);", "return j->C * (x[3] - x[1]);", C_EVENTS, "damper force sign"),
    m("c-flight-m1-mass", "C dynamics", PHYS_C,
      "dx[1] = -f * j->inv_m1 - j->p.g;", "dx[1] = -f / j->p.m2 - j->p.g;", C_EVENTS,
      "lower mass accelerated with m2 (m1 = 17.7 g, m2 = 17.6 g)"),
    m("c-external-force-sign", "C dynamics", PHYS_C,
      "const double a2 = (f - F_ext) * j->inv_m2 - j->p.g;", "const double a2 = (f + F_ext) * j->inv_m2 - j->p.g;",
      C_EVENTS, "F_ext pushes m2 up instead of down"),
    m("c-ground-reaction-no-damper", "C dynamics", PHYS_C,
      "return j->p.m1 * j->p.g + bellow_force_of(f);", "return j->p.m1 * j->p.g + f->F_spring;", C_EVENTS,
      "ground reaction without the damper (the paper's criterion silently; ~0.1 % in airtime)",
      within="tmp_jumper_ground_reaction_from"),
    m("c-spring-only-m2", "C dynamics", PHYS_C,
      "return j->p.m1 * j->p.g + f->F_spring;", "return j->p.m2 * j->p.g + f->F_spring;", C_EVENTS,
      "spring-only lift-off threshold with m2 g", within="liftoff_indicator_from"),
    m("c-liftoff-acceptance", "C events", PHYS_C,
      "const double liftoff_tolerance = 1e-12 * j->p.m1 * j->p.g;",
      "const double liftoff_tolerance = 5e-2 * j->p.m1 * j->p.g;", C_EVENTS,
      "a planted bug: lift-off accepted while R < 5e-2 m1 g"),
    m("c-landing-tolerance", "C events", PHYS_C,
      "const double landing_tolerance = 0.5 * TMP_LIFTOFF_NUDGE;", "const double landing_tolerance = 1e-4;",
      C_EVENTS, "a flight event below 0.1 mm with v1 < 0 counts as a landing"),
    m("c-no-liftoff-at-landing", "C events", PHYS_C,
      "} if (d->mode == TMP_GROUND && tmp_jumper_liftoff_indicator",
      "} else if (d->mode == TMP_GROUND && tmp_jumper_liftoff_indicator", C_EVENTS,
      "landing and lift-off order: no lift-off in the update of a landing (no immediate re-lift-off)",
      within="tmp_jumper_event_update"),
    m("c-landing-keeps-v1", "C events", PHYS_C,
      "x[0] = 0.0; x[1] = 0.0; d->mode = TMP_GROUND;", "x[0] = 0.0; d->mode = TMP_GROUND;", C_EVENTS,
      "landing does not stop m1 (v1 kept)", within="tmp_jumper_event_update"),
    m("c-first-apex-clearance", "C events", PHYS_C,
      "if (x[0] > d->clearance) d->clearance = x[0];",
      "if (d->clearance <= TMP_LIFTOFF_NUDGE && x[0] > d->clearance) d->clearance = x[0];", C_EVENTS,
      "clearance = first apex instead of the highest"),
    m("c-liftoff-nudge-zero", "C events", PHYS_C,
      "x[0] = TMP_LIFTOFF_NUDGE;", "x[0] = 0.0;", C_EVENTS,
      "no nudge past the landing surface at lift-off (the airtime changes by ~4e-13 s only, but the "
      "state after the event is observable: tests/test_fmi3_cs_events.py)"),
    m("c-release-clearance-of-next-flight", "C events", "tmp_simulate.c",
      "r->clearance = sim.disc.landings > 0 ? sim.disc.landed_clearance : sim.disc.clearance;",
      "r->clearance = sim.disc.clearance;", C_EVENTS,
      "release jump reports the clearance of the flight that started at the landing"),
    m("c2-no-event-at-start", "C events", "tmp_simulate.c",
      "if (z[i] <= 0.0 && i != TMP_Z_APEX) due = 1;", "if (0 && z[i] <= 0.0 && i != TMP_Z_APEX) due = 1;",
      C_EVENTS, "no lift-off at the start of a run whose release already pulls m1 up"),
    # ---------------- C integrator ----------------
    m("c-event-order-by-index", "C integrator", "tmp_ode.c",
      "if (first < 0 || tr < t_first)", "if (first < 0)", C_ODE,
      "the event of the lowest index wins, not the earliest"),
    m("c-root-bracket-loose", "C integrator", "tmp_ode.c",
      "if (b - a <= 4.0 * DBL_EPSILON *", "if (b - a <= 1e-7 *", C_ODE,
      "event times located to 1e-7 relative only"),
    m("c2-no-kink-cuts", "C integrator", "tmp_simulate.c",
      "if (th > KINK_START_FRACTION && th < first) first = th;",
      "if (0 && th > KINK_START_FRACTION && th < first) first = th;", C_ODE,
      "steps are not cut at the crease-law kinks (the 8th order is lost there)"),
    m("c2-dop853-stage-2", "C integrator", "tmp_ode.c",
      "{5.26001519587677318785587544488e-2},", "{5.26001519587677318785587544488e-3},", C_ODE,
      "a wrong DOP853 stage coefficient (a21)"),
    m("c2-dop853-error-estimate", "C integrator", "tmp_ode.c",
      "static const double ERR5[13] = {0.1312004499419488073250102996e-1,",
      "static const double ERR5[13] = {0.1312004499419488073250102996e-0,", C_ODE,
      "a wrong weight of the 5th-order error estimate"),
    m("c2-dense-output", "C integrator", "tmp_ode.c",
      "s->dense[2][i] = 2.0 * delta - h * (f_new + f_old);",
      "s->dense[2][i] = 2.0 * delta - h * (f_new + 0.5 * f_old);", C_ODE,
      "a wrong dense-output coefficient (events located on a wrong interpolant)"),
    m("c2-error-norm-loose", "C integrator", "tmp_ode.c",
      "const double scale = o->atol + o->rtol *", "const double scale = o->atol + 1e4 * o->rtol *",
      C_ODE, "the step control tolerates 1e4 times the requested error"),
    m("c2-step-safety", "C integrator", "tmp_ode.c",
      "#define SAFETY 0.9", "#define SAFETY 0.5", C_ODE,
      "step-size safety factor 0.9 -> 0.5 (only the steps change; test_native_physics.py's convergence "
      "test notices)"),
    # ---------------- C FMU glue ----------------
    m("c-fmu-t_landing-output", "C FMU", "model_jumper.c",
      "v->t_landing = disc->t_landing;", "v->t_landing = disc->t_liftoff;", C_FMU, "t_landing output wrong"),
    m("c-fmu-R_ground-in-flight", "C FMU", "model_jumper.c",
      "v->R_ground = mode == TMP_GROUND ? tmp_jumper_ground_reaction_from(j, f) : 0.0;",
      "v->R_ground = tmp_jumper_ground_reaction_from(j, f);", C_FMU, "R_ground output not 0 in flight"),
    # ---------------- Python physics ----------------
    m("py2-lever", "Python physics", ("bellow_force.py", "force.py"),
      "lever = -1.0 / (design.d * st.cos_theta_M)", "lever = -1.01 / (design.d * st.cos_theta_M)",
      PY_PHYSICS, "the force 1 % too strong"),
    m("py2-theta-S-sin-alpha", "Python physics", "kinematics.py",
      "np.arctan(design.cos_alpha * np.asarray(sin_m", "np.arctan(design.sin_alpha * np.asarray(sin_m",
      PY_PHYSICS, "tan theta_S = sin(alpha) tan theta_M"),
    m("py2-sub-fold-slope-sign", "Python physics", "kinematics.py",
      "design.cos_alpha / (1.0 - (design.sin_alpha", "design.cos_alpha / (1.0 + (design.sin_alpha",
      PY_PHYSICS, "d theta_S / d theta_M denominator sign"),
    m("py2-curvature", "Python physics", "kinematics.py",
      "(2.0 * s * c) / (denom * denom)", "(s * c) / (denom * denom)", PY_PHYSICS,
      "d2 theta_S / d theta_M2 halved (stiffness, Jacobian)"),
    m("py-main-fold-N-over-N", "Python physics", ("bellow_force.py", "force.py"),
      "main = lever * design.main_fold_coefficient * (design.N - 1)",
      "main = lever * design.main_fold_coefficient * design.N", PY_PHYSICS, "(N-1)/N -> N/N"),
    m("py-sub-fold-coefficient", "Python physics", ("bellow_force.py", "force.py"),
      "SUB_FOLD_COEFFICIENT = 32.0", "SUB_FOLD_COEFFICIENT = 31.0", PY_PHYSICS, "A_S = 32 -> 31"),
    m("py-energy-sub-N", "Python physics", ("bellow_force.py", "force.py"),
      "SUB_FOLD_COEFFICIENT * design.N * sub.energy(st.theta_S)",
      "SUB_FOLD_COEFFICIENT * (design.N - 1) * sub.energy(st.theta_S)", PY_PHYSICS,
      "stored energy A_S N -> A_S (N-1)"),
    m("py-stiffness-dlever-sign", "Python physics", ("bellow_force.py", "force.py"),
      "dlever = -sin_m /", "dlever = sin_m /", PY_PHYSICS, "tangent stiffness: sign of d(lever)/d theta_M"),
    m("py-kinematics-sin-theta-M-sign", "Python physics", "kinematics.py",
      "design.sin_theta_M0 - np.asarray(u, dtype=float) * design.inverse_stack_length",
      "design.sin_theta_M0 - np.asarray(u, dtype=float) / ((design.N + 1) * design.d)", PY_PHYSICS,
      "eq. 2 with (N+1) d"),
    m("py-crease-low-exponent", "Python physics", "crease.py",
      "math.pi / (3.5 * self.theta_1)", "math.pi / (3.0 * self.theta_1)", PY_PHYSICS, "sec^2 low-branch rate"),
    m("py-crease-high-exponent", "Python physics", "crease.py",
      "2.0 * math.pi - 3.5 * self.theta_2", "2.0 * math.pi - 3.0 * self.theta_2", PY_PHYSICS,
      "sec^2 high-branch rate"),
    m("py-crease-low-bound", "Python physics", "crease.py",
      "low = th < self.theta_1", "low = th < self.theta_2", PY_PHYSICS,
      "low stiffening branch below theta_2", within="Crease._branches"),
    m("py-crease-low-bound-stiffness", "Python physics", "crease.py",
      "np.minimum(th - self.theta_1, 0.0)", "np.minimum(th - self.theta_2, 0.0)", PY_PHYSICS,
      "the stiffness's (and the force's) low stiffening branch below theta_2"),
    m("py-secant-moment-linear", "Python physics", "crease.py",
      "return self.stiffness(th) * (th - self.theta0)", "return self.k0 * (th - self.theta0)", PY_PHYSICS,
      "secant moment with the base stiffness only"),
    m("py-tangent-moment-offset", "Python physics", "crease.py",
      "return self._stiffness_integral(th) - self._stiffness_integral(self.theta0)",
      "return self._stiffness_integral(th) - 0.5 * self._stiffness_integral(self.theta0)", PY_PHYSICS,
      "tangent moment not zero at rest"),
    m("py-energy-secant-log-term", "Python physics", "crease.py",
      "lc_low / a1**2 + 0.5", "lc_low / a1 + 0.5", PY_PHYSICS, "secant crease energy: ln cos / a^2 -> / a"),
    m("py-damping-ratio", "Python physics", "damping.py",
      "return 0.25 * (1.0 - eta) / math.pi", "return 0.3 * (1.0 - eta) / math.pi", PY_PHYSICS, "zeta 0.25 -> 0.3"),
    m("py-damping-omega", "Python physics", "damping.py",
      "ew.sqrt(k_eq * (m1 + m2) / (m1 * m2))", "ew.sqrt(k_eq * (m1 + m2) / (m1 * m1))", PY_PHYSICS,
      "omega_n with m1 m1 (0.3 % in the presets)"),
    # ---------------- Python dynamics, solver, batch engine ----------------
    m("py-damper-sign", "Python dynamics", "dynamics.py",
      "return -self.jumper.C * (x[3] - x[1])", "return self.jumper.C * (x[3] - x[1])", PY_DYNAMICS,
      "damper force sign"),
    m("py-flight-m1-mass", "Python dynamics", "dynamics.py",
      "return np.array([x[1], -f / j.m1 - j.g, x[3], a2])", "return np.array([x[1], -f / j.m2 - j.g, x[3], a2])",
      PY_DYNAMICS, "lower mass accelerated with m2"),
    m("py-external-force-sign", "Python dynamics", "dynamics.py",
      "a2 = (f - F_ext) / j.m2 - j.g", "a2 = (f + F_ext) / j.m2 - j.g", PY_DYNAMICS, "F_ext sign"),
    m("py-ground-reaction-no-damper", "Python dynamics", "dynamics.py",
      "return self.jumper.m1 * self.jumper.g + self.bellow_force(x)",
      "return self.jumper.m1 * self.jumper.g + self.spring_force(x)", PY_DYNAMICS, "ground reaction without the damper"),
    m("py-spring-only-m2", "Python dynamics", "dynamics.py",
      "return self.jumper.m1 * self.jumper.g + self.spring_force(x)",
      "return self.jumper.m2 * self.jumper.g + self.spring_force(x)", PY_DYNAMICS, "spring-only threshold m2 g"),
    m("py-landing-keeps-v1", "Python solver", "solver.py",
      "x[0], x[1] = 0.0, 0.0", "x[0] = 0.0", PY_SOLVER, "landing does not stop m1", within="simulate"),
    m("py-liftoff-acceptance-at-landing", "Python solver", "solver.py",
      "if system.liftoff_indicator(x) <= 0.0:",
      "if system.liftoff_indicator(x) <= 0.05 * system.jumper.m1 * system.jumper.g:", PY_SOLVER,
      "after a landing, a lift-off is accepted while R < 5e-2 m1 g", within="simulate"),
    m("py-no-liftoff-at-landing", "Python solver", "solver.py",
      "if system.liftoff_indicator(x) <= 0.0:", "if False:", PY_SOLVER,
      "no immediate re-lift-off after a landing", within="simulate"),
    m("py-landing-direction", "Python solver", "solver.py",
      "landing = _event(lambda _t, y: y[0], -1.0, True)", "landing = _event(lambda _t, y: y[0], 1.0, True)",
      PY_SOLVER, "landing event on y1 rising"),
    m("py-first-apex-clearance", "Python solver", "solver.py",
      "*(apexes or [", "*(apexes[:1] or [", PY_SOLVER, "clearance = first apex of a segment"),
    m("py-batch-landing-level", "Python batch", ("batch_numpy.py", "batch.py"),
      "landing = flight & (y_new <= 0.0) & (y_old >= 0.0)", "landing = flight & (y_new <= 1e-4) & (y_old >= 0.0)",
      PY_BATCH, "batch engine: a step ending below 0.1 mm in flight is a landing step"),
    m("py-batch-root-tolerance", "Python batch", ("dop853.py", "batch.py"),
      "tol: float = 1e-13", "tol: float = 1e-3", PY_BATCH, "batch engine: events located to 1e-3 of a step"),
    m("py-batch-airtime", "Python batch", ("batch_numpy.py", "batch.py"),
      "res.airtime[lanes] = res.t_landing[lanes] - res.t_liftoff[lanes]",
      "res.airtime[lanes] = res.t_landing[lanes] - 0.0", PY_BATCH, "batch airtime counts the ground phase"),
    # ---------------- the batch engine's lane bookkeeping (live index vs global lane) ----------------
    m("py-batch-liftoff-row", "Python batch lanes", "batch_numpy.py",
      "self.result.t_liftoff[self.lane[idx]] = t_event", "self.result.t_liftoff[idx] = t_event", BATCH_LANES,
      "lift-off time written by live index (wrong row once lanes have left)"),
    m("py-batch-error-row", "Python batch lanes", "batch_numpy.py",
      "self.result.error[self.lane[i]] = why", "self.result.error[i] = why", BATCH_LANES,
      "a failure's reason written by live index"),
    m("py-batch-kept-lane", "Python batch lanes", "batch_numpy.py",
      "self.kept.append(_Steps(self.lane[k],", "self.kept.append(_Steps(k,", BATCH_LANES,
      "a finished lane's last step filed under its live index: its landing lands in another row"),
    m("py-batch-steps-row", "Python batch lanes", "batch_numpy.py",
      "self.result.steps[self.lane[finished]] = self.steps[finished]",
      "self.result.steps[np.flatnonzero(finished)] = self.steps[finished]", BATCH_LANES,
      "step counts written by live index"),
    m("py-batch-landing-neighbour", "Python batch lanes", "batch_numpy.py",
      "lanes = steps.lane[lw]", "lanes = np.minimum(steps.lane[lw] + 1, res.airtime.size - 1)", BATCH_LANES,
      "the issue's bug: a landed lane's results written into its neighbour's row",
      within="_Integrator._resolve_kept"),
    m("py-batch-compact-kinks", "Python batch lanes", "batch_numpy.py",
      "self.kinks = self.kinks[:, keep]", "self.kinks = self.kinks[:, :keep.size]", BATCH_LANES,
      "after a lane leaves, the others cut their steps at its neighbours' kinks"),
    m("py-batch-group-rows", "Python batch lanes", "batch.py",
      "getattr(target, name)[idx] = getattr(got, name)", "getattr(target, name)[:len(idx)] = getattr(got, name)",
      BATCH_LANES, "evaluate_jumpers writes an option group's jumps into the first rows"),
    m("py-batch-group-error-row", "Python batch lanes", "batch.py",
      "target.error[i] = got.error[k]", "target.error[k] = got.error[k]", BATCH_LANES,
      "evaluate_jumpers writes an option group's failures into the first rows"),
    # ---------------- FMI 3 Co-Simulation flags (C) ----------------
    m("f3-event-mode-without-early-return", "FMI 3 CS flags", "model_jumper.c",
      "const int event_mode = cs->event_mode_used && cs->early_return_allowed;",
      "const int event_mode = cs->event_mode_used;", FMI3_CS,
      "returns early at events with eventModeUsed but without earlyReturnAllowed"),
    m("f3-callback-early-return-not-allowed", "FMI 3 CS flags", "fmu_instance.c",
      "return can_return_early && requested;", "return requested;", FMI3_CS,
      "a callback's early-return request honoured without earlyReturnAllowed"),
    m("f3-early-return-allowed-always", "FMI 3 CS flags", "fmu_fmi3.c",
      "inst->cs.early_return_allowed = (earlyReturnAllowed && has_events) ? 1 : 0;",
      "inst->cs.early_return_allowed = (earlyReturnAllowed || has_events) ? 1 : 0;", FMI3_CS,
      "earlyReturnAllowed ignored (always allowed; written so that it still compiles with -Werror)"),
    m("f3-can-return-early-always", "FMI 3 CS flags", "fmu_fmi3.c",
      "can_return_early ? fmi3True : fmi3False", "(can_return_early || time >= 0.0) ? fmi3True : fmi3False", FMI3_CS,
      "the callback is told canReturnEarly = true where early returns are not allowed"),
    m("f3-callback-told-it-can-return", "FMI 3 CS flags", "model_jumper.c",
      "tmp_intermediate_update(inst, t_event, cs->early_return_allowed, &t_return)",
      "tmp_intermediate_update(inst, t_event, 1, &t_return)", FMI3_CS,
      "the FMU-handled event's callback may return early without earlyReturnAllowed"),
    m("f3-event-handling-needed-at-any-early-return", "FMI 3 CS flags", "fmu_instance.c",
      "if (event_handling_needed) *event_handling_needed = pending;",
      "if (event_handling_needed) *event_handling_needed = 1;", FMI3_CS,
      "a callback's early return reported as eventHandlingNeeded"),
    m("f3-early-return-flag-lost", "FMI 3 CS flags", "fmu_fmi3.c",
      "if (earlyReturn) *earlyReturn = early ? fmi3True : fmi3False;",
      "if (earlyReturn) *earlyReturn = fmi3False;", FMI3_CS, "earlyReturn never set"),
    m("f3-event-mode-flag-ignored", "FMI 3 CS flags", "fmu_fmi3.c",
      "inst->cs.event_mode_used = eventModeUsed ? 1 : 0;", "inst->cs.event_mode_used = 0;", FMI3_CS,
      "eventModeUsed ignored"),
    # ---------------- the cross-check kit (harness/crosscheck.py, not its verifier) ----------------
    m("xc-output-grid-short", "cross-check kit", XC, "int(round(case.stop / case.step)) + 1",
      "int(round(case.stop / case.step))", XC_TESTS, "the output grid one point short (no sample at the stop)"),
    m("xc-input-step-one-row", "cross-check kit", XC,
      "rows += [(times[k], values[k - 1]), (times[k], values[k])]", "rows += [(times[k], values[k])]", XC_TESTS,
      "an F_ext step written as one row (an importer then ramps it over the previous interval)"),
    m("xc-input-last-row", "cross-check kit", XC, "rows.append((case.stop, values[-1]))",
      "rows.append((case.stop - case.step, values[-1]))", XC_TESTS,
      "the input table ends one output interval before the stop (an importer extrapolates the last step)"),
    m("xc-spring-first-slope", "cross-check kit", XC, "rows = [(times[0], values[0], float(slopes[0]))]",
      "rows = [(times[0], values[0], float(slopes[1]))]", XC_TESTS, "u_dot at t = 0 the second segment's slope"),
    m("xc-spring-left-limit", "cross-check kit", XC, 'np.searchsorted(times, t, side="right") - 1',
      'np.searchsorted(times, t, side="left") - 1', XC_TESTS, "u_dot at a corner: the slope before it"),
    m("xc-spring-corner-kink", "cross-check kit", XC,
      "float(kinematics.compression_at(design, design.theta_1)) + 0.02",
      "float(kinematics.compression_at(design, design.theta_1)) - 0.02", XC_TESTS,
      "the spring-damper history stops short of the lower crease-law kink"),
    m("xc-spring-damper-sign", "cross-check kit", XC, "F_damper = jumper.C * u_dot", "F_damper = -jumper.C * u_dot",
      XC_TESTS, "the reference's damper force with the wrong sign"),
    m("xc-jumper-u-column", "cross-check kit", XC, '"u": jumper.H0 - (x[2] - x[0])', '"u": jumper.H0 - x[2]',
      XC_TESTS, "the reference's compression without y1 (wrong in flight)"),
    m("xc-csv-six-digits", "cross-check kit", XC, 'repr(float(x)) for x in row', 'f"{float(x):.6g}" for x in row',
      XC_TESTS, "the CSV files with 6 significant digits (the reference no longer reads back exactly)"),
    m("xc-opt-tolerance", "cross-check kit", XC, r'f"RelTol,       {case.tolerance!r}\n"', r'f"RelTol,       {case.tolerance * 10!r}\n"',
      XC_TESTS, "the _ref.opt file states a tolerance ten times too loose"),
    m("xc-case-name-check", "cross-check kit", XC, "if name not in CASES:", "if name in CASES:", XC_TESTS,
      "an unknown case name accepted, a known one refused", within="check_case_name"),
    # ---------------- harness check rows ----------------
    m("h-nan-passes", "harness", "harness/checks.py", "if not math.isfinite(m): return False",
      "if not math.isfinite(m): return True", CHECK_ROWS, "an unmeasured value (NaN) passes its check"),
    m("h-threshold-strict", "harness", "harness/checks.py", 'return m <= self.threshold if self.relation == "<="',
      'return m < self.threshold if self.relation == "<="', CHECK_ROWS, "a value at its threshold fails"),
    m("h-at-least-relation", "harness", "harness/checks.py",
      'return Check(subject, group, name, float(measured), float(threshold), unit, ">=", detail)',
      'return Check(subject, group, name, float(measured), float(threshold), unit, "<=", detail)', CHECK_ROWS,
      "at_least checks at most"),
    m("h-not-measured-zero", "harness", "harness/checks.py", "Check(subject, group, n, math.nan,",
      "Check(subject, group, n, 0.0,", CHECK_ROWS, "an unmeasured row reads 0 and passes"),
    m("h-relative-error-floor", "harness", "harness/checks.py", "scale = max(abs(reference), floor)",
      "scale = abs(reference)", CHECK_ROWS, "the relative error ignores its floor"),
    m("h-json-passed", "harness", "harness/checks.py", 'out["passed"] = self.passed', 'out["passed"] = True',
      CHECK_ROWS, "the JSON report marks every row passed"),
    m("h-failed-rows", "harness", "harness/checks.py", "return [c for c in checks if not c.passed]",
      "return [c for c in checks if c.passed]", CHECK_ROWS, "failed() lists the rows that passed"),
    # ---------------- studies: distribution ----------------
    m("dist-serial-limit-strict", "studies", "studies/distributed.py", "if groups and total + sizes[i] <= limit:",
      "if groups and total + sizes[i] < limit:", STUDY_TESTS, "a serial batch one chunk short of its limit"),
    m("dist-serial-total", "studies", "studies/distributed.py", "total += sizes[i]", "total = sizes[i]", STUDY_TESTS,
      "serial batches grow past their limit"),
    m("dist-serial-part", "studies", "studies/distributed.py", "ev.part(start, start + size)", "ev.part(0, size)",
      STUDY_TESTS, "every chunk of a serial batch gets the batch's first rows"),
    m("dist-chunk-slice", "studies", "studies/distributed.py", "list(items[i:i + chunk_size])",
      "list(items[i + 1:i + chunk_size])", STUDY_TESTS, "each chunk drops its first design"),
    # ---------------- studies: checkpoint records ----------------
    m("ckpt-inputs-unchecked", "studies", "studies/checkpoint.py", 'if record["inputs"] != expected[index].inputs:',
      "if False:", CHECKPOINT_TESTS, "a record computed for another chunk's designs is taken"),
    m("ckpt-digest-unchecked", "studies", "studies/checkpoint.py",
      'if record["digest"] != _record_digest(record["inputs"], text):', "if False:", CHECKPOINT_TESTS,
      "an edited or swapped result is taken"),
    m("ckpt-digest-without-inputs", "studies", "studies/checkpoint.py",
      'return hashlib.sha256(f"{inputs}\\n{result_text}".encode()).hexdigest()',
      "return hashlib.sha256(result_text.encode()).hexdigest()", CHECKPOINT_TESTS,
      "the record digest does not bind the result to its chunk's inputs"),
    m("ckpt-float-index", "studies", "studies/checkpoint.py", "if type(index) is not int or not 0 <= index < len(expected):",
      "if not isinstance(index, (int, float)) or not 0 <= index < len(expected):", CHECKPOINT_TESTS,
      "a float or bool chunk index is taken"),
    m("ckpt-index-range", "studies", "studies/checkpoint.py", "if type(index) is not int or not 0 <= index < len(expected):",
      "if type(index) is not int or not 0 <= index <= len(expected):", CHECKPOINT_TESTS,
      "an index one past the last chunk is taken (IndexError)"),
    m("ckpt-nan-allowed", "studies", "studies/checkpoint.py",
      "elif math.isinf(v) or (math.isnan(v) and not errors[k]):", "elif math.isinf(v):", CHECKPOINT_TESTS,
      "a NaN in a lane without an error is taken"),
    m("ckpt-length-unchecked", "studies", "studies/checkpoint.py", "if not isinstance(values, list) or len(values) != n:",
      "if not isinstance(values, list):", CHECKPOINT_TESTS, "a longer or shorter array is taken"),
    m("ckpt-dtype-unchecked", "studies", "studies/checkpoint.py",
      'or value["__array__"] != dtype.str:', 'or value["__array__"] == "":', CHECKPOINT_TESTS,
      "an array of another dtype is taken"),
    m("ckpt-gap-resume", "studies", "studies/distributed.py", "todo = [i for i in range(len(chunks)) if i not in done]",
      "todo = [i for i in range(max(done, default=-1) + 1, len(chunks))]", CHECKPOINT_TESTS,
      "resume computes only the chunks after the highest finished one"),
    # ---------------- studies: calibration ----------------
    m("cal-start-value-units", "studies", "studies/calibrate.py", "return getattr(design, p.spec.key) / p.spec.to_si",
      "return getattr(design, p.spec.key) * p.spec.to_si", CAL_TESTS, "start values in SI squared, not user units"),
    m("cal-change-units", "studies", "studies/calibrate.py", "design_changes[p.spec.key] = float(v) * p.spec.to_si",
      "design_changes[p.spec.key] = float(v)", CAL_TESTS, "fitted values applied without their unit conversion"),
    m("cal-change-other-design", "studies", "studies/calibrate.py", "if p.design is not None and p.design != target.label:",
      "if p.design is not None and p.design == target.label:", CAL_TESTS,
      "a per-design parameter applied to the other designs"),
    m("cal-relative-scale", "studies", "studies/calibrate.py",
      "scale += [t.airtime_sd if t.airtime_sd > 0 else t.airtime,", "scale += [t.airtime_sd if t.airtime_sd > 0 else 1.0,",
      CAL_TESTS, "an unweighted airtime residual in seconds, not relative"),
    m("cal-clearance-column", "studies", "studies/calibrate.py", "out[row, col + 1] = ev.tmp.clearance[n]",
      "out[row, col + 1] = ev.tmp.airtime[n]", CAL_TESTS, "the model's clearance column holds the airtime"),
    m("cal-jacobian-step", "studies", "studies/calibrate.py", "return ((r[1:] - r[0]) / h[:, None]).T",
      "return ((r[1:] - r[0]) / h[0]).T", CAL_TESTS, "every Jacobian column divided by the first step"),
    m("cal-step-inward", "studies", "studies/calibrate.py", "return np.where(values + h > upper, -h, h)",
      "return h", CAL_TESTS, "a forward step past the upper bound"),
    m("cal-per-design-single", "studies", "studies/calibrate.py", "if spec.shared or len(designs) == 1:",
      "if spec.shared:", CAL_TESTS, "one design's parameter named per design"),
    m("cal-csv-millimetres", "studies", "studies/calibrate.py",
      'u = np.array([csv_float(r, "u_mm", path) for r in rows]) * MM',
      'u = np.array([csv_float(r, "u_mm", path) for r in rows]) * 1e-2', CAL_TESTS, "u_mm read as centimetres"),
    m("cal-failed-residual", "studies", "studies/calibrate.py", "return np.where(np.isfinite(r), r, self.failed_residual)",
      "return np.where(np.isfinite(r), r, 0.0)", CAL_TESTS, "a point the model cannot compute counts as a perfect fit"),
    # ---------------- measurements: the crease-stiffness test ----------------
    m("crease-test-denominator", "measurements", "crease_test.py", "/ (self.theta_0 - self.theta_l)",
      "/ (self.theta_0 + self.theta_l)", UNIT_TESTS, "eq. 20 with theta_0 + theta_l"),
    m("crease-test-per-length", "measurements", "crease_test.py", "return self.k_theta / self.length",
      "return self.k_theta * self.length", UNIT_TESTS, "k_hat times the crease length"),
    m("crease-test-lever-mm", "measurements", "crease_test.py", "d * 1e-3, np.radians(t0)", "d * 1e-2, np.radians(t0)",
      UNIT_TESTS, "the lever arm read in cm"),
    m("crease-test-length-mm", "measurements", "crease_test.py", "float(length_mm) * 1e-3", "float(length_mm)",
      UNIT_TESTS, "the crease length taken in m"),
    m("crease-test-mean-angle", "measurements", "crease_test.py", "return 0.5 * (self.theta_0 + self.theta_l)",
      "return 0.5 * (self.theta_0 - self.theta_l)", UNIT_TESTS, "the mean angle of a load is half its fold"),
    m("crease-test-json-k-hat", "measurements", "crease_test.py", '"k_hat_N_per_rad": float(kh)',
      '"k_hat_N_per_rad": float(k)', UNIT_TESTS, "the JSON's k_hat is k_theta"),
    # ---------------- display and user units ----------------
    m("units-mm", "units", "units.py", "MM = 1e-3", "MM = 1e-2", UNIT_TESTS, "a millimetre of 10 mm"),
    m("units-gram", "units", "units.py", "GRAM = 1e-3", "GRAM = 1e-2", UNIT_TESTS, "a gram of 10 g"),
    m("units-degree", "units", "units.py", "DEG = math.pi / 180.0", "DEG = math.pi / 200.0", UNIT_TESTS,
      "a degree of 0.9 deg (a gradian)"),
    m("bounds-shown-mm", "units", "bounds.py", 'return f"{value:.6g} m ({value / MM:.6g} mm)"',
      'return f"{value:.6g} m ({value * MM:.6g} mm)"', DISPLAY_MESSAGES, "messages show lengths in km",
      select="messages"),
    m("bounds-shown-g", "units", "bounds.py", 'return f"{value:.6g} kg ({value / GRAM:.6g} g)"',
      'return f"{value:.6g} kg ({value / MM / 10:.6g} g)"', DISPLAY_MESSAGES, "messages show masses in 0.1 g",
      select="messages"),
    m("fmu-display-gram", "display units", "fmi/interface.py", '(("g", 1e3),)', '(("g", 1e2),)', DISPLAY_FMU,
      "the FMUs' display unit g with factor 100", select="not python"),
    m("fmu-display-degree", "display units", "fmi/interface.py", '(("deg", 180.0 / math.pi),)',
      '(("deg", 180.0 / 3.14),)', DISPLAY_FMU, "the FMUs' display unit deg with pi = 3.14", select="not python"),
    m("fmu-display-ms", "display units", "fmi/interface.py", '(("ms", 1e3),)', '(("ms", 1e2),)', DISPLAY_FMU,
      "the FMUs' display unit ms with factor 100", select="not python"),
    m("fmu-display-c-messages", "display units", "native_codegen.py",
      "return dict(interface.UNITS[v.unit].display)[v.display_unit]", "return 1.0", DISPLAY_FMU,
      "the C glue's messages show SI values under the display unit's name", select="native_fmu"),
    m("f3-work-bound-early-without-allowed", "FMI 3 CS flags", "model_jumper.c",
      "if (st == TMP_ERR_WORK_BUDGET && inst->cs.early_return_allowed) {", "if (st == TMP_ERR_WORK_BUDGET) {",
      ["test_native_fmu_hardening.py"], "the spent work bound returns early although the master did not allow it",
      select="work_bound and not pythonfmu"),
    # ---------------- the cross-check verifier (harness/crosscheck.py) ----------------
    m("xc-band-height-tenfold", "cross-check verifier", "harness/crosscheck.py",
      "BAND_DY = 2e-3", "BAND_DY = 2e-2", XC_VERIFY, "band ten times too high", select=XC_VERIFY_FAST),
    m("xc-band-width-tenfold", "cross-check verifier", "harness/crosscheck.py",
      "BAND_DX = 3", "BAND_DX = 30", XC_VERIFY, "band ten times too wide", select=XC_VERIFY_FAST),
    m("xc-band-height-of-the-value", "cross-check verifier", "harness/crosscheck.py",
      "w = (high - low) * dy if high > low", "w = max(abs(high), abs(low)) * dy if high > low", XC_VERIFY,
      "band height from the signal's largest magnitude, not its range", within="reference_band",
      select=XC_VERIFY_FAST),
    m("xc-band-ends-held", "cross-check verifier", "harness/crosscheck.py",
      "y_band[-1] + (y_band[-1] - y_band[-2]) * reach[::-1]", "y_band[-1] + 0.0 * reach[::-1]", XC_VERIFY,
      "the band holds the last value past the stop (fmpy's edge): a result early at the stop fails",
      within="reference_band", select=XC_VERIFY_FAST),
    m("xc-ends-not-judged", "cross-check verifier", "harness/crosscheck.py",
      "i_out = (y < np.interp(t, t_band, y_min)) | (y > np.interp(t, t_band, y_max))",
      "i_out = ((y < np.interp(t, t_band, y_min)) | (y > np.interp(t, t_band, y_max))) & (t > t_band[0]) "
      "& (t < t_band[-1])", XC_VERIFY, "fmpy's rule: the first and last samples are never judged",
      within="verify_result", select=XC_VERIFY_FAST),
    m("xc-stop-not-checked", "cross-check verifier", "harness/crosscheck.py",
      "if abs(t[0] - t_ref[0]) > slack or abs(t[-1] - t_ref[-1]) > slack:", "if abs(t[0] - t_ref[0]) > slack:",
      XC_VERIFY, "a result that stops early or runs past the stop is judged", within="time_axis_problems",
      select=XC_VERIFY_FAST),
    m("xc-nonfinite-time-ignored", "cross-check verifier", "harness/crosscheck.py",
      "bad = int(np.count_nonzero(~np.isfinite(t)))", "bad = 0", XC_VERIFY,
      "a NaN or inf time is not refused (fmpy's interpolation then judges nothing there)",
      within="time_axis_problems", select=XC_VERIFY_FAST),
    m("xc-decreasing-time-allowed", "cross-check verifier", "harness/crosscheck.py",
      "back = np.flatnonzero(np.diff(t) < 0)", "back = np.flatnonzero(np.diff(t) < -1.0)", XC_VERIFY,
      "a time column that goes back (less than 1 s) is accepted", within="time_axis_problems",
      select=XC_VERIFY_FAST),
    m("xc-gaps-allowed", "cross-check verifier", "harness/crosscheck.py",
      "step * (1 + 1e-6)", "step * 10", XC_VERIFY, "a result may skip up to ten output intervals",
      within="time_axis_problems", select=XC_VERIFY_FAST),
    m("xc-dir-follows-links-outside", "cross-check verifier", "harness/crosscheck.py",
      "if not f.resolve().is_relative_to(top):", "if False:", XC_VERIFY,
      "verify --dir judges a result linked from outside the tree", within="result_folders", select=XC_VERIFY_FAST),
    m("xc-empty-result-read", "cross-check verifier", "harness/crosscheck.py",
      "if len(lines) < 3:", "if len(lines) < 2:", XC_VERIFY,
      "a result of one row is read and failed, not refused as no cross-check CSV", within="parse_csv",
      select=XC_VERIFY_FAST),
    # ---------------- the archive gate (fmi/archive_safety.py) ----------------
    m("gate-ratio-tenfold", "archive gate", "archive_safety.py",
      "MAX_RATIO = 200.0", "MAX_RATIO = 2000.0", ARCHIVE_GATE, "compression-ratio limit ten times too high",
      select=ARCHIVE_GATE_FAST),
    m("gate-ratio-floor-gib", "archive gate", "archive_safety.py",
      "RATIO_FLOOR_BYTES = 1024 ** 2", "RATIO_FLOOR_BYTES = 1024 ** 3", ARCHIVE_GATE,
      "entries below 1 GiB are not held to the ratio", select=ARCHIVE_GATE_FAST),
    m("gate-zip64-count-ignored", "archive gate", "archive_safety.py",
      "entries, cd_bytes = max(entries, fields[7]), max(cd_bytes, fields[8])", "entries, cd_bytes = entries, cd_bytes",
      ARCHIVE_GATE, "the zip64 end record's entry count is not read", within="_directory_claims",
      select=ARCHIVE_GATE_FAST),
    m("gate-reason-wrapped", "archive gate", "archive_safety.py",
      "except UnsafeArchiveError: raise", "except KeyError: raise", ARCHIVE_GATE,
      "a refusal (a ValueError) caught again and wrapped as 'not a readable zip archive'", within="_check_zip",
      select=ARCHIVE_GATE_FAST),
    m("gate-total-doubled", "archive gate", "archive_safety.py",
      "if total > MAX_TOTAL_BYTES:", "if total > 2 * MAX_TOTAL_BYTES:", ARCHIVE_GATE,
      "total-size limit twice as high", within="_check_zip", select=ARCHIVE_GATE_FAST),
    m("gate-count-after-parsing", "archive gate", "archive_safety.py",
      "if entries > MAX_ENTRIES:", "if entries > 10 * MAX_ENTRIES:", ARCHIVE_GATE,
      "the end record's entry count is not held to the limit (the directory is parsed first)", within="_check_zip",
      select=ARCHIVE_GATE_FAST),
    m("gate-dotdot-missed", "archive gate", "archive_safety.py",
      'if ".." in re.split(', 'if "..." in re.split(', ARCHIVE_GATE, "a '..' component is not refused",
      within="entry_problem", select=ARCHIVE_GATE_FAST),
    m("gate-drive-letter-missed", "archive gate", "archive_safety.py",
      r'if name.startswith(("/", "\\")) or _DRIVE.match(name):', r'if name.startswith(("/", "\\")):', ARCHIVE_GATE,
      "a drive-letter name (C:x) is not refused", within="entry_problem", select=ARCHIVE_GATE_FAST),
    m("gate-symlink-allowed", "archive gate", "archive_safety.py",
      "_ALLOWED_TYPES = (0, stat.S_IFREG, stat.S_IFDIR)", "_ALLOWED_TYPES = (0, stat.S_IFREG, stat.S_IFDIR, stat.S_IFLNK)",
      ARCHIVE_GATE, "symbolic-link entries are allowed", select=ARCHIVE_GATE_FAST),
    m("gate-data-not-verified", "archive gate", "archive_safety.py",
      "_verify_entries(archive, label, what)", "None", ARCHIVE_GATE,
      "entries whose data disagree with the directory are not found", within="_check_zip",
      select=ARCHIVE_GATE_FAST),
    m("gate-ssp-inner-fmus-unchecked", "archive gate", "archive_safety.py",
      'if what == "SSP":', 'if what == "FMU":', ARCHIVE_GATE, "the FMUs inside an SSP are not checked",
      within="_check_zip", select=ARCHIVE_GATE_FAST),
    m("gate-crosscheck-run-ungated", "archive gate", "harness/crosscheck.py",
      "for fmu in sorted((Path(tree) / 'fmus').rglob('*.fmu')): check_fmu_archive(fmu)",
      "for fmu in sorted((Path(tree) / 'fmus').rglob('*.fmu')): pass", ARCHIVE_GATE,
      "crosscheck run hands the tree's FMUs to fmpy and libcosim unchecked", within="run_importers",
      select="slip"),
]
# Removed with the code they mutated (the C DP5 integrator, the atan2 and cos(theta_M) spellings of
# the kinematics): c-dp5-a32, c-dp5-error-estimate, c-dense-output-third-order, c-error-norm-loose,
# c-step-exponent, c-no-event-at-start, c-theta-S-sin-alpha, c-sub-fold-factor-sign,
# c-stiffness-dlever-sign, c-lever-sin, py-lever-sin, py-theta-S-sin-alpha, py-sub-fold-factor-sign,
# py-second-derivative: each has its c2-/py2- (or -curve) counterpart on the current code above.
# Equivalent, removed: py-batch-top-steps-row (``lanes = idx`` for the highest step point in _accept):
# that value is only the clearance of a flight without an apex, and every flight rises before it lands.


# ------------------------------------------------------------------------------------------------
def run(cmd: list[str], cwd: Path, timeout: float | None = None, env: dict | None = None) -> tuple[int, str]:
    """Run ``cmd``: (return code, stdout + stderr); -999 if it ran past ``timeout`` seconds."""
    try:
        done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired as exc:
        out = (exc.stdout or b"")
        return -999, out.decode(errors="replace") if isinstance(out, bytes) else out
    return done.returncode, done.stdout + done.stderr


def prepare(work: Path, rev: str | None, source: Path | None) -> Path:
    """A scratch copy of the repository (a revision's ``git archive``, or a copy of ``source``)."""
    src = work / "src"
    if src.exists():
        shutil.rmtree(src)
    src.mkdir(parents=True)
    if source is not None:
        shutil.copytree(source, src, dirs_exist_ok=True,
                        ignore=shutil.ignore_patterns(".git", "build", "*.egg-info", "__pycache__", ".pytest_cache"))
    else:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", rev], capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
    return src


def find_file(root: Path, names: tuple[str, ...]) -> Path | None:
    """The first file under ``root``/src/tmpjump whose path ends with one of ``names``."""
    for name in names:
        tail = Path(name).parts
        hits = sorted(p for p in (root / "src" / "tmpjump").rglob(tail[-1])
                      if "__pycache__" not in p.parts and p.parts[-len(tail):] == tail)
        if hits:
            return hits[0]
    return None


def layer_of(root: Path, path: Path) -> str:
    """The package layer of a source file (tests/test_layout.py LAYERS; the FMU sources: ``fmu_src``)."""
    parts = path.relative_to(root / "src" / "tmpjump").parts
    return parts[0] if len(parts) > 1 else Path(parts[0]).stem


def mutant(root: Path, mu: Mutation) -> tuple[Path, str, str]:
    """(file, its text, the mutated text) of ``mu`` in the tree at ``root``; :class:`NotApplied` if it does not apply."""
    target = find_file(root, mu.files)
    if target is None:
        raise NotApplied(f"no file named {' or '.join(mu.files)}")
    text = target.read_text()
    mutated = apply_anchor(text, language_of(target.name), mu.anchor, mu.replacement,
                           count=mu.count, within=mu.within)
    return target, text, mutated


def test_paths(src: Path, names: tuple[str, ...]) -> list[str]:
    out = []
    for name in names:
        out += [str(p.relative_to(src)) for p in sorted((src / "tests").rglob(name))]
    return list(dict.fromkeys(out))


def pytest_cmd(tests: list[str], select: str = "") -> list[str]:
    return [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-p", "no:randomly",
            *(["-k", select] if select else []), *tests]


def environment(src: Path, layer: str, fmu_dir: Path | None) -> dict[str, str]:
    """The tests' environment: the scratch copy first on the path; prebuilt FMUs only where no FMU carries the layer."""
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    env["PYTHONPATH"] = os.pathsep.join([str(src / "src"), *filter(None, [os.environ.get("PYTHONPATH", "")])])
    env.pop("TMPJUMP_TEST_FMU_DIR", None)
    if fmu_dir is not None and layer in PREBUILT_FMU_LAYERS:
        env["TMPJUMP_TEST_FMU_DIR"] = str(fmu_dir)
    return env


def check(root: Path, todo: list[Mutation]) -> int:
    """Print which mutations do not apply to the tree at ``root``; their number."""
    bad = 0
    for mu in todo:
        try:
            mutant(root, mu)
        except NotApplied as exc:
            bad += 1
            print(f"{mu.name:40s} not applied: {exc}")
    print(f"{len(todo) - bad} of {len(todo)} mutations apply")
    return bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--rev", default="HEAD", help="git revision to mutate (default HEAD)")
    ap.add_argument("--source", type=Path, help="mutate a copy of this directory instead of a revision")
    ap.add_argument("--work", type=Path, help="scratch directory (default: a new temporary one)")
    ap.add_argument("--only", nargs="*", help="names of the mutations to run")
    ap.add_argument("--layer", nargs="*", help="run only the mutations of these layers (harness, fmu_src, ...)")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--check", action="store_true", help="only check that every mutation applies to --source (default .)")
    ap.add_argument("--fmu-dir", type=Path, help="prebuilt FMUs (tmpjump build --out) for the layers no FMU carries")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mutation (default 900)")
    ap.add_argument("--out", type=Path, default=REPO / "build" / "mutation" / "results.jsonl",
                    help="JSON lines, one per mutation (appended)")
    ap.add_argument("--report", type=Path, help="write a Markdown report here")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run of each test group")
    args = ap.parse_args(argv)

    unknown = set(args.only or ()) - {mu.name for mu in MUTATIONS}
    if unknown:
        ap.error("unknown mutation(s): " + ", ".join(sorted(unknown)))
    todo = [mu for mu in MUTATIONS if not args.only or mu.name in args.only]
    if args.list:
        for mu in todo:
            print(f"{mu.name:40s} {mu.module:16s} {'[equivalent] ' if mu.equivalent else ''}{mu.note}")
        return 0
    if args.check:
        return min(check((args.source or REPO).resolve(), todo), 1)
    if args.layer:
        todo = [mu for mu in todo if (t := find_file(REPO, mu.files)) is None or layer_of(REPO, t) in args.layer]
    work = args.work or Path(tempfile.mkdtemp(prefix="tmpjump-mutation-"))
    work.mkdir(parents=True, exist_ok=True)
    src = prepare(work, args.rev, args.source.resolve() if args.source else None)
    fmu_dir = args.fmu_dir.resolve() if args.fmu_dir else None
    args.out.parent.mkdir(parents=True, exist_ok=True)
    label = str(args.source) if args.source else subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--short", args.rev], capture_output=True, text=True).stdout.strip()
    print(f"mutating {label} in {src}", flush=True)

    baseline_ok: dict[tuple[str, ...], bool] = {}
    results = []
    for mu in todo:
        record = run_one(mu, src, label, args, fmu_dir, baseline_ok)
        results.append(record)
        with args.out.open("a") as fh:
            fh.write(json.dumps(record) + "\n")
        print(f"{mu.name:40s} {record['status']:12s} {record.get('seconds', '')} "
              f"{(record.get('caught_by') or [record.get('detail', '')])[0][:100]}", flush=True)

    text = report(results)
    print(text)
    if args.report:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(text)
    return sum(r["status"] in ("survived", "not applied") and not r["equivalent"] for r in results)


def run_one(mu: Mutation, src: Path, label: str, args: argparse.Namespace, fmu_dir: Path | None,
            baseline_ok: dict[tuple[str, ...], bool]) -> dict:
    """Apply ``mu`` to the scratch copy ``src``, run its tests, restore the file: the JSON record."""
    tests = test_paths(src, mu.tests)
    record: dict = dict(name=mu.name, module=mu.module, note=mu.note, revision=label, tests=tests,
                        equivalent=mu.equivalent, layer="")
    try:
        target, text, mutated = mutant(src, mu)
    except NotApplied as exc:
        record.update(status="not applied", detail=str(exc))
        return record
    layer = layer_of(src, target)
    record.update(file=str(target.relative_to(src)), layer=layer)
    if not tests:
        record.update(status="not applied", detail="none of the test files exists")
        return record
    env = environment(src, layer, fmu_dir)
    key = (*tests, mu.select, env.get("TMPJUMP_TEST_FMU_DIR", ""))
    if not args.no_baseline and key not in baseline_ok:
        t0 = time.time()
        rc, out = run(pytest_cmd(tests, mu.select), src, args.timeout, env)
        baseline_ok[key] = rc == 0
        print(f"  baseline {' '.join(tests)}: {'ok' if rc == 0 else 'FAILS'} ({time.time() - t0:.0f} s)", flush=True)
        if rc != 0:
            print(out[-3000:], flush=True)
    if not args.no_baseline and not baseline_ok[key]:
        record.update(status="not applied", detail="the unmutated tests fail")
        return record
    target.write_text(mutated)
    t0 = time.time()
    try:
        rc, out = run(pytest_cmd(tests, mu.select), src, args.timeout, env)
    finally:
        target.write_text(text)
    failed = [line for line in out.splitlines() if line.startswith(("FAILED", "ERROR"))]
    status = {0: "survived", 1: "killed", -999: "timeout"}.get(rc, "killed")
    # a C mutant that does not compile (-Werror) is killed by the compiler, not by a test: say so
    if status == "killed" and not any(line.startswith("FAILED") for line in failed) and " error: " in out:
        record["detail"] = "does not compile"
    if rc == 5:  # pytest: no test collected (a -k that selects nothing) is no verdict
        status = "not applied"
        record["detail"] = "no test selected"
    record.update(status=status, seconds=round(time.time() - t0, 1), returncode=rc,
                  caught_by=failed[:5], tail=out.strip().splitlines()[-1:] if out.strip() else [])
    return record


def _tally(results: list[dict], key: str) -> dict[str, dict[str, int]]:
    groups: dict[str, dict[str, int]] = {}
    for r in results:
        s = groups.setdefault(r.get(key) or "?", {"killed": 0, "survived": 0, "not applied": 0, "equivalent": 0})
        if r["equivalent"]:
            s["equivalent"] += 1
        elif r["status"] in ("killed", "timeout"):
            s["killed"] += 1
        else:
            s[r["status"]] += 1
    return groups


def _table(title: str, groups: dict[str, dict[str, int]]) -> list[str]:
    lines = [f"| {title} | killed | survived | kill ratio | not applied | equivalent (not scored) |",
             "|---|---|---|---|---|---|"]
    for name, s in groups.items():
        scored = s["killed"] + s["survived"]
        score = f"{s['killed']}/{scored}" if scored else "-"
        lines.append(f"| {name} | {s['killed']} | {s['survived']} | {score} | {s['not applied']} | {s['equivalent']} |")
    return lines


def report(results: list[dict]) -> str:
    """Markdown: the kill ratio per layer and per part, and every mutation's outcome."""
    lines = _table("layer", _tally(results, "layer")) + [""] + _table("part", _tally(results, "module"))
    lines += ["", "| mutation | layer | result | caught by / detail |", "|---|---|---|---|"]
    for r in results:
        detail = (r.get("caught_by") or [r.get("detail", "")])[0]
        status = r["status"] + (" (equivalent)" if r["equivalent"] else "")
        if r.get("detail") == "does not compile":
            status += " (does not compile)"
        lines.append(f"| {r['name']} | {r.get('layer', '')} | {status} | {detail[:120]} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
