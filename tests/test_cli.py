"""The tmpjump CLI: JSON output against the oracle, plots, and one-line errors for bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tmpjump.cli import main

from helpers import relative_error
import oracle_model as oracle


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_jump_json_in_a_real_process_matches_oracle() -> None:
    """`tmpjump jump --preset nonlinear --json` as a user runs it, against the independent model."""
    proc = subprocess.run([sys.executable, "-m", "tmpjump.cli", "jump", "--preset", "nonlinear", "--json"],
                          capture_output=True, text=True, check=True)
    got = json.loads(proc.stdout)
    p = oracle.PRESETS["nonlinear"]
    ref, lin = oracle.jump(p), oracle.jump(p, linear=True)
    pairs = {"airtime_s": "airtime", "clearance_m": "clearance", "t_liftoff_s": "t_liftoff",
             "t_landing_s": "t_landing", "F_max_N": "F_max", "stored_energy_J": "stored_energy",
             "R_n": "R_n", "k_eq_N_per_m": "k_eq", "C_Ns_per_m": "C", "H0_m": "H0"}
    for key, ref_key in pairs.items():
        assert relative_error(got[key], ref[ref_key]) < 1e-6, key
    assert relative_error(got["linear_equivalent"]["airtime_s"], lin["airtime"]) < 1e-6
    assert relative_error(got["linear_equivalent"]["clearance_m"], lin["clearance"]) < 1e-6


@pytest.mark.parametrize("argv, preset, overrides", [
    (["--preset", "linear"], "linear", {}),
    (["--preset", "baseline", "--compression-mm", "100"], "baseline", {"u_max": 0.1}),
    (["--preset", "parametric-base", "--alpha-deg", "65", "--crease-law", "tangent", "--N", "7"],
     "parametric-base", {"alpha": np.radians(65), "crease_law": "tangent", "N": 7}),
])
def test_curve_json_matches_oracle(capsys, argv, preset, overrides) -> None:
    code, out, _ = run_cli(capsys, "curve", *argv, "--points", "9", "--json")
    assert code == 0
    got = json.loads(out)
    assert set(got) == {"u_m", "F_N", "energy_J", "F_max_N", "R_n", "u_max_m"}
    p = {**oracle.PRESETS[preset], **overrides}
    if preset == "parametric-base":  # the compression follows the design at R_F = 0.75
        p["u_max"] = oracle.u_max_from_folding_ratio(p, 0.75)
    assert len(got["u_m"]) == len(got["F_N"]) == len(got["energy_J"]) == 9
    assert got["u_m"][0] == 0.0 and relative_error(got["u_max_m"], p["u_max"]) < 1e-14
    for u, F, U in zip(got["u_m"][1:], got["F_N"][1:], got["energy_J"][1:]):
        assert relative_error(F, oracle.force(p, u)) < 1e-9
        assert relative_error(U, oracle.energy(p, u)) < 1e-9
    assert relative_error(got["R_n"], oracle.nonlinearity_ratio(p)) < 1e-9


def test_jump_text_and_plot(capsys, tmp_path) -> None:
    png = tmp_path / "jump.png"
    code, out, _ = run_cli(capsys, "jump", "--m1-g", "20", "--eta", "0.95", "--plot", str(png))
    assert code == 0
    assert "airtime" in out and "clearance" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_curve_plot(capsys, tmp_path) -> None:
    png = tmp_path / "curve.png"
    code, out, _ = run_cli(capsys, "curve", "--folding-ratio", "0.7", "--plot", str(png))
    assert code == 0 and "F_max" in out
    assert png.stat().st_size > 1000


@pytest.mark.parametrize("argv, fragment", [
    (["jump", "--alpha-deg", "95"], "alpha"),
    (["jump", "--N", "0"], "N"),
    (["jump", "--eta", "1.5"], "eta"),
    (["jump", "--m1-g", "-3"], "m1"),
    (["jump", "--compression-mm", "400"], "u_max"),
    (["jump", "--preset", "baseline"], "m1_g"),
    (["jump", "--folding-ratio", "0.1"], "folding_ratio"),
    (["jump", "--compression-mm", "10", "--folding-ratio", "0.7"], "not allowed with"),
    (["jump", "--preset", "stiff"], "invalid choice"),
    (["jump", "--c-mm", "abc"], "invalid float value"),
    (["curve", "--points", "1"], "--points"),
    (["jump", "--preset", "linear", "--eta", "1"], "fold limit"),
    (["jump", "--m1-g", "900", "--compression-mm", "5"], "no lift-off"),
    (["nonsense"], "invalid choice"),
])
def test_bad_input_is_one_error_line(capsys, argv, fragment) -> None:
    with pytest.raises(SystemExit) as info:
        raise SystemExit(main(argv))
    assert info.value.code == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert fragment in lines[0]
    assert "Traceback" not in err and out == ""


def test_error_in_a_real_process() -> None:
    proc = subprocess.run([sys.executable, "-m", "tmpjump.cli", "jump", "--alpha-deg", "nan"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert proc.stderr.startswith("error: invalid alpha")


def test_help_explains_units(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["jump", "--help"])
    out = capsys.readouterr().out
    for text in ("--c-mm", "mm", "--alpha-deg", "deg", "--m1-g", "--compression-mm", "--folding-ratio",
                 "--liftoff", "contact-force", "spring-only", "--crease-law"):
        assert text in out
