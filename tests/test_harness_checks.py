"""The harness's own numerics, on synthetic data with known answers (no FMUs): check rows, the
sine fit, the hold correction, the fitted convergence order, matrix errors, the flight log."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tmpjump.harness.checks import Check, at_least, at_most, failed, not_measured
from tmpjump.harness.cosim import FlightLog, fitted_order, release_jumps
from tmpjump.harness.linear import CS_STEP, Excitation, fit_sine, matrix_error


def test_check_rows_pass_fail_and_unmeasured() -> None:
    assert at_most("x", "g", "n", 1.0, 1.0).passed
    assert not at_most("x", "g", "n", 1.0 + 1e-12, 1.0).passed
    assert at_least("x", "g", "n", 0.9, 0.8).passed and not at_least("x", "g", "n", 0.7, 0.8).passed
    nan = Check("x", "g", "n", math.nan, 1.0)
    assert not nan.passed and nan.to_dict()["measured"] is None  # strict JSON, and a FAIL
    rows = not_measured("x", "g", ["a", "b"], [1.0, 2.0], "the run failed")
    assert [r.passed for r in rows] == [False, False] and rows[1].threshold == 2.0
    assert failed(rows + [at_most("x", "g", "c", 0, 0)]) == rows


def test_fit_sine_recovers_amplitude_and_phase_with_offset_and_drift() -> None:
    w, c = 80.0, 0.3 * np.exp(0.7j)
    t = np.arange(0, 3.0, 1e-3)
    y = (c * np.exp(1j * w * t)).imag + 2e-3 + 5e-4 * t + 1e-3 * np.exp(-5 * t) * np.sin(111 * t)
    got = fit_sine(t, y, w, window=20 * 2 * np.pi / w)
    # the decaying transient at 111 rad/s is down to exp(-12) in the window
    assert abs(got / c - 1) < 1e-6


def test_zero_order_hold_maps_the_sampled_gain_onto_the_transfer_function() -> None:
    # A held sine drives a spring-mass-damper (integrated exactly over each held step by c2d); the
    # steady-state gain at the samples is Gd(exp(jwh)) exactly, so times G / Gd it is G(jw): what the harness
    # does for CS FMUs. The naive correction by the hold's fundamental alone misses the aliases.
    import control

    m, c, k, h = 0.0088, 0.0432, 119.3, CS_STEP
    G = control.ss([[0, 1], [-k / m, -c / m]], [[0], [1 / m]], [[1, 0]], [[0]])
    Gd = control.c2d(G, h, "zoh")
    w = 232.0
    t = np.arange(int(40.0 / h)) * h
    y = control.forced_response(Gd, timepts=t, inputs=np.sin(w * t)).outputs
    sampled = fit_sine(t, y, w, window=10.0)
    Gc = complex(np.squeeze(control.frequency_response(G, [w]).complex))
    Gz = complex(np.squeeze(control.frequency_response(Gd, [w]).complex))
    assert abs(sampled / Gz - 1) < 1e-6
    x = w * h / 2
    naive = sampled / (np.sinc(x / np.pi) * np.exp(-1j * x))
    assert abs(naive / Gc - 1) > 5e-3  # the aliases: why the harness uses Gd


def test_fitted_order_of_synthetic_errors() -> None:
    h = np.array([4e-5, 2e-5, 1e-5, 5e-6])
    assert fitted_order(h, 3.0 * h) == pytest.approx(1.0)
    assert fitted_order(h, -7.0 * h ** 2) == pytest.approx(2.0)
    assert math.isnan(fitted_order(h[:1], h[:1]))


def test_matrix_error_is_relative_per_entry_with_a_floor() -> None:
    ref = np.array([[0.0, 1.0], [-6000.0, -2.5]])
    assert matrix_error(ref, ref) == 0.0
    assert matrix_error(ref + [[0, 1e-3], [0, 0]], ref) == pytest.approx(1e-3)  # the "1" entry is not hidden
    assert matrix_error(ref + [[6e-9, 0], [0, 0]], ref) == pytest.approx(1e-6)  # a zero entry: 6000 * 1e-6 floor


def test_excitation_starts_at_zero() -> None:
    tau = np.array([-1.0, 0.0, 0.5])
    assert np.array_equal(Excitation("step", 2.0)(tau), [0.0, 2.0, 2.0])
    assert Excitation("sine", 1.0, np.pi)(tau)[0] == 0.0


def test_flight_log_and_release_jumps() -> None:
    log = FlightLog()
    for t_land, air, clear in ((0.0, 0.0, 0.0), (1.2, 0.6, 0.4), (1.2, 0.6, 0.4), (1.25, 0.02, 0.001)):
        log.update(t_land, air, clear)
    assert log.flights == [(pytest.approx(0.6), 1.2, 0.4), (pytest.approx(1.23), 1.25, 0.001)]
    assert release_jumps(log.flights, [0.55, 2.0]) == [log.flights[0], None]
