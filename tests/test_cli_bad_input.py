"""Bad input to the ``tmpjump`` command line: one line on stderr, a non-zero exit, never a traceback.

A deterministic matrix of command lines that could give a traceback, a hang or an exit 0 with
``F = inf``, run in-process through :func:`tmpjump.cli.main` (fast: every one
is refused before the expensive work). Each must exit 2 with exactly one stderr line that starts
with ``error:`` and names what was wrong, and print nothing on stdout. The class itself is
tested with handlers that raise each kind of exception. The long random version is
``tools/cli_fuzz.py``.
"""

from __future__ import annotations

import argparse
import csv
import warnings
from pathlib import Path

import numpy as np
import pytest

from tmpjump.cli import main
from tmpjump.commands.error_report import describe, run_handler
from tmpjump.errors import InvalidParameterError

SWEEP = ["sweep", "--serial", "--no-progress"]

# (command line, a piece of the error line that says what was wrong)
MATRIX: list[tuple[list[str], str]] = [
    # results that came out inf / NaN with exit 0, or ZeroDivisionError (now outside the physical bounds)
    (["curve", "--kM-hat", "1e308"], "kM_hat"),
    (["curve", "--d-mm", "1e308"], "d"),
    (["curve", "--alpha-deg", "1e-320"], "alpha"),
    (["curve", "--compression-mm", "0"], "compression"),
    (["linearize", "--kM-hat", "1e308"], "kM_hat"),
    # sizes: MemoryError, or a list of 4e10 values
    (["curve", "--points", "1000000000000"], "--points"),
    (["curve", "--points", "1"], "--points"),
    ([*SWEEP, "--param", "alpha", "--values", "30:70:1e-9"], "at most 1,000,000 values"),
    ([*SWEEP, "--param", "alpha", "--values", "30:70:0.0001", "--param", "d", "--values", "20:40:0.001"],
     "at most 1,000,000 designs"),
    ([*SWEEP, "--samples", "1000000000000"], "--samples"),
    (["sweep", "--no-progress", "--param", "alpha", "--values", "40,50", "--workers", "1000000000"], "--workers"),
    ([*SWEEP, "--param", "alpha", "--values", "40,50", "--chunk-size", "0"], "--chunk-size"),
    (["optimize", "jump", "--serial", "--no-progress", "--popsize", "1000000000000"], "--popsize"),
    (["optimize", "jump", "--serial", "--no-progress", "--popsize", "100", "--maxiter", "10000"], "candidate designs"),
    (["optimize", "linear-equivalent", "--points", "1000000000000"], "--points"),
    (["calibrate", "--target", "analytical", "--max-evaluations", "0"], "--max-evaluations"),
    # seeds, tolerances (a subnormal atol made the reference solver grind for ever)
    ([*SWEEP, "--samples", "3", "--seed", "-1"], "--seed"),
    (["optimize", "jump", "--serial", "--no-progress", "--popsize", "2", "--maxiter", "1", "--seed", "-1"], "--seed"),
    (["jump", "--atol", "1e-320"], "atol"),
    # the reference solver's hangs and divisions by zero: refused by the physical bounds
    (["jump", "--g", "1e308"], "g"),
    (["jump", "--kM-hat", "1e300"], "kM_hat"),
    (["jump", "--m1-g", "1e-320"], "m1"),
    (["jump", "--rtol", "0"], "rtol"),
    # OverflowError, and the TypeError of an error message that formatted an array
    ([*SWEEP, "--param", "N", "--values", "1e308:1e308:1"], "N"),
    ([*SWEEP, "--param", "alpha", "--values", "30:70:20", "--c-mm", "1e308"], "c"),
]


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    status = main(argv)
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("argv, names", MATRIX)
def test_bad_input_is_one_line_and_exit_2(argv: list[str], names: str, capsys) -> None:
    status, out, err = run_cli(argv, capsys)
    lines = err.splitlines()
    assert status == 2, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert names in lines[0], lines[0]
    assert "Traceback" not in err and out == ""


def test_a_csv_cell_over_the_field_limit_is_one_line(tmp_path: Path, capsys) -> None:
    data = tmp_path / "curve.csv"
    data.write_text("u_mm,F_N\n" + "1" * (csv.field_size_limit() + 10) + ",2\n")
    status, out, err = run_cli(["calibrate", "--csv", str(data), "--fit", "kM_hat"], capsys)
    assert status == 2 and err.count("\n") == 1 and "field larger than field limit" in err, err


# -- the class: whatever escapes a handler ------------------------------------------------------------
def _raising(exc: BaseException):
    def handler(args: argparse.Namespace) -> int:
        raise exc
    return handler


def test_the_projects_input_errors_are_exit_2() -> None:
    """TMPJumpError, and the failures of what the user named or asked for: files, CSV, memory."""
    cases = [MemoryError(), csv.Error("field larger than field limit"),
             FileNotFoundError(2, "No such file or directory", "x.csv"),
             InvalidParameterError("eta", 2.0, "0 < eta <= 1")]
    for exc in cases:
        status, line = describe(exc)
        assert status == 2, (exc, line)
        assert "\n" not in line and line
    assert describe(FileNotFoundError(2, "No such file or directory", "x.csv"))[1] == "x.csv: No such file or directory"


def test_a_library_value_or_numeric_error_is_a_bug_not_bad_input() -> None:
    """A ValueError or numeric failure that no check of ours turned into a TMPJumpError is exit 1:
    calling it bad input would hide the missing check or the wrong computation."""
    from scipy.optimize import brentq

    with pytest.raises(RuntimeError) as err:
        brentq(lambda x: x - 5.0, 0.0, 10.0, maxiter=1)  # "Failed to converge after 1 iterations"
    cases = [ZeroDivisionError("float division by zero"), OverflowError("(34, 'Numerical result out of range')"),
             np.linalg.LinAlgError("Singular matrix"), ValueError("expected non-negative integer"), err.value]
    for exc in cases:
        status, line = describe(exc)
        assert status == 1 and line.startswith("internal error:"), (exc, line)


def test_a_bug_is_one_line_with_exit_1_and_a_way_to_the_traceback(capsys, monkeypatch) -> None:
    monkeypatch.delenv("TMPJUMP_TRACEBACK", raising=False)
    status = run_handler(_raising(TypeError("unsupported format string passed to numpy.ndarray.__format__")),
                         argparse.Namespace())
    err = capsys.readouterr().err
    assert status == 1 and err.count("\n") == 1
    assert err.startswith("error: internal error: TypeError: unsupported format string") and "TMPJUMP_TRACEBACK=1" in err
    monkeypatch.setenv("TMPJUMP_TRACEBACK", "1")
    assert run_handler(_raising(TypeError("x")), argparse.Namespace()) == 1
    assert "Traceback (most recent call last)" in capsys.readouterr().err


def test_a_long_message_is_cut_to_one_short_line(capsys) -> None:
    status = run_handler(_raising(ValueError("array([" + ", ".join(["1.0"] * 5000) + "])\nmore")), argparse.Namespace())
    err = capsys.readouterr().err
    assert status == 1 and err.count("\n") == 1 and len(err) < 500


def test_warnings_before_an_error_are_not_printed_but_shown_after_success(capsys) -> None:
    def noisy_failure(args: argparse.Namespace) -> int:
        np.float64(1e308) * 10  # RuntimeWarning: overflow
        raise InvalidParameterError("kM_hat", 1e308, "a physical value")

    def noisy_success(args: argparse.Namespace) -> int:
        warnings.warn("something to know", RuntimeWarning)
        return 0

    with np.errstate(over="warn"):
        assert run_handler(noisy_failure, argparse.Namespace()) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == ["error: invalid kM_hat = 1e+308: allowed a physical value"]
    assert run_handler(noisy_success, argparse.Namespace()) == 0
    assert "RuntimeWarning: something to know" in capsys.readouterr().err


def test_interrupts_and_broken_pipes_pass_through() -> None:
    """Ctrl-C is cli.main's (exit 130); a reader that went away is the console wrapper's."""
    for exc in (KeyboardInterrupt(), BrokenPipeError()):
        with pytest.raises(type(exc)):
            run_handler(_raising(exc), argparse.Namespace())
