"""Every flight of long free runs against the independent oracle (tests/oracle_model.py).

MODEL.md "Jump dynamics" and "After a landing": released from rest at u0, the jumper hops until
the ground reaction R stays positive; a landing with R <= 0 starts the next flight at once. The
oracle's ``free_run`` integrates this in other coordinates than the package (the compression u
and its rate only; the centre of mass in closed form while airborne; the landing and lift-off
jumps of du/dt from momentum) with DOP853 at rtol 1e-12. Against it, black-box:

* the native TMPJumper FMUs, FMI 2 and FMI 3, Co-Simulation (doStep: the C engine
  ``tmp_sim_advance``) and Model Exchange (fmpy's CVode master);
* the pythonfmu TMPJumper (one case: it is slow);
* the reference solver ``tmpjump.solver.simulate`` (two cases: about 3 s each);
* the batch engines (NumPy and C), which stop at the first landing: their first flight, for
  both presets, several eta and u_max, the bellow and the equivalent linear spring.

Each must give the same number of flights and every lift-off and landing time; at every lift-off
that the FMU or the solver reports, the ground reaction of its own state, computed with the
oracle's formula, must not be positive (a lift-off while m1 is still pressed on the ground), and
on the ground it must stay positive. The cases are chosen away from grazing contacts (the
oracle's ``grazing_margin``, at least 1e-3 N, is 1e6 times the solvers' force error), so the number
of flights is decided by the model, not by rounding.

Tolerances: the times of late flights carry the errors of every earlier landing (measured with the
oracle at 1e-12 and at 1e-13: 3e-9 s at the worst, a 2.8 ms flight 1 s into the run). Measured
worst differences on the development machine (2026-12-16), and the bounds (about 5 times that):
native CS at rtol 1e-12: 5e-9 s (bound 3e-8 s); native ME, CVode at rtol 1e-10: 8.3e-6 s, the
landing of a 40 nm high hop, where y1 falls at 3e-5 m/s (bound 2e-5 s; CVode is no tighter at
1e-11 or 1e-12 and stops with "mxstep" on the spring-only case; the first flight 3.4e-9 s, bound
2e-8 s); reference solver, LSODA at its default
1e-10: 1.9e-7 s (bound 1e-6 s); pythonfmu: 3e-7 s (bound 2e-6 s); batch engines at their default
1e-9: a few 1e-9 relative (bound 1e-7 relative).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from scipy.optimize import brentq

import oracle_model as om
from tmpjump.model.design import TMPDesign
from tmpjump.model.dynamics import JumperSystem
from tmpjump.model.jumper import Jumper
from tmpjump.simulation.batch import BatchOptions, evaluate_jumpers
from tmpjump.simulation.solver import simulate

T_END = 1.4  # s: every case's last flight has landed by 1.13 s; the rest (2 or more ground periods) rests
G = 9.81

CASES: dict[str, dict] = {
    # 8 flights; the 3rd and 7th start at the landing instant of the one before (R < 0 there)
    "nonlinear-50mm": dict(preset="nonlinear", u0=0.050),
    # strong damping, the full release: 5 flights, one starting at a landing
    "nonlinear-eta0.6-110mm": dict(preset="nonlinear", u0=0.110, eta=0.6),
    # 7 flights, two starting at a landing
    "linear-50mm": dict(preset="linear", u0=0.050),
    # the paper's lift-off criterion (the spring's pull alone), 4 flights
    "linear-eta0.6-80mm-spring-only": dict(preset="linear", u0=0.080, eta=0.6, liftoff="spring-only"),
    # released stretched: the bellow already pulls m1 up at t = 0, 5 flights
    "linear-stretched-20mm": dict(preset="linear", u0=-0.020),
    # released between rest and the static equilibrium: never lifts off (a resting jumper)
    "nonlinear-resting": dict(preset="nonlinear", u0="half-equilibrium"),
}
FLIGHTS = {"nonlinear-50mm": 8, "nonlinear-eta0.6-110mm": 5, "linear-50mm": 7,
           "linear-eta0.6-80mm-spring-only": 4, "linear-stretched-20mm": 5, "nonlinear-resting": 0}
PARAMETERS = ("N", "alpha", "c", "d", "l", "m", "kM_hat", "kS_hat", "theta_M0", "theta_1", "theta_2",
              "main_fold_coefficient", "eta", "m1", "m2", "u_max", "g")


def case_params(name: str) -> tuple[dict, float]:
    """The oracle parameter dict and the initial compression u0 (m) of a case."""
    spec = dict(CASES[name])
    p = {**om.PRESETS[spec.pop("preset")]}
    u0 = spec.pop("u0")
    p.update(spec)
    if u0 == "half-equilibrium":  # F(u_eq) = m2 g
        u0 = 0.5 * brentq(lambda u: om.force(p, u) - p["m2"] * p["g"], 1e-9, p["u_max"])
    return p, float(u0)


@lru_cache(maxsize=None)
def oracle_run(name: str) -> dict:
    p, u0 = case_params(name)
    return om.free_run(p, u0=u0, t_end=T_END)


def oracle_times(run: dict) -> tuple[np.ndarray, np.ndarray]:
    return (np.array([f["t_liftoff"] for f in run["flights"]]),
            np.array([f["t_landing"] for f in run["flights"]], dtype=float))


def assert_same_flights(label: str, liftoffs, landings, run: dict, bound: float, first_bound: float | None = None):
    """Same number of lift-offs and landings as the oracle, every time within ``bound`` s."""
    lo, la = oracle_times(run)
    liftoffs, landings = np.asarray(liftoffs, dtype=float), np.asarray(landings, dtype=float)
    assert (liftoffs.size, landings.size) == (lo.size, la.size), (
        f"{label}: {liftoffs.size} lift-offs and {landings.size} landings, the oracle has {lo.size} and "
        f"{la.size}; lift-offs {liftoffs[:12]}, oracle {lo[:12]}")
    if lo.size == 0:
        return
    errors = np.concatenate([np.abs(liftoffs - lo), np.abs(landings - la)])
    assert np.max(errors) <= bound, (label, np.max(errors), liftoffs - lo, landings - la)
    if first_bound is not None:
        assert max(abs(liftoffs[0] - lo[0]), abs(landings[0] - la[0])) <= first_bound, label


def assert_indicator_positive_on_the_ground(p: dict, H0: float, r, floor: float) -> None:
    """Wherever the FMU says m1 is on the ground, the oracle's lift-off indicator of its state is
    above ``floor`` (N), and so is the FMU's own ground reaction output (contact-force criterion)."""
    ground = np.flatnonzero(~r["airborne"].astype(bool))
    z = np.array([liftoff_indicator(p, H0 - (r["y2"][k] - r["y1"][k]), -(r["v2"][k] - r["v1"][k])) for k in ground])
    assert np.all(z > floor), ("on the ground with a non-positive lift-off indicator", r["time"][ground][z <= floor])
    if p.get("liftoff", "contact-force") == "contact-force":
        assert np.all(r["R_ground"][ground] > floor)
        assert np.allclose(r["R_ground"][ground], z, rtol=1e-6, atol=1e-9)


def liftoff_indicator(p: dict, u: float, w: float) -> float:
    """The oracle's lift-off indicator at compression u and rate w = du/dt on the ground, N."""
    R = om.ground_reaction(p, u, w)
    if p.get("liftoff", "contact-force") == "spring-only":
        return R - om.damping(p) * w  # m1 g + F(u)
    return R


def test_the_cases_are_away_from_grazing_contacts_and_hop_as_described():
    for name in CASES:
        run = oracle_run(name)
        assert len(run["flights"]) == FLIGHTS[name], name
        assert om.grazing_margin(run) > 1e-3, name
        assert run["final_mode"] == "ground" and not run["ground_phases"][-1]["lifted_off"], name
        # the resting end: the last ground phase keeps R positive
        assert run["ground_phases"][-1]["R_min"] > 1e-3, name
    immediate = {name: sum(f["immediate"] for f in oracle_run(name)["flights"]) for name in CASES}
    assert immediate["nonlinear-50mm"] == 2 and immediate["linear-50mm"] == 2
    assert oracle_run("linear-stretched-20mm")["flights"][0]["t_liftoff"] == 0.0


@pytest.mark.parametrize("preset, linear", [("nonlinear", False), ("linear", True)])
def test_the_oracles_two_formulations_agree_on_the_first_flight(preset, linear):
    """free_run (u, du/dt; centre of mass in closed form) and jump ([y1, v1, y2, v2]) are two
    independent integrations of the release jump."""
    p = om.PRESETS[preset]
    single = om.jump(p, linear=linear)
    first = om.free_run(p, t_end=single["t_landing"] + 0.01, linear=linear)["flights"][0]
    for key in ("t_liftoff", "t_landing", "airtime", "clearance"):
        assert first[key] == pytest.approx(single[key], rel=1e-10), key


# ---- the native FMUs ------------------------------------------------------------------------------
def start_values(fmu_path, p: dict, u0: float) -> dict:
    """Every parameter of the case, in SI, with the FMU's own Enumeration values."""
    md = read_model_description(str(fmu_path))
    variables = {v.name: v for v in md.modelVariables}
    values = {name: float(p[name]) for name in PARAMETERS if name in variables}
    values["N"] = int(p["N"])
    values["u0"] = u0
    for name, wanted in (("crease_law", p.get("crease_law", "secant")), ("liftoff", p.get("liftoff", "contact-force"))):
        v = variables[name]
        items = v.declaredType.items if v.declaredType is not None else []
        codes = {item.name.replace("_", "-"): int(item.value) for item in items} or {
            "secant": 0, "tangent": 1, "contact-force": 0, "spring-only": 1}
        values[name] = codes[wanted]
    return values


def changes(values: np.ndarray) -> np.ndarray:
    """The new values of a record each time it changes."""
    values = np.asarray(values, dtype=float)
    return values[1:][values[1:] != values[:-1]]


OUTPUTS = ["y1", "v1", "y2", "v2", "airborne", "R_ground", "jumps", "t_liftoff", "t_landing", "clearance"]


def assert_clearances(label: str, r, run: dict, rel: float) -> None:
    """After each landing that leaves m1 on the ground, the FMU's clearance output (the highest y1
    of the last flight) is the oracle's largest apex of that flight."""
    flights = run["flights"]
    for k, flight in enumerate(flights):
        if k + 1 < len(flights) and flights[k + 1]["immediate"]:
            continue  # the next flight started at the landing: the output is already its own
        after = np.flatnonzero(r["time"] > flight["t_landing"])
        assert after.size, label
        got = float(r["clearance"][after[0]])
        assert got == pytest.approx(flight["clearance"], rel=rel, abs=1e-10), (label, k, got, flight["clearance"])


@pytest.mark.parametrize("fmi", ["fmi2", "fmi3"])
@pytest.mark.parametrize("name", list(CASES))
def test_native_co_simulation_free_run_matches_the_oracle(native_fmus, fmi, name):
    p, u0 = case_params(name)
    run = oracle_run(name)
    path = native_fmus[f"{fmi}/TMPJumper"]
    h = 1e-3  # s; every flight is longer than 2 ms, so a step holds at most one lift-off
    r = simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=T_END, output_interval=h, relative_tolerance=1e-12,
                     start_values=start_values(path, p, u0), output=OUTPUTS)
    assert np.max(np.diff(r["jumps"]), initial=0) <= 1
    assert int(r["jumps"][-1]) == len(run["flights"])
    liftoffs = changes(r["t_liftoff"])
    if run["flights"] and run["flights"][0]["t_liftoff"] == 0.0:  # t_liftoff 0 is also its "none yet" value
        liftoffs = np.concatenate([[0.0], liftoffs])
    assert_same_flights(f"{fmi} CS {name}", liftoffs, changes(r["t_landing"]), run, 3e-8)
    assert_clearances(f"{fmi} CS {name}", r, run, 1e-7)
    # the trajectory at every communication point (after a landing the error grows like v1 dt)
    x = run["sample"](r["time"])
    for i, state in enumerate(("y1", "y2")):
        assert np.max(np.abs(r[state] - x[2 * i])) < 1e-6, state
    # (from t > 0: a CS FMU takes a lift-off due at the start time in its first doStep)
    assert_indicator_positive_on_the_ground(p, run["H0"], r[1:], 0.0)


@pytest.mark.parametrize("fmi", ["fmi2", "fmi3"])
def test_native_co_simulation_with_long_steps_logs_every_flight(native_fmus, fmi):
    """Communication steps of 0.25 s: the integrator inside doStep takes its own steps, so that a
    2 ms hop fits into one of them; every landing it logs (time, airtime, clearance) is the oracle's."""
    name = "nonlinear-50mm"
    p, u0 = case_params(name)
    run = oracle_run(name)
    path = native_fmus[f"{fmi}/TMPJumper"]
    messages = []

    def logger(*args):  # FMI 2: (env, instance, status, category, message); FMI 3: (env, status, category, message)
        if args[-2] == b"logEvents":
            messages.append(args[-1].decode())

    simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=T_END, output_interval=0.25, relative_tolerance=1e-12,
                 start_values=start_values(path, p, u0), output=["jumps"], debug_logging=True, logger=logger)
    landings = [m for m in messages if m.startswith("landing at t = ")]
    liftoffs = [float(m.split()[4]) for m in messages if m.startswith("lift-off at t = ")]
    times = [float(m.split()[4]) for m in landings]
    assert_same_flights(f"{fmi} CS 0.25 s {name}", liftoffs, times, run, 3e-8)
    for m, flight in zip(landings, run["flights"]):
        airtime = float(m.split("airtime ")[1].split()[0])
        clearance = float(m.split("clearance ")[1].split()[0])
        assert airtime == pytest.approx(flight["airtime"], abs=3e-8)
        assert clearance == pytest.approx(flight["clearance"], rel=1e-6, abs=1e-10), (m, flight["clearance"])


@pytest.mark.parametrize("fmi", ["fmi2", "fmi3"])
@pytest.mark.parametrize("name", list(CASES))
def test_native_model_exchange_free_run_matches_the_oracle(native_fmus, fmi, name):
    p, u0 = case_params(name)
    run = oracle_run(name)
    path = native_fmus[f"{fmi}/TMPJumper"]
    r = simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=T_END, output_interval=1e-2,
                     relative_tolerance=1e-10, start_values=start_values(path, p, u0), output=OUTPUTS,
                     record_events=True)
    liftoffs = changes(r["t_liftoff"])
    if run["flights"] and run["flights"][0]["t_liftoff"] == 0.0:
        liftoffs = np.concatenate([[0.0], liftoffs])
    assert_same_flights(f"{fmi} ME {name}", liftoffs, changes(r["t_landing"]), run, 2e-5, first_bound=2e-8)
    # At an event fmpy records the state before the event update, then after it (same time).
    H0 = run["H0"]
    new_flight = np.flatnonzero(np.diff(r["jumps"]) > 0)
    landing_at_once = {round(f["t_liftoff"], 6): f for f in run["flights"] if f["immediate"]}
    previous = {id(f): g for g, f in zip(run["flights"], run["flights"][1:])}
    for k in new_flight:
        before = r[k]
        assert r["time"][k + 1] == before["time"]
        if before["airborne"]:  # a landing and a lift-off in one event: v1 := 0 first
            u, w = H0 - before["y2"], -before["v2"]
            z = liftoff_indicator(p, u, w)
            expected = previous[id(landing_at_once[round(float(before["time"]), 6)])]["indicator_landing"]
            # (to the ME state error after several landings: measured 6e-6 N at the 6th)
            assert z <= 0.0 and z == pytest.approx(expected, abs=5e-5)
        else:
            u, w = H0 - (before["y2"] - before["y1"]), -(before["v2"] - before["v1"])
            z = liftoff_indicator(p, u, w)
            # CVode puts the event at the root to its own precision: |z| ~ |dz/dt| 1e-12 s
            assert abs(z) <= 1e-6 * p["m1"] * G, (float(before["time"]), z)
    # after an event the lift-off indicator is at most CVode's root precision below zero
    assert_indicator_positive_on_the_ground(p, H0, r, -1e-6 * p["m1"] * G)


# ---- the reference solver and the pythonfmu FMU -----------------------------------------------------
def jumper_of(p: dict):
    design = TMPDesign(**{k: p[k] for k in ("N", "alpha", "c", "d", "l", "m", "kM_hat", "kS_hat", "theta_M0",
                                            "theta_1", "theta_2", "main_fold_coefficient", "crease_law")})
    return Jumper(design, eta=p["eta"], m1=p["m1"], m2=p["m2"], u_max=p["u_max"], g=p["g"],
                  liftoff=p.get("liftoff", "contact-force"))


@pytest.mark.parametrize("name", ["nonlinear-50mm", "linear-stretched-20mm"])
def test_reference_solver_free_run_matches_the_oracle(name):
    p, u0 = case_params(name)
    run = oracle_run(name)
    jumper = jumper_of(p)
    t_end = run["flights"][-1]["t_landing"] + 0.05
    sim = simulate(JumperSystem(jumper), None, t_end=t_end, initial_state=[0.0, 0.0, jumper.H0 - u0, 0.0])
    assert all(f.t_landing is not None for f in sim.flights)
    assert_same_flights(f"solver {name}", [f.t_liftoff for f in sim.flights], [f.t_landing for f in sim.flights],
                        run, 1e-6, first_bound=1e-8)
    for flight, expected in zip(sim.flights, run["flights"]):
        assert flight.clearance == pytest.approx(expected["clearance"], rel=1e-5, abs=1e-9)
        # the solver's own state at its lift-off (sample gives the state after the event: v1 = 0)
        x, _ = sim.sample(flight.t_liftoff)
        z = liftoff_indicator(p, jumper.H0 - (x[2, 0] - x[0, 0]), -(x[3, 0] - x[1, 0]))
        if expected["immediate"] or expected["t_liftoff"] == 0.0:  # at a landing, or released pulling
            assert z <= 0.0
        else:
            assert abs(z) <= 1e-6 * p["m1"] * G


def test_pythonfmu_jumper_free_run_matches_the_oracle(python_fmus):
    name = "nonlinear-50mm"
    p, u0 = case_params(name)
    run = oracle_run(name)
    t_end = 1.2  # s: after the last landing (1.059 s); the pythonfmu FMU takes ~2 s for this
    r = simulate_fmu(str(python_fmus["TMPJumper"]), stop_time=t_end, output_interval=1e-2,
                     start_values=start_values(python_fmus["TMPJumper"], p, u0),
                     output=["jumps", "t_liftoff", "t_landing"])
    assert np.max(np.diff(r["jumps"])) <= 1 and int(r["jumps"][-1]) == len(run["flights"])
    assert_same_flights(f"pythonfmu {name}", changes(r["t_liftoff"]), changes(r["t_landing"]), run, 2e-6)


# ---- the batch engines: the first flight ------------------------------------------------------------
BATCH_DESIGNS = [("nonlinear", 0.6, 0.080), ("nonlinear", 1.0, 0.050), ("linear", 0.7, 0.060)]


@pytest.fixture(scope="module")
def batch_oracle():
    out = []
    for preset, eta, u_max in BATCH_DESIGNS:
        p = {**om.PRESETS[preset], "eta": eta, "u_max": u_max}
        out.append((p, om.jump(p), om.jump(p, linear=True)))
    return out


@pytest.mark.parametrize("engine", ["numpy", "c"])
def test_batch_engines_first_flight_matches_the_oracle(batch_oracle, engine):
    # each engine at its own default tolerance: the NumPy DOP853 1e-9, the C Dormand-Prince 5(4) 1e-10
    options = BatchOptions(engine=engine, rtol=1e-9 if engine == "numpy" else 1e-10)
    got = evaluate_jumpers([jumper_of(p) for p, _, _ in batch_oracle], options)
    for i, (p, tmp, lin) in enumerate(batch_oracle):
        for result, expected in ((got.tmp, tmp), (got.linear, lin)):
            assert result.error[i] == ""
            for key in ("t_liftoff", "t_landing", "airtime", "clearance"):
                assert getattr(result, key)[i] == pytest.approx(expected[key], rel=1e-7), (engine, i, key)
        assert got.R_n[i] == pytest.approx(tmp["R_n"], rel=1e-9)
        assert got.C[i] == pytest.approx(tmp["C"], rel=1e-12)
