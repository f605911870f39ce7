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
import contextlib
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


# -- smaller things a new user hits -----------------------------------------------------------------
@pytest.mark.parametrize("argv, closest", [
    (["report", "pape"], "paper"),
    (["jmp"], "jump"),
    (["optimize", "jmp"], "jump"),
    (["jump", "--preset", "nonlin"], "nonlinear"),
])
def test_an_invalid_choice_suggests_the_closest(argv, closest, capsys) -> None:
    from tmpjump.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"did you mean '{closest}'?" in err, err


def test_the_eta_help_states_the_limit_that_is_enforced(capsys) -> None:
    from tmpjump.cli import main

    with pytest.raises(SystemExit):
        main(["jump", "--help"])
    assert "0.01 <= eta <= 1" in " ".join(capsys.readouterr().out.split())
    assert main(["jump", "--eta", "0.0099"]) == 2
    assert "0.01 <= eta <= 1" in capsys.readouterr().err


def test_the_run_report_counts_chunks_in_english() -> None:
    from tmpjump.studies.distributed import RunReport

    assert RunReport(where="in this process", chunks=1).summary() == "1 chunk in this process"
    assert RunReport(where="in this process", chunks=2).summary() == "2 chunks in this process"


def test_model_md_cites_the_paper_not_a_file_outside_the_repository() -> None:
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "MODEL.md").read_text(encoding="utf-8")
    source = text.split("Source:", 1)[1].split("\n\n", 1)[0]
    assert "Exploiting the\nNonlinear Stiffness of TMP Origami" in source or \
        "Exploiting the Nonlinear Stiffness of TMP Origami" in " ".join(source.split())
    assert "`" not in source, "the source is cited by a file name"


# -- flags that do not apply, values checked where they are not used, every number finite ---------------
CALIBRATE_PAPER = ["calibrate", "--target", "experimental", "--max-evaluations", "1"]
GRID = [*SWEEP, "--param", "alpha", "--values", "40,50"]
CREASE = ["crease-stiffness", "--force-N", "0.0176", "--lever-mm", "30", "--theta-deg", "60"]

NOT_APPLICABLE: list[tuple[list[str], str]] = [
    (["jump", "--noise-mm", "0.1"], "--noise-mm"),  # reads no file without --eta-from
    (["jump", "--preload", "keep"], "--preload"),
    (["jump", "--flip-sign"], "--flip-sign"),
    (["jump", "--u-unit", "mm"], "--u-unit"),
    (["jump", "--noise-mm", "nan", "--eta-from", "missing.csv"], "--noise-mm"),  # checked before the file
    (["jump", "--noise-mm", "-1", "--eta-from", "missing.csv"], "--noise-mm"),
    ([*CALIBRATE_PAPER, "--g", "nan"], "--g"),  # the paper's experiments are fixed
    ([*CALIBRATE_PAPER, "--g", "-1"], "--g"),
    ([*CALIBRATE_PAPER, "--liftoff", "spring-only"], "--liftoff"),
    ([*CALIBRATE_PAPER, "--noise-mm", "0.1"], "--noise-mm"),
    ([*CALIBRATE_PAPER, "--threads", "1000000000000"], "--threads"),
    ([*CALIBRATE_PAPER, "--threads", "0"], "--threads"),
    ([*CALIBRATE_PAPER, "--engine", "numpy", "--threads", "2"], "--engine c"),  # the NumPy engine has one thread
    ([*GRID, "--seed", "1000000000000"], "--seed"),
    ([*GRID, "--seed", "3"], "--samples"),  # a grid is not random
    ([*GRID, "--threads", "1000000000000"], "--threads"),
    ([*GRID, "--engine", "numpy", "--threads", "2"], "--engine c"),
    ([*SWEEP, "--samples", "3", "--seed", "4294967296"], "--seed"),
    (["ssp", "--step", "1e-320"], "--step"),  # an archive with that step would never run to its end
    (["ssp", "--step", "5e-324"], "--step"),
    (["ssp", "--step", "nan"], "--step"),
    ([*CREASE, "--length-mm", "1e-320"], "k_hat"),  # printed inf with exit 0
    (["crease-stiffness", "--force-N", "1e300", "--lever-mm", "1e300", "--theta-deg", "60", "--length-mm", "60"],
     "k_theta"),
    ([*CREASE, "--length-mm", "1e-320", "--json"], "k_hat"),  # JSON null
]


@pytest.mark.parametrize("argv, names", NOT_APPLICABLE)
def test_a_flag_that_does_not_apply_or_a_non_finite_result_is_one_line_and_exit_2(argv, names, capsys) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on the way (it printed an absolute source path)
        status, out, err = run_cli(argv, capsys)
    assert status == 2 and out == "", (status, out, err)
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and names in err, err


@pytest.mark.parametrize("flag, value", [("--eta", "0.5"), ("--eta", "nan"), ("--g", "nan"), ("--m1-g", "-1"),
                                         ("--m2-g", "nan"), ("--liftoff", "spring-only")])
def test_curve_does_not_offer_the_experiment_flags_it_would_ignore(flag, value, capsys) -> None:
    """F(u) depends on the design and the compression only: masses, eta, gravity are refused."""
    with pytest.raises(SystemExit) as exit_:
        main(["curve", "--points", "21", flag, value])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and len(err.splitlines()) == 1 and "unrecognized arguments" in err
    assert main(["curve", "--points", "21", "--compression-mm", "20", "--json"]) == 0  # the release still applies
    capsys.readouterr()


# -- input files: regular, bounded, and an FMU that is one -------------------------------------------------
INPUT_FLAGS = [
    (["cycle", "--csv"], ""),
    (["calibrate", "--fit", "kM_hat", "--csv"], ""),
    (["jump", "--eta-from"], ""),
    (["crosscheck", "verify", "--case", "TMPJumper"], ""),
    (["linearize", "--fmu"], ""),
    (["validate", "--quick", "--no-cosim", "--fmu"], ""),
]


@pytest.fixture
def special_files(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """name -> (path, a word of the refusal): a FIFO, a device, a folder, a sparse file above every bound."""
    import os

    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    oversized = tmp_path / "oversized.csv"
    with open(oversized, "wb") as handle:
        handle.truncate(2100 * 2**20)  # sparse: no disk used; above 256 MiB (text) and 2 GiB (an archive)
    folder = tmp_path / "folder.csv"
    folder.mkdir()
    return {"fifo": (fifo, "FIFO"), "device": (Path("/dev/zero"), "character device"),
            "folder": (folder, "folder"), "oversized": (oversized, "bytes")}


@contextlib.contextmanager
def no_hang(seconds: int = 30):
    """A blocking read (a FIFO opened for reading) fails the test instead of hanging the suite."""
    import signal

    def on_alarm(signum, frame):
        raise TimeoutError(f"no answer within {seconds} s: the command blocked on its input")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.parametrize("prefix, _", INPUT_FLAGS)
@pytest.mark.parametrize("kind", ["fifo", "device", "folder", "oversized"])
def test_every_input_file_is_a_regular_file_of_bounded_size(prefix, _, kind, special_files, capsys) -> None:
    path, word = special_files[kind]
    with no_hang():
        status, out, err = run_cli([*prefix, str(path)], capsys)
    assert status == 2 and len(err.splitlines()) == 1 and err.startswith("error: "), err
    assert word in err and str(path) in err, err


def _archive(path: Path, entries: dict[str, str]) -> Path:
    import zipfile

    with zipfile.ZipFile(path, "w") as archive:
        for name, text in entries.items():
            archive.writestr(name, text)
    return path


@pytest.mark.parametrize("command", [["linearize", "--fmu"], ["validate", "--quick", "--no-cosim", "--fmu"]])
@pytest.mark.parametrize("xml, words", [
    ('<?xml version="1.0"?><html fmiVersion="2.0"><body/></html>', "root element <html>, not <fmiModelDescription>"),
    ("<fmiModelDescription modelName='x'/>", "fmiVersion=''"),
    ('<fmiModelDescription fmiVersion="1.0" modelName="x"/>', "fmiVersion='1.0'"),
    ("hello <", "is not XML"),
    (None, "holds no modelDescription.xml"),
])
def test_a_model_description_that_is_not_one_says_what_the_file_is_not(tmp_path, command, xml, words, capsys) -> None:
    fmu = _archive(tmp_path / "odd.fmu", {"modelDescription.xml": xml} if xml is not None else {"readme.txt": "x"})
    status, out, err = run_cli([*command, str(fmu)], capsys)
    assert status == 2 and len(err.splitlines()) == 1, err
    assert words in err and "NoneType" not in err, err


# -- horizons: a work bound ---------------------------------------------------------------------------------
def test_the_integration_to_an_operating_time_has_a_work_bound(native_fmus, monkeypatch, capsys) -> None:
    """linearize --fmu X --at-time 1e300 ran without end; its integration now stops after a number
    of evaluations of the FMU's equations (made small here, so that the refusal comes at once)."""
    import tmpjump.harness.fmu_linearize as fmu_linearize

    fmu = str(native_fmus["fmi2/TMPJumper"])
    monkeypatch.setattr(fmu_linearize, "MAX_EVALUATIONS_TO_THE_OPERATING_TIME", 2000)
    with no_hang(120):
        status, out, err = run_cli(["linearize", "--fmu", fmu, "--at-time", "1e300"], capsys)
    assert status == 2 and len(err.splitlines()) == 1 and "more than 2,000 evaluations" in err, err
    # a horizon inside the bound is linearised (t = 0.01 s: a few hundred evaluations)
    assert run_cli(["linearize", "--fmu", fmu, "--at-time", "0.01", "--json"], capsys)[0] == 0


# -- the CLI fuzzer's new runs (tools/cli_fuzz.py): special files, horizons, flags ---------------------------
def _load_cli_fuzz():
    import importlib.util
    import sys

    path = Path(__file__).resolve().parents[1] / "tools" / "cli_fuzz.py"
    spec = importlib.util.spec_from_file_location("cli_fuzz", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_the_cli_fuzzer_s_input_file_and_flag_runs_are_all_clean_errors(tmp_path, capsys) -> None:
    fuzz = _load_cli_fuzz()
    (tmp_path / "curve.csv").write_text(fuzz.GOOD_CURVE)
    runs = fuzz.input_file_runs(tmp_path) + fuzz.horizon_runs(None) + fuzz.applicability_runs()
    assert len(runs) > 70
    bad = []
    for command, argv in runs:
        with no_hang():
            try:
                status = main(argv)
            except SystemExit as exc:  # refused by the parser (a flag the command does not offer)
                status = exc.code
        out, err = capsys.readouterr()
        if not (status == 2 and len(err.splitlines()) == 1 and err.startswith("error:")):
            bad.append((argv, status, err))
    assert bad == []


# -- the cross-check command's help and its case ------------------------------------------------------------
@pytest.mark.parametrize("argv", [["crosscheck", "--help"], ["crosscheck", "export", "--help"],
                                  ["crosscheck", "run", "--help"], ["crosscheck", "verify", "--help"]])
def test_the_crosscheck_help_is_plain_text_with_a_description(argv, capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    out = capsys.readouterr().out
    assert exit_.value.code == 0 and "``" not in out
    description = out.split("\n\n", 2)[1]  # argparse: usage, blank line, the description
    assert not description.startswith(("positional", "options")) and len(description.split()) >= 8, out


def test_verify_without_case_outside_a_case_folder_names_the_flag(tmp_path, capsys) -> None:
    result = tmp_path / "out.csv"
    result.write_text('"time","y1"\n0,0\n')
    status, out, err = run_cli(["crosscheck", "verify", str(result)], capsys)
    assert status == 2 and len(err.splitlines()) == 1 and "pass --case NAME" in err and "TMPJumper" in err, err


def test_the_band_figure_axes_carry_units() -> None:
    from tmpjump.harness.crosscheck import _axis_label

    assert [_axis_label(n) for n in ("y1", "v2", "F", "theta_M")] == ["y1 [m]", "v2 [m/s]", "F [N]", "theta_M [rad]"]
