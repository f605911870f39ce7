"""The reference solver: the oracle, energy conservation, convergence, small oscillations, limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from tmpjump import (FLIGHT, GROUND, FoldLimitError, JumperSystem, NoLiftoffError, SolverOptions,
                     preset_jumper, release_jump, simulate)
from tmpjump.model.bellow_force import force, tangent_stiffness
from tmpjump.simulation.history import ConstantForce, compress_release_cycles
from tmpjump.model.jumper import Jumper

from helpers import oracle_params, random_designs, relative_error
import oracle_model as oracle

CASES = {
    "nonlinear": preset_jumper("nonlinear"),
    "linear": preset_jumper("linear"),
    "parametric-base": preset_jumper("parametric-base"),
    "tangent-52": preset_jumper("nonlinear", design=preset_jumper("nonlinear").design.replace(
        theta_M0=math.radians(52), crease_law="tangent")),
    "spring-only": preset_jumper("nonlinear", liftoff="spring-only"),
}
# The same cases in the user's units, for the oracle (tests/helpers.py converts them itself).
ORACLE_CASES = {
    "nonlinear": ("nonlinear", {}),
    "linear": ("linear", {}),
    "parametric-base": ("parametric-base", {}),
    "tangent-52": ("nonlinear", {"theta_M0_deg": 52.0, "crease_law": "tangent"}),
    "spring-only": ("nonlinear", {"liftoff": "spring-only"}),
}


@pytest.fixture(scope="module")
def reference_jumps() -> dict[str, tuple]:
    return {k: (release_jump(j), release_jump(j, linear=True)) for k, j in CASES.items()}


@pytest.mark.parametrize("case", list(CASES))
def test_release_jump_against_oracle(case: str, reference_jumps) -> None:
    """Jump metrics agree with the independent implementation to 1e-6 relative (TMP and linear)."""
    jumper = CASES[case]
    name, user = ORACLE_CASES[case]
    p = oracle_params(name, **user)
    for linear, ours in zip((False, True), reference_jumps[case]):
        ref = oracle.jump(p, linear=linear)
        for key in ("airtime", "clearance", "t_liftoff", "t_landing", "F_max", "stored_energy", "k_eq", "C", "H0"):
            assert relative_error(getattr(ours, key), ref[key]) < 1e-6, (case, linear, key)


@pytest.mark.parametrize("design", random_designs(3, seed=21))
def test_random_designs_against_oracle(design) -> None:
    jumper = Jumper.from_folding_ratio(design, 0.7, eta=0.89, m1=0.0177, m2=0.0176)
    ours = release_jump(jumper)
    ref = oracle.jump(oracle_params(design, jumper))
    assert relative_error(ours.airtime, ref["airtime"]) < 1e-6
    assert relative_error(ours.clearance, ref["clearance"]) < 1e-6


def test_paper_liftoff_criterion_changes_airtime_by_a_tenth_of_a_percent(reference_jumps) -> None:
    contact, spring_only = reference_jumps["nonlinear"][0], reference_jumps["spring-only"][0]
    assert spring_only.t_liftoff > contact.t_liftoff
    assert 1e-4 < relative_error(spring_only.airtime, contact.airtime) < 5e-3


def test_energy_is_conserved_in_flight_without_damping() -> None:
    """eta = 1 (C = 0): kinetic + gravitational + stored energy constant in flight to 1e-8 relative."""
    jumper = preset_jumper("nonlinear", eta=1.0)
    result = release_jump(jumper, options=SolverOptions(rtol=1e-12, atol=1e-14))
    system = result.simulation.system
    flight = [s for s in result.simulation.segments if s.mode == FLIGHT][0]
    energy = np.array([system.mechanical_energy(flight.x[:, i]) for i in range(flight.t.size)])
    assert flight.t.size > 50
    assert np.max(np.abs(energy - energy[0])) / abs(energy[0]) < 1e-8
    # and in the ground phase as well, before lift-off
    ground = result.simulation.segments[0]
    e_ground = np.array([system.mechanical_energy(ground.x[:, i]) for i in range(ground.t.size)])
    assert np.max(np.abs(e_ground - e_ground[0])) / abs(e_ground[0]) < 1e-8


@pytest.mark.parametrize("name", ["nonlinear", "linear"])
def test_metrics_converge_with_tolerance(name: str) -> None:
    """Airtime and clearance change by less than 1e-8 relative between rtol 1e-10 and 1e-12."""
    jumper = preset_jumper(name)
    loose = release_jump(jumper, options=SolverOptions(rtol=1e-10, atol=1e-12))
    tight = release_jump(jumper, options=SolverOptions(rtol=1e-12, atol=1e-14))
    assert relative_error(loose.airtime, tight.airtime) < 1e-8
    assert relative_error(loose.clearance, tight.clearance) < 1e-8


@pytest.mark.parametrize("name", ["nonlinear", "linear"])
def test_small_ground_oscillation_has_the_local_frequency(name: str) -> None:
    """About the static equilibrium F(u_eq) = m2 g, m2 oscillates at sqrt(k_t / m2) (eta = 1)."""
    jumper = preset_jumper(name, eta=1.0)
    design = jumper.design
    u_eq = brentq(lambda u: float(force(design, u)) - jumper.m2 * jumper.g, 1e-9, 0.1, xtol=1e-15)
    k_t = float(tangent_stiffness(design, u_eq))
    period = 2 * math.pi / math.sqrt(k_t / jumper.m2)
    delta = 1e-5  # m: small enough that the amplitude shifts the frequency by << 1e-5
    x0 = [0.0, 0.0, jumper.H0 - u_eq - delta, 0.0]
    sim = simulate(JumperSystem(jumper), None, t_end=10.5 * period, initial_state=x0)
    assert not sim.flights
    t = np.linspace(0, 10.5 * period, 40001)
    x, _ = sim.sample(t)
    v2 = x[3]
    up = np.flatnonzero((v2[:-1] < 0) & (v2[1:] >= 0))  # upward zero crossings of v2: one per period
    crossings = t[up] - v2[up] * (t[up + 1] - t[up]) / (v2[up + 1] - v2[up])
    measured = np.mean(np.diff(crossings))
    assert len(crossings) >= 9
    assert relative_error(measured, period) < 1e-5


def test_full_stretch_is_a_clear_error_not_nan() -> None:
    """Without damping the 'linear' prototype's release stretches it flat: theta_M reaches 90 deg."""
    with pytest.raises(FoldLimitError, match=r"full stretch \(theta_M = 90 deg\)") as info:
        release_jump(preset_jumper("linear", eta=1.0))
    assert 0.01 < info.value.time < 0.05
    assert info.value.u == pytest.approx(preset_jumper("linear").design.full_stretch_compression, rel=1e-6)


def test_full_fold_under_a_large_force_is_a_clear_error() -> None:
    jumper = preset_jumper("nonlinear")
    with pytest.raises(FoldLimitError, match=r"fully folded \(theta_M = 0 deg\)") as info:
        simulate(JumperSystem(jumper), ConstantForce(50.0), t_end=1.0)
    assert info.value.time > 0


def test_no_liftoff_is_reported() -> None:
    """A heavy lower mass under a small compression never leaves the ground."""
    jumper = preset_jumper("nonlinear", m1_g=500.0, compression_mm=20.0)
    with pytest.raises(NoLiftoffError, match="no lift-off"):
        release_jump(jumper, t_end=1.0)


def test_equivalent_linear_jumper_has_the_same_force_at_u_max(reference_jumps) -> None:
    tmp, lin = reference_jumps["nonlinear"]
    assert lin.F_max == pytest.approx(tmp.F_max, rel=1e-14)
    assert lin.R_n == pytest.approx(1.0, rel=1e-14)
    assert lin.C == tmp.C and lin.k_eq == tmp.k_eq


def test_trajectories_are_consistent(reference_jumps) -> None:
    r = reference_jumps["nonlinear"][0]
    assert r.t.shape == r.y1.shape == r.v2.shape == r.u.shape == r.phase.shape
    assert np.all(np.diff(r.t) >= 0)
    assert set(np.unique(r.phase)) == {GROUND, FLIGHT}
    assert np.all(r.y1[r.phase == GROUND] == 0.0)
    assert np.all(r.y1 >= -1e-12)
    assert np.all(np.isfinite(r.y2))
    assert r.u[0] == pytest.approx(CASES["nonlinear"].u_max, rel=1e-15)
    # clearance is the largest maximum of y1 in flight, not the first
    t = np.linspace(r.t_liftoff, r.t_landing, 20001)
    x, _ = r.simulation.sample(t)
    assert r.clearance >= x[0].max() - 1e-9
    assert r.clearance == pytest.approx(x[0].max(), abs=1e-6)


def test_repeated_jumps_under_a_compress_release_history() -> None:
    """An actuator ramps a force on m2, holds, releases: the jumper jumps once per cycle."""
    jumper = preset_jumper("nonlinear")
    cycles = compress_release_cycles(3.5, ramp=0.3, hold=0.2, rest=1.2, cycles=3)
    start = [0.0, 0.0, jumper.H0 - 0.01, 0.0]
    sim = simulate(JumperSystem(jumper), cycles, t_end=cycles.times[-1], initial_state=start)
    releases = [cycles.times[i] for i in range(3, len(cycles.times), 4)]
    assert len(releases) == 3
    # After each landing the bellow still rings and may hop again (small bounces): the jumps that
    # count are the ones that start right after a release.
    jumps = [f for f in sim.flights if any(r < f.t_liftoff < r + 0.1 for r in releases)]
    assert len(jumps) == 3
    assert all(f.t_landing is not None and f.airtime > 0.3 and f.clearance > 0.15 for f in jumps)
    # between releases the upper mass is held down by the actuator: no flight during a hold
    holds = [(cycles.times[i], cycles.times[i + 1]) for i in range(1, len(cycles.times) - 1, 4)]
    assert not [f for f in sim.flights for a, b in holds if a < f.t_liftoff < b]


def test_options_are_validated() -> None:
    for bad in (dict(rtol=0.0), dict(atol=float("nan")), dict(rtol=2.0), dict(max_step=0.0)):
        with pytest.raises(ValueError):
            SolverOptions(**bad)
