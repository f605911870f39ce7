"""Measured load-unload cycles (tmpjump.measurements.cycle, ``tmpjump cycle``) and the crease test.

Expected values are independent of the code under test:

* closed-form cycles ``F = F_m (u/u_m)^p`` on loading and ``F_m (u/u_m)^q`` on release, whose
  energies are exact: ``E_compress = F_m u_m/(p+1)``, ``E_release = F_m u_m/(q+1)``, so
  ``eta = (p+1)/(q+1)``, ``R_n = 2/(p+1)`` on compression and ``2/(q+1)`` on release;
* the synthetic example file, made by tools/make_synthetic_cycle.py with eta = 0.89 by construction,
  and the lab-format files of tools/make_lab_files.py (the model force with a hysteresis factor);
* the paper's appendix table of PALEO crease stiffnesses.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tmpjump.cli import main
from tmpjump.measurements.crease_test import CreaseTest
from tmpjump.measurements.cycle import CycleError, analyse_cycle_file, analyse_cycles
from tmpjump.measurements.cycle_file import CycleData, CycleFileError, ReadingOptions

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "cycle_synthetic.csv"

U_M = 0.11          # m
P, Q = 0.8, 1.2     # loading softens, release stiffens
F_M = (4.6, 4.7, 4.8, 4.9, 5.0)   # N, one per cycle


def exact(F_m: float) -> dict[str, float]:
    return {"E_compress_J": F_m * U_M / (P + 1), "E_release_J": F_m * U_M / (Q + 1), "eta": (P + 1) / (Q + 1),
            "R_n_compress": 2 / (P + 1), "R_n_release": 2 / (Q + 1), "F_max_N": F_m, "u_max_m": U_M}


def closed_form_rows(n: int = 200, F_m=F_M) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cycle, u m, F N) of the closed-form cycles in time order."""
    x = np.linspace(0.0, U_M, n + 1)
    down = x[::-1][1:]
    c, u, F = [], [], []
    for k, fm in enumerate(F_m, start=1):
        u += [x, down]
        F += [fm * (x / U_M) ** P, fm * (down / U_M) ** Q]
        c.append(np.full(x.size + down.size, k))
    return np.concatenate(c), np.concatenate(u), np.concatenate(F)


def write(path: Path, header: str, columns, comment: str = "") -> Path:
    lines = ([comment] if comment else []) + [header]
    lines += [",".join(repr(float(v)) if not float(v).is_integer() or i > 0 else str(int(v))
                       for i, v in enumerate(row)) for row in zip(*columns)]
    path.write_text("\n".join(lines) + "\n")
    return path


def data(u, F, cycle=None) -> CycleData:
    return CycleData(np.asarray(u, float), np.asarray(F, float), cycle, {"u": "mm", "F": "N", "from": "header"}, "test")


def check_against_exact(analysis, F_m=F_M, extra: float = 0.0) -> None:
    """Every cycle's metrics match the closed form within the stated integration bound (+ extra)."""
    assert len(analysis.cycles) == len(F_m)
    for c, fm in zip(analysis.cycles, F_m):
        want, got, bound = exact(fm), c.metrics(), c.bounds()
        for key in ("E_compress_J", "E_release_J", "eta", "R_n_compress", "R_n_release"):
            assert abs(got[key] - want[key]) <= bound[key] + extra * abs(want[key]), key
        assert got["F_max_N"] == pytest.approx(fm, rel=1e-12, abs=extra * fm)
        assert got["u_max_m"] == pytest.approx(U_M, rel=1e-12)


def test_closed_form_cycles_energies_within_the_stated_bound_and_spreads_over_cycles():
    c, u, F = closed_form_rows()
    a = analyse_cycles(data(u, F))  # no cycle column: turning points split the cycles
    check_against_exact(a)
    s = a.summary()
    # spreads over cycles: the sample sd of the exact per-cycle values
    for key in ("E_compress_J", "E_release_J", "F_max_N"):
        exact_values = [exact(fm)[key] for fm in F_M]
        assert s[key]["sd"] == pytest.approx(np.std(exact_values, ddof=1), rel=2e-3)
    assert s["eta"]["sd"] < 1e-9  # the same shape in every cycle
    assert s["eta"]["mean"] == pytest.approx((P + 1) / (Q + 1), abs=s["eta"]["integration_bound"])
    # the bound is a bound, and a trapezoid on 200 intervals is much better than it (second order)
    errors = [abs(cy.E_compress - exact(fm)["E_compress_J"]) for cy, fm in zip(a.cycles, F_M)]
    assert max(errors) < 0.05 * s["E_compress_J"]["integration_bound"]
    # the cycle column gives the same cycles
    b = analyse_cycles(data(u, F, c.astype(np.int64)))
    assert [cy.metrics() for cy in b.cycles] == [cy.metrics() for cy in a.cycles]
    # averaged curves: the mean of the cycles' branches, with their spread
    grid_u, load, sd = a.averaged_points("loading")
    np.testing.assert_allclose(load, np.mean(F_M) * (grid_u / U_M) ** P, rtol=2e-3)
    np.testing.assert_allclose(sd, np.std(F_M, ddof=1) * (grid_u / U_M) ** P, rtol=2e-3)


def test_what_tester_exports_contain(tmp_path):
    """Unsorted and repeated points, a preload and an offset, noise, a missing last cycle, other units."""
    c, u, F = closed_form_rows()
    t = np.arange(u.size) * 0.1
    rng = np.random.default_rng(3)
    # shuffled rows with a time column; every row twice
    order = rng.permutation(u.size)
    rows = (np.r_[t[order], t[order]], np.r_[u[order], u[order]] * 1e3, np.r_[F[order], F[order]])
    a = analyse_cycle_file(write(tmp_path / "shuffled.csv", "time_s,u_mm,F_N", rows))
    check_against_exact(a)
    # a preload on the load cell and a displacement offset (crosshead not zeroed): removed
    a = analyse_cycle_file(write(tmp_path / "offset.csv", "u_mm,F_N", (u * 1e3 + 12.5, F + 0.07)))
    check_against_exact(a)
    assert a.preload == pytest.approx(0.07) and a.offset_u == pytest.approx(0.0125)
    # inches and pound-force in the header, and the same by flags for a header without units
    inch, lbf = 0.0254, 4.4482216152605
    a = analyse_cycle_file(write(tmp_path / "imperial.csv", "Displacement [in],Load (lbf)", (u / inch, F / lbf)))
    check_against_exact(a)
    a = analyse_cycle_file(write(tmp_path / "bare.csv", "u;F".replace(";", ","), (u / inch, F / lbf)),
                           u_unit="in", F_unit="lbf")
    check_against_exact(a)
    assert a.units == {"u": "in", "F": "lbf", "from": "flags"}
    # compression written as negative by the tester
    a = analyse_cycle_file(write(tmp_path / "negative.csv", "u_mm,F_N", (-u * 1e3, -F)), flip_sign=True)
    check_against_exact(a)
    # the test stopped inside the last cycle's release: four cycles, and a note
    cut = np.flatnonzero(c == 5)[300]
    a = analyse_cycle_file(write(tmp_path / "cut.csv", "cycle,u_mm,F_N", (c[:cut], u[:cut] * 1e3, F[:cut])))
    check_against_exact(a, F_m=F_M[:4])
    assert any("cycle 5" in n and "left out" in n for n in a.notes)
    # noise: 0.5 % of F_m on every force, and jitter of the displacement below the tolerance
    sigma = 0.025
    noisy_u = u + rng.normal(0.0, 2e-5, u.size)
    noisy_F = F + rng.normal(0.0, sigma, u.size)
    a = analyse_cycles(data(noisy_u, noisy_F))
    assert len(a.cycles) == 5
    for cy, fm in zip(a.cycles, F_M):
        noise_sd = cy.to_dict()["noise_sd_J"]
        assert cy.noise_sd == pytest.approx(sigma, rel=0.15)  # the estimated force noise
        want = exact(fm)
        # the trapezoid of noisy samples: within its bound plus 5 noise sds (and the tare's noise)
        assert abs(cy.E_compress - want["E_compress_J"]) <= (cy.bounds()["E_compress_J"]
                                                             + 5 * noise_sd["E_compress_J"] + 3 * sigma * U_M)
        assert abs(cy.E_release - want["E_release_J"]) <= (cy.bounds()["E_release_J"]
                                                           + 5 * noise_sd["E_release_J"] + 3 * sigma * U_M)


@pytest.mark.parametrize("case, message", [
    ("loading only", "no release branch"),
    ("swapped", "releases more energy than it stored"),
    ("buckling", "the force falls"),
    ("reversal", "reverses"),
    ("flat", "never"),
])
def test_what_cannot_be_a_cycle_is_refused_in_one_line(case, message):
    c, u, F = closed_form_rows(F_m=F_M[:3])
    if case == "loading only":
        x = np.linspace(0, U_M, 100)
        u, F = x, 5 * (x / U_M) ** P
    elif case == "swapped":  # the release branch above the loading one (time order lost)
        x = np.linspace(0, U_M, 200)
        u = np.r_[x, x[::-1][1:]]
        F = np.r_[5 * (x / U_M) ** Q, 5 * (x[::-1][1:] / U_M) ** P]
    elif case == "buckling":  # the force collapses by 20 % midway on loading
        F = np.where((np.r_[1, np.diff(u)] > 0) & (u > 0.05) & (u < 0.06), 0.8 * F, F)
    elif case == "reversal":  # the crosshead backs up 20 mm in the middle of the second loading
        x = np.linspace(0, U_M, 200)
        mid = np.linspace(0.06, 0.04, 20)
        u = np.r_[x, x[::-1][1:], x[x < 0.06], mid, x[x > 0.04], x[::-1][1:]]
        F = 5 * (u / U_M) ** 1.0
    elif case == "flat":
        u = np.zeros(50)
        F = np.ones(50)
    with pytest.raises(CycleError, match=message) as info:
        analyse_cycles(data(u, F))
    assert "\n" not in str(info.value)


def test_bad_files_and_units(tmp_path):
    c, u, F = closed_form_rows(F_m=F_M[:2])
    with pytest.raises(CycleFileError, match="states no displacement unit.*--u-unit"):
        analyse_cycle_file(write(tmp_path / "a.csv", "u,F_N", (u, F)))
    with pytest.raises(CycleFileError, match="unknown force unit 'furlong'"):
        analyse_cycle_file(write(tmp_path / "b.csv", "u_mm,F_furlong", (u, F)))
    with pytest.raises(CycleFileError, match="states mm but"):
        analyse_cycle_file(write(tmp_path / "c.csv", "u_mm,F_N", (u, F)), u_unit="in")
    with pytest.raises(CycleFileError, match="none is recognised as the force.*--F-column"):
        analyse_cycle_file(write(tmp_path / "d.csv", "u_mm,time_s", (u, F)))
    with pytest.raises(CycleFileError, match="does not exist"):
        analyse_cycle_file(tmp_path / "missing.csv")
    (tmp_path / "e.csv").write_text("u_mm,F_N\n1,2\n2,x\n3,4\n")
    with pytest.raises(CycleFileError, match="line 3.*'x' is not a number"):
        analyse_cycle_file(tmp_path / "e.csv")


def test_the_synthetic_example_is_the_scripts_output_and_gives_back_its_eta(tmp_path):
    out = tmp_path / "again.csv"
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_synthetic_cycle.py"), "--out", str(out)],
                   check=True, capture_output=True)
    assert out.read_text() == EXAMPLE.read_text()
    assert "SYNTHETIC" in EXAMPLE.read_text().splitlines()[0]
    a = analyse_cycle_file(EXAMPLE)
    s = a.summary()
    assert len(a.cycles) == 5
    # eta = 0.89 by construction of each cycle (before noise and sampling)
    assert abs(s["eta"]["mean"] - 0.89) <= s["eta"]["integration_bound"]
    assert s["u_max_m"]["mean"] == pytest.approx(0.110)
    assert a.preload == pytest.approx(0.03, abs=0.015)  # 5 noisy samples of sd 0.01 N


def test_cycle_command_and_the_two_commands_from_a_measurement_to_a_jump(capsys, tmp_path):
    assert main(["cycle", "--csv", str(EXAMPLE), "--json", "--preset", "nonlinear",
                 "--plot", str(tmp_path / "loops.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["cycles_used"] == 5 and out["model"]["R_n"] > 1
    assert (tmp_path / "loops.png").stat().st_size > 10_000
    eta = out["summary"]["eta"]["mean"]
    assert main(["jump", "--eta-from", str(EXAMPLE), "--json"]) == 0
    jump = json.loads(capsys.readouterr().out)
    assert jump["eta_from"]["eta"] == eta
    assert main(["jump", "--eta", str(eta), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["airtime_s"] == jump["airtime_s"]
    assert main(["jump", "--eta-from", str(EXAMPLE), "--eta", "0.9"]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["cycle", "--csv", str(EXAMPLE)]) == 0
    text = capsys.readouterr().out
    assert "R_n release" in text and "integration bound" in text


def test_calibrate_accepts_the_cycle_file(capsys):
    """The synthetic cycles' mean branch is the scaled model force: fitting kS_hat alone gives it back."""
    assert main(["calibrate", "--csv", str(EXAMPLE), "--fit", "kS_hat", "--json", "--max-evaluations", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["targets"]["kind"] == "force-displacement"
    fitted = out["fitted"]["kS_hat"]
    # the mean branch is 0.99 x the preset's force (mean softening of the five cycles) plus the
    # tare's noise: kS_hat (which carries most of the force) within 3 % of the preset's 0.0946
    assert fitted["value"] == pytest.approx(0.0946, rel=0.03)


# -- the appendix's crease test ----------------------------------------------------------------------
# Table (appendix): soft fold k_theta = 0.0011 N m/rad, k_hat = 0.0186 N/rad; stiff fold 0.0057 and
# 0.0946. The sample's crease length is not printed; k_theta / k_hat gives 59.1 mm and 60.3 mm, one
# length of 60 mm within the rounding of k_theta's two printed digits.
PALEO = {"soft": (0.0011, 0.0186), "stiff": (0.0057, 0.0946)}
LENGTH_MM = 60.0


@pytest.mark.parametrize("fold", sorted(PALEO))
def test_crease_stiffness_reproduces_the_appendix_table(fold, capsys):
    k_theta, k_hat = PALEO[fold]
    # a load test that this crease answers with the table's k_hat: 30 degrees of fold at 25 mm
    d_mm, theta0, theta_l = 25.0, 90.0, 60.0
    F = k_hat * LENGTH_MM * 1e-3 * float(np.radians(theta0 - theta_l)) / (d_mm * 1e-3)
    assert main(["crease-stiffness", "--force-N", repr(F), "--lever-mm", str(d_mm), "--theta0-deg", str(theta0),
                 "--theta-deg", str(theta_l), "--length-mm", str(LENGTH_MM), "--json"]) == 0
    load = json.loads(capsys.readouterr().out)["loads"][0]
    assert load["k_hat_N_per_rad"] == pytest.approx(k_hat, rel=1e-12)
    assert float(f"{load['k_theta_Nm_per_rad']:.2g}") == k_theta  # the table's two printed digits


def test_crease_stiffness_per_load_and_bad_input(capsys):
    test = CreaseTest.from_user_units([0.01, 0.02, 0.04], 30.0, 90.0, [80.0, 70.0, 50.0], 60.0)
    np.testing.assert_allclose(test.k_theta, np.array([0.01, 0.02, 0.04]) * 0.03 / np.radians([10.0, 20.0, 40.0]))
    np.testing.assert_allclose(test.k_hat, test.k_theta / 0.06)
    assert main(["crease-stiffness", "--force-N", "0.01", "--lever-mm", "30", "--theta-deg", "95",
                 "--length-mm", "60"]) == 2
    assert "below the rest angle" in capsys.readouterr().err
    assert main(["crease-stiffness", "--force-N", "0.01,0.02", "--lever-mm", "30", "--theta-deg", "80,70,60",
                 "--length-mm", "60"]) == 2
    assert "one per load" in capsys.readouterr().err
    assert main(["crease-stiffness", "--force-N", "-1", "--lever-mm", "30", "--theta-deg", "80",
                 "--length-mm", "60"]) == 2
    assert "F_perp" in capsys.readouterr().err


# -- files as testing machines write them (examples/lab_files, tools/make_lab_files.py) ------------------
# The truth comes from the generator's closed form (model force with a hysteresis factor, its
# energy the model's antiderivative), not from the reader: eta = (1 - b)/(1 + b) exactly.
LAB = ROOT / "examples" / "lab_files"
TOLERANCE = 1e-3   # the requirement on eta and R_n


def lab_generator():
    """tools/make_lab_files.py as a module (the tools folder is not a package)."""
    if "make_lab_files" not in sys.modules:
        spec = importlib.util.spec_from_file_location("make_lab_files", ROOT / "tools" / "make_lab_files.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules["make_lab_files"] = module  # its dataclass looks its module up there
        spec.loader.exec_module(module)
    return sys.modules["make_lab_files"]


LAB_FLAGS = json.loads((LAB / "truth.json").read_text())["flags"]
LAB_NOTES = {"negative_sign.csv": "sign convention", "dwell_at_turn.csv": "turn at u_max",
             "damper_step.csv": "turn at u_max", "decimal_comma.csv": "decimal comma",
             "two_row_header.csv": "units row", "preamble.csv": "preamble", "german.csv": "decimal comma",
             "latin1_um.csv": "Latin-1"}


def test_the_lab_files_are_the_scripts_output(tmp_path):
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_lab_files.py"), "--out", str(tmp_path)],
                   check=True, capture_output=True)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(p.name for p in LAB.iterdir())
    assert set(LAB_NOTES) | {"truth.json"} == set(names)
    for name in names:
        assert (tmp_path / name).read_bytes() == (LAB / name).read_bytes(), name


@pytest.mark.parametrize("name", sorted(LAB_NOTES))
def test_each_lab_file_gives_the_true_eta_and_R_n_through_cycle_and_jump(name, capsys):
    want = lab_generator().truth()
    path = str(LAB / name)
    assert main(["cycle", "--csv", path, "--json", *LAB_FLAGS[name]]) == 0
    out = json.loads(capsys.readouterr().out)
    s = out["summary"]
    assert out["cycles_used"] == 4
    for key in ("eta", "R_n_release", "R_n_compress"):
        assert abs(s[key]["mean"] - want[key]) <= TOLERANCE, key
    assert any(LAB_NOTES[name] in note for note in out["notes"]), out["notes"]
    assert main(["jump", "--eta-from", path, "--json", *LAB_FLAGS[name]]) == 0
    jump = json.loads(capsys.readouterr().out)["eta_from"]
    assert abs(jump["eta"] - want["eta"]) <= TOLERANCE and abs(jump["R_n_release"] - want["R_n_release"]) <= TOLERANCE
    assert jump["eta"] == s["eta"]["mean"]  # one reader, one analysis


def test_the_turn_is_reported_with_its_length_and_relaxation():
    gen = lab_generator()
    a = analyse_cycle_file(LAB / "dwell_at_turn.csv")
    t_step = gen.STEP_MM / gen.SPEED_MM_S
    top = gen.truth()["F_max_N"]
    for c in a.cycles:
        # the arrival sample and the dwell's samples; the force relaxes by the generator's law
        assert c.turn["samples"] == gen.DWELL_SAMPLES + 1
        assert c.turn["duration_s"] == pytest.approx(gen.DWELL_SAMPLES * t_step)
        relaxed = top * (1 - gen.DWELL_RELAXATION * (1 - np.exp(-gen.DWELL_SAMPLES / 4.0)))
        assert c.turn["force_drop_N"] == pytest.approx(top - relaxed, abs=2e-6)  # 6 written decimals
        assert c.F_max == pytest.approx(top, abs=1e-6)


def _sweep_file(tmp_path: Path, test, su: int, sF: int) -> Path:
    gen = lab_generator()
    t, u, F = gen.rows(test)
    lines = ["time_s,u_mm,F_N"] + gen._table(t, su * u, sF * F, ",")
    path = tmp_path / f"sweep_{su}_{sF}.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_sweep_sign_conventions_turns_and_noise_never_give_a_wrong_value(tmp_path):
    """u and F each written with either sign, a dwell, a damper step, noise, a load-cell offset,
    and every --sign: each result is the truth within 1e-3, or a refusal naming --sign."""
    gen = lab_generator()
    want = gen.truth()
    # noise small enough for 1e-3: R_n's F_max is one sample per cycle (sd 0.002 N of 5.1 N over
    # 2 cycles: 3e-4); larger noise moves R_n by its stated spread, not by a wrong reading
    # two cycles each: the truth is per cycle, and the sweep stays fast
    tests = {"plain": gen.Test(cycles=2), "dwell": gen.Test(cycles=2, dwell=12),
             "damper": gen.Test(cycles=2, damper_step=True), "noise": gen.Test(cycles=2, noise_F=0.002, noise_u=0.001),
             "all": gen.Test(cycles=2, dwell=8, damper_step=True, noise_F=0.002, noise_u=0.001),
             "offset": gen.Test(cycles=2, preload=0.4), "large offset": gen.Test(cycles=2, preload=-2.0)}
    accepted = 0
    for label, test in tests.items():
        for su in (1, -1):
            for sF in (1, -1):
                path = _sweep_file(tmp_path, test, su, sF)
                for sign in ("auto", "as-is", "flip", "flip-u", "flip-F"):
                    try:
                        a = analyse_cycle_file(path, sign=sign)
                    except CycleError as exc:
                        assert "--sign" in str(exc) and "\n" not in str(exc), (label, su, sF, sign, str(exc))
                        continue
                    s = a.summary()
                    for key in ("eta", "R_n_release", "R_n_compress"):
                        assert abs(s[key]["mean"] - want[key]) <= TOLERANCE, (label, su, sF, sign, key)
                    accepted += 1
                    if sign == "auto" and (su, sF) != (1, 1):
                        assert any("sign convention" in n for n in a.notes)
                # the detected convention reads every file but the one whose offset hides which
                # end is compressed (|F| = 2 N at rest, 3.1 N at u_max)
                if label != "large offset":
                    analyse_cycle_file(path)
    # per file: auto and the one matching --sign
    assert accepted == 2 * 4 * (len(tests) - 1) + 4


@pytest.mark.parametrize("text, argv, words", [
    # the German file without the column flags: the columns listed and the flag to pass
    (None, [], "has columns 1 'Prüfzeit [s]', 2 'Standardweg [mm]', 3 'Standardkraft [N]'; none is recognised as "
               "the displacement"),
    ("u_mm,F_N\n0,0\n1_0,2\n20,3\n", [], "line 3, column 'u_mm': '1_0' is not a number"),
    ("u_mm;F_N\n0;0\n1,5;2.5\n", [], "both decimal points and commas: pass --decimal"),
    ("u;F\n(mm);(lbf)\n0;0\n1;2\n", ["--F-unit", "N"], "column 'F' states lbf but --F-unit says N"),
    ("u [mm],F [N]\n(mm),(kN)\n0,0\n1,2\n", [], "line 2: column 'F [N]' states N in its name and kN"),
    ("u_mm,F_N\n0,0\n1,2\n2,3,4\n3,4\n", [], "line 4: 3 cells, the header has 2 (remove the line or mark"),
    ("u_mm;F_N\n0;0\n1,5;2\n", ["--decimal", "point"], "line 3, column 'u_mm': '1,5' is not a number (a finite "
                                                     "plain decimal number expected) (a decimal comma: pass "
                                                     "--decimal comma)"),
    ("a,b\n0,0\n1,2\n", ["--u-column", "5", "--F-column", "b"], "--u-column 5: cycle file"),
    ("Weg [mm],Kraft [N],Load [N]\n0,0,0\n1,2,2\n", [], "several force columns (2 'Kraft [N]', 3 'Load [N]'): pass "
                                                        "--F-column"),
    ("0,0\n1,2\n", [], "no header line"),
])
def test_format_refusals_name_the_line_and_the_flag(tmp_path, capsys, text, argv, words):
    path = LAB / "german.csv"
    if text is not None:
        path = tmp_path / "f.csv"
        path.write_text(text, encoding="utf-8")
    assert main(["cycle", "--csv", str(path), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1
    assert words in err, err


def test_column_flags_by_name_or_number_and_a_units_row_with_unit_flags(tmp_path):
    want = lab_generator().truth()
    by_number = analyse_cycle_file(LAB / "german.csv", reading=ReadingOptions(u_column="2", F_column="3"))
    by_name = analyse_cycle_file(LAB / "german.csv",
                                 reading=ReadingOptions(u_column="standardweg [mm]", F_column="Standardkraft"))
    assert by_number.eta == by_name.eta == pytest.approx(want["eta"], abs=TOLERANCE)
    # a units row fills in what the names do not state; a flag agreeing with it is accepted
    text = (LAB / "two_row_header.csv").read_text()
    (tmp_path / "flags.csv").write_text(text)
    a = analyse_cycle_file(tmp_path / "flags.csv", u_unit="mm")
    assert a.eta == pytest.approx(want["eta"], abs=TOLERANCE) and a.units["u"] == "mm"


def test_an_undecidable_sign_is_refused_by_all_three_commands(tmp_path, capsys):
    """A load-cell offset of -2 N in a 5 N test: |F| is 2 N at rest and 3.1 N compressed, too
    close to tell the ends apart. No command turns it into an eta: each names --sign."""
    path = _sweep_file(tmp_path, lab_generator().Test(cycles=2, preload=-2.0), 1, 1)
    for argv in (["cycle", "--csv", str(path)], ["jump", "--eta-from", str(path)],
                 ["calibrate", "--csv", str(path), "--fit", "kS_hat"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "cannot tell the sign convention" in err and "--sign as-is" in err and err.count("\n") == 1
    # the user's word settles it: the truth within 1e-3 (the offset is tared)
    assert main(["cycle", "--csv", str(path), "--sign", "as-is", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)["summary"]
    assert abs(s["eta"]["mean"] - lab_generator().truth()["eta"]) <= TOLERANCE
