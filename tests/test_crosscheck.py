"""The cross-check kit: the exported tree passes fmpy's cross-check validation, its references agree
with the independent oracle, importers we run pass it, and ``verify`` fails a wrong result."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import oracle_model as oracle
from tmpjump.cli import main
from tmpjump.harness import crosscheck as xc


@pytest.fixture(scope="module")
def tree(native_fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The exported tree of this session's FMUs; the linear-preset variant only for the host
    (building it for five platforms is what ``tmpjump crosscheck export`` does, and takes minutes)."""
    out = tmp_path_factory.mktemp("crosscheck")
    fmu_dir = native_fmus["fmi2/TMPJumper"].parent.parent
    xc.export(out, fmu_dir, platforms="x86_64-linux", measure_euler=False)
    return out


def case_dir(tree: Path, fmi: str, kind: str, name: str) -> Path:
    platform = {"2.0": "linux64", "3.0": "x86_64-linux"}[fmi]
    return tree / "fmus" / fmi / kind / platform / "tmpjump" / xc.__version__ / name


def test_the_tree_passes_fmpys_cross_check_validation(tree: Path) -> None:
    assert xc.validate_tree(tree) == []
    folders = sorted(p.parent for p in (tree / "fmus").rglob("*_ref.opt"))
    # the 3 cases of the shipped FMUs on their 5 FMI 3 and 3 FMI 2 platforms, ME and CS, and the
    # linear-preset variant (built for the host only here) in ME and CS of both versions
    assert len(folders) == 3 * 2 * 5 + 3 * 2 * 3 + 2 + 2
    for folder in folders:
        names = {p.name for p in folder.iterdir()}
        assert {f"{folder.name}.fmu", f"{folder.name}_ref.csv", f"{folder.name}_ref.opt", "ReadMe.md"} <= names
        assert (f"{folder.name}_in.csv" in names) == xc.CASES[folder.name].has_inputs


def test_each_file_is_stored_once(tree: Path) -> None:
    real = [p for p in (tree / "fmus").rglob("*") if p.is_file() and not p.is_symlink()]
    assert len(real) == sum(5 if c.has_inputs else 4 for c in xc.CASES.values()) * 2
    for link in (p for p in (tree / "fmus").rglob("*") if p.is_symlink()):
        assert not Path(link.readlink()).is_absolute() and link.resolve().is_file()


def test_references_agree_with_the_oracle(tree: Path) -> None:
    """Lift-off and landing in the reference files against the independent oracle's release jump."""
    for name, preset in (("TMPJumper", "nonlinear"), ("TMPJumperLinear", "linear")):
        ref = xc.read_csv(case_dir(tree, "2.0", "me", name) / f"{name}_ref.csv")
        expected = oracle.jump(oracle.PRESETS[preset])
        airborne = np.flatnonzero(ref["y1"] > 0)
        t_liftoff, t_landing = ref["time"][airborne[0]], ref["time"][airborne[-1]]
        step = xc.CASES[name].step
        assert expected["t_liftoff"] <= t_liftoff <= expected["t_liftoff"] + step
        assert t_landing <= expected["t_landing"] <= t_landing + step
        assert np.max(ref["y1"]) == pytest.approx(expected["clearance"], rel=1e-4)  # 1 ms samples of the apex
    spring = xc.read_csv(case_dir(tree, "3.0", "cs", "TMPSpringDamper") / "TMPSpringDamper_ref.csv")
    p = oracle.PRESETS["nonlinear"]
    u, u_dot = xc.spring_inputs(xc.CASES["TMPSpringDamper"], spring["time"])
    for k in range(0, spring.size, 97):
        assert spring["F_spring"][k] == pytest.approx(oracle.force(p, float(u[k])), rel=1e-9, abs=1e-12)
        assert spring["F"][k] == pytest.approx(oracle.force(p, float(u[k])) + oracle.damping(p) * u_dot[k],
                                               rel=1e-9, abs=1e-12)
    theta = np.degrees(spring["theta_M"])
    assert theta.min() < 38.0 and theta.max() > 70.0  # both crease-law kinks are crossed


def test_importers_we_run_pass_and_verify_reads_their_results(tree: Path, tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    folders = xc.run_importers(tree, tmp_path, cases=("TMPJumperRepeated", "TMPSpringDamper"))
    tools = {(f.parts[-8], f.parts[-7], f.parts[-6], f.parts[-5]) for f in folders}
    assert ("2.0", "me", "linux64", "fmpy") in tools and ("3.0", "cs", "x86_64-linux", "fmpy") in tools
    assert ("2.0", "cs", "linux64", "libcosim") in tools
    assert all((f / "passed").exists() for f in folders), [f for f in folders if not (f / "passed").exists()]
    assert main(["crosscheck", "verify", "--dir", str(tmp_path / "results")]) == 0
    assert "FAILED" not in capsys.readouterr().out


def test_verify_fails_a_wrong_result_and_draws_the_band(tree: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    """The reference with the jump 5 ms late: outside the band (one output interval of shift)."""
    src = case_dir(tree, "2.0", "cs", "TMPJumper") / "TMPJumper_ref.csv"
    ref = xc.read_csv(src)
    late = ref.copy()
    for name in xc.CASES["TMPJumper"].outputs:
        late[name] = np.interp(ref["time"] - 0.005, ref["time"], ref[name])
    out = tmp_path / "TMPJumper_out.csv"
    out.write_text(xc.csv_text(list(late.dtype.names), np.column_stack([late[n] for n in late.dtype.names])))
    plot = tmp_path / "band.png"
    assert main(["crosscheck", "verify", str(out), "--case", "TMPJumper", "--plot", str(plot)]) == 1
    text = capsys.readouterr().out
    assert "FAILED" in text and plot.stat().st_size > 0
    out.write_text(src.read_text())
    assert main(["crosscheck", "verify", str(out), "--case", "TMPJumper"]) == 0


@pytest.mark.parametrize("argv, words", [
    (["crosscheck", "verify", "x.csv", "--case", "Nope"], "unknown case 'Nope'"),
    (["crosscheck", "verify"], "give one RESULT file or --dir FOLDER"),
    (["crosscheck", "export", "--out", "{tmp}/t", "--fmu-dir", "{tmp}/none"], "run 'tmpjump build' first"),
])
def test_bad_input_is_one_line(argv: list[str], words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main([a.format(tmp=tmp_path) for a in argv])
    err = capsys.readouterr().err.strip()
    assert code == 2 and words in err and len(err.splitlines()) == 1


# -- the verifier judges every sample, or refuses -----------------------------------------------
STATED_WIDTH = 3
"""The band's width in output samples, as the kit's ReadMe states it (one neighbour each side)."""
STATED_HEIGHT = 2e-3
"""The band's half-height as a fraction of each output's range, as the ReadMe states it."""


@pytest.fixture(scope="module")
def references() -> dict[str, np.ndarray]:
    return {name: xc.reference_table(case) for name, case in xc.CASES.items()}


@pytest.fixture
def cli_references(references, monkeypatch: pytest.MonkeyPatch) -> dict[str, np.ndarray]:
    """The CLI's references from the module's fixture, not recomputed by the reference solver per call."""
    monkeypatch.setattr(xc, "reference_table", lambda case: references[case.name])
    return references


def write_result(path: Path, table: np.ndarray) -> Path:
    names = list(table.dtype.names or ())
    path.write_text(xc.csv_text(names, np.column_stack([table[n] for n in names])))
    return path


def _edited(ref: np.ndarray, edit) -> np.ndarray:
    out = ref.copy()
    edit(out)
    return out


def _first_sample_off(r: np.ndarray) -> None:
    r["y1"][0] += 0.01  # fmpy's validate_signal never judges the first and last sample


def _last_sample_off(r: np.ndarray) -> None:
    r["v2"][-1] += 1.0


WRONG_RESULTS = {
    "time times 1e300": lambda r: r["time"].__imul__(1e300),
    "one time NaN": lambda r: r["time"].__setitem__(5, np.nan),
    "one time inf": lambda r: r["time"].__setitem__(-1, np.inf),
    "times reversed": lambda r: r["time"].__setitem__(slice(None), r["time"][::-1].copy()),
    "starts late": lambda r: r["time"].__iadd__(1e-3),
    "stops early": lambda r: r["time"].__imul__(0.99),
    "first sample off": _first_sample_off,
    "last sample off": _last_sample_off,
    "an output NaN": lambda r: r["u"].__setitem__(7, np.nan),
    "two times swapped": lambda r: r["time"].__setitem__([100, 101], r["time"][[101, 100]]),
}


def _going_back(ref: np.ndarray) -> np.ndarray:
    """The reference with two extra rows (as an ME importer writes at events) whose times go back
    by 0.3 ms, no step longer than the output interval, values interpolated from the reference."""
    extra = np.zeros(2, dtype=ref.dtype)
    extra["time"] = [0.1005, 0.1002]
    for name in ref.dtype.names[1:]:
        extra[name] = np.interp(extra["time"], ref["time"], ref[name])
    return np.concatenate([ref[:101], extra, ref[101:]])


@pytest.mark.parametrize("what", sorted(WRONG_RESULTS))
def test_verify_fails_a_result_with_a_wrong_time_axis_or_sample(what: str, cli_references, tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    ref = cli_references["TMPJumper"]
    out = write_result(tmp_path / "TMPJumper_out.csv", _edited(ref, WRONG_RESULTS[what]))
    assert main(["crosscheck", "verify", str(out), "--case", "TMPJumper"]) == 1
    assert capsys.readouterr().out.startswith("FAILED")


def test_verify_fails_results_that_skip_or_overrun_the_range(references, tmp_path: Path) -> None:
    ref = references["TMPJumper"]
    case = xc.CASES["TMPJumper"]
    assert xc.verify_result(ref, ref, case).passed
    gap = np.delete(ref, 300)
    assert "skips" in " ".join(xc.verify_result(gap, ref, case).problems)
    assert "decreases 1 times" in " ".join(xc.verify_result(_going_back(ref), ref, case).problems)
    short = ref[:-100]  # the reference's own values, but only to 0.53 s
    assert "covers" in " ".join(xc.verify_result(short, ref, case).problems)
    longer = np.concatenate([ref, ref[-1:]])
    longer["time"][-1] += case.step
    assert not xc.verify_result(longer, ref, case).passed
    missing = ref[["time", "y1", "v1", "y2", "v2"]]
    verdict = xc.verify_result(missing, ref, case)
    assert not verdict.passed and any(s.name == "u" and "missing" in s.detail for s in verdict.signals)


def _huge(p: Path) -> Path:
    with open(p, "wb") as f:
        f.truncate(xc.MAX_RESULT_BYTES + 1)  # sparse: no disk space used
    return p


UNREADABLE = {
    "empty": (lambda p: (p.write_text(""), p)[1], "is empty"),
    "header only": (lambda p: (p.write_text('"time","y1"\n'), p)[1], "0 data rows"),
    "one row": (lambda p: (p.write_text('"time","y1"\n0,0\n'), p)[1], "1 data rows"),
    "not numbers": (lambda p: (p.write_text('"time","y1"\n0,a\n1,2\n'), p)[1], "not a row of numbers"),
    "ragged": (lambda p: (p.write_text('"time","y1"\n0,1\n1\n'), p)[1], "1 values"),
    "a name twice": (lambda p: (p.write_text('"time","time"\n0,1\n1,2\n'), p)[1], "distinct"),
    "binary": (lambda p: (p.write_bytes(b"\xff\xfe\x00\x01"), p)[1], "not utf-8"),
    "FIFO": (lambda p: (os.mkfifo(p), p)[1], "FIFO"),
    "/dev/zero": (lambda p: (p.symlink_to("/dev/zero"), p)[1], "character device"),
    "a folder": (lambda p: (p.mkdir(), p)[1], "folder"),
    "huge": (_huge, "at most"),
    "missing": (lambda p: p, "does not exist"),
}


@pytest.mark.parametrize("what", sorted(UNREADABLE))
def test_verify_refuses_an_unreadable_result_in_one_line(what: str, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    make, words = UNREADABLE[what]
    (tmp_path / "TMPJumper").mkdir()
    path = make(tmp_path / "TMPJumper" / "TMPJumper_out.csv")
    assert main(["crosscheck", "verify", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "internal error" not in err, err


def test_verify_dir_refuses_a_result_linked_from_outside(cli_references, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    references = cli_references
    outside = write_result(tmp_path / "elsewhere.csv", references["TMPJumper"])
    folder = tmp_path / "results" / "TMPJumper"
    folder.mkdir(parents=True)
    (folder / "TMPJumper_out.csv").symlink_to(outside)
    assert main(["crosscheck", "verify", "--dir", str(tmp_path / "results")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "outside" in err
    (folder / "TMPJumper_out.csv").unlink()
    write_result(folder / "TMPJumper_out.csv", references["TMPJumper"])
    assert main(["crosscheck", "verify", "--dir", str(tmp_path / "results")]) == 0


@pytest.mark.parametrize("band", [dict(dx=xc.BAND_DX, dy=xc.BAND_DY, num=None),
                                  dict(dx=xc.CROSS_CHECK_DX, dy=xc.CROSS_CHECK_DY, num=1000)])
def test_the_band_is_fmpys_band(band, references) -> None:
    """Our band against fmpy.util.validate_signal's (the FMI cross-check's own implementation)."""
    from fmpy.util import validate_signal

    for name, case in xc.CASES.items():
        ref = references[name]
        for out in case.outputs:
            num = band["num"] or ref.size
            mine = xc.reference_band(ref["time"], ref[out], num=num, dx=band["dx"], dy=band["dy"])
            theirs = validate_signal(ref["time"], ref[out], ref["time"].copy(), ref[out], num=num, dx=band["dx"],
                                     dy=band["dy"])[:3]
            inner = slice(band["dx"] // 2, num - band["dx"] // 2)  # the ends differ by design (docstring)
            for a, b in zip(mine, theirs):
                np.testing.assert_allclose(a[inner], b[inner], rtol=0, atol=1e-12 * max(1.0, float(np.max(np.abs(b)))))


@pytest.mark.parametrize("name", sorted(xc.CASES))
def test_a_result_half_an_interval_early_passes_at_the_stop_too(name: str, references) -> None:
    """The last sample's band reaches one interval past the stop, as every other sample's: the
    reference continued by the reference solver past the stop, half an interval early, passes."""
    import dataclasses

    case, ref = xc.CASES[name], references[name]
    longer = xc.reference_table(dataclasses.replace(case, stop=case.stop + case.step))
    early = ref.copy()
    for out in case.outputs:
        early[out] = np.interp(ref["time"] + 0.5 * case.step, longer["time"], longer[out])
    assert xc.verify_result(early, ref, case).passed


# -- the band pinned from both sides, for every case -------------------------------------------
def _outside_by_definition(ref: np.ndarray, name: str, y: np.ndarray, width: int = STATED_WIDTH,
                           height: float = STATED_HEIGHT) -> bool:
    """Whether a result on the output grid leaves the stated band: sample k may lie between the
    reference's minimum and maximum over ``width`` samples around k (past the ends the reference
    goes on along its end intervals), widened by ``height`` of its range."""
    y_ref = ref[name]
    w = height * float(np.max(y_ref) - np.min(y_ref))
    half = width // 2
    ends = ([y_ref[0] - (y_ref[1] - y_ref[0]) * k for k in range(half, 0, -1)],
            [y_ref[-1] + (y_ref[-1] - y_ref[-2]) * k for k in range(1, half + 1)])
    window = np.lib.stride_tricks.sliding_window_view(np.concatenate([ends[0], y_ref, ends[1]]), width)
    return bool(np.any((y < window.min(axis=1) - w) | (y > window.max(axis=1) + w)))


def test_the_readme_states_the_band_the_tests_pin() -> None:
    text = xc.readme(xc.CASES["TMPJumper"], 2, {})
    assert f"{STATED_WIDTH} output samples wide" in text and f"{STATED_HEIGHT:g} of the output's range" in text


@pytest.mark.parametrize("name", sorted(xc.CASES))
def test_the_band_height_is_pinned_from_both_sides(name: str, references) -> None:
    """Each output moved by 0.99 of the stated half-height passes; by 1.01 it fails (the reference's
    extreme sample then leaves)."""
    case, ref = xc.CASES[name], references[name]
    for out in case.outputs:
        w = STATED_HEIGHT * float(np.max(ref[out]) - np.min(ref[out]))
        for sign in (1.0, -1.0):
            inside = _edited(ref, lambda r: r[out].__iadd__(sign * 0.99 * w))
            outside = _edited(ref, lambda r: r[out].__iadd__(sign * 1.01 * w))
            assert not _outside_by_definition(ref, out, inside[out]) and _outside_by_definition(ref, out, outside[out])
            assert xc.verify_result(inside, ref, case).passed, (out, sign)
            assert not xc.verify_result(outside, ref, case).passed, (out, sign)


SHIFTS = (1.0, 1.02, 1.05, 1.1, 1.2, 1.35, 1.5, 1.75, 2.0)
"""Time shifts tried, in output intervals (1: the stated tolerance, events one interval late or early)."""


def _shifted(ref: np.ndarray, case: xc.Case, shift: float) -> np.ndarray:
    """The reference delayed by ``shift`` s (negative: early), on the output grid."""
    out = ref.copy()
    for name in case.outputs:
        out[name] = np.interp(ref["time"] - shift, ref["time"], ref[name])
    return out


@pytest.mark.parametrize("name", sorted(xc.CASES))
@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["late", "early"])
def test_the_band_width_is_pinned_from_both_sides(name: str, sign: float, references) -> None:
    """A shift of one output interval is inside the stated band; the verifier passes the largest
    tried shift the stated band holds and fails the next, the smallest that leaves it."""
    case, ref = xc.CASES[name], references[name]

    def leaves(shift: float, width: int = STATED_WIDTH) -> bool:
        moved = _shifted(ref, case, sign * shift * case.step)
        return any(_outside_by_definition(ref, out, moved[out], width=width) for out in case.outputs)

    assert not leaves(SHIFTS[0])
    k_out = next(k for k, s in enumerate(SHIFTS) if leaves(s))  # StopIteration: even 2 intervals stay inside
    s_in, s_out = SHIFTS[k_out - 1], SHIFTS[k_out]
    assert leaves(s_in, width=1)  # the width matters at s_in: a band without neighbours fails it
    assert xc.verify_result(_shifted(ref, case, sign * s_in * case.step), ref, case).passed
    assert not xc.verify_result(_shifted(ref, case, sign * s_out * case.step), ref, case).passed


# -- the ReadMe's advice on explicit Euler ------------------------------------------------------
def test_euler_is_measured_at_step_equal_to_the_output_interval(native_fmus: dict[str, Path], references) -> None:
    """fmpy's ME loop takes one Euler step per output interval: at 0.1 ms the run must really step
    at 0.1 ms (at the case's 1 ms interval it ends at the fold limit at 0.04 s), and its airtime is
    then within Euler's first-order error of the oracle's (0.69 % measured; 1.5 % bounds it)."""
    case = xc.CASES["TMPJumper"]
    trial = xc.euler_trial(native_fmus["fmi2/TMPJumper"], case, references["TMPJumper"], 1e-4)
    assert trial.result is not None, trial.outcome
    expected = oracle.jump(oracle.PRESETS["nonlinear"])
    up = np.flatnonzero(trial.result["y1"] > 0)
    airtime = trial.result["time"][up[-1]] - trial.result["time"][up[0]]
    assert airtime == pytest.approx(expected["t_landing"] - expected["t_liftoff"], rel=1.5e-2)
    assert trial.cross_check_passed
    coarse = xc.euler_trial(native_fmus["fmi2/TMPJumper"], case, references["TMPJumper"], 1e-3)
    assert coarse.result is None and "fold limit" in coarse.outcome


def test_the_euler_advice_reads_as_a_sentence() -> None:
    trials = [xc.EulerTrial(1e-3, "stops with the FMU's error (fold limit reached at t = 0.04 s)"),
              xc.EulerTrial(1e-4, "leaves the band (v1)", True), xc.EulerTrial(5e-5, "passes", True)]
    advice = xc.euler_advice(trials)
    assert advice.startswith("of 1, 0.1, 0.05 ms, the largest step inside this kit's band is 0.05 ms, inside the "
                             "FMI cross-check's band 0.1 ms (1 ms stops")
    assert "band is none, inside the FMI cross-check's band none" in xc.euler_advice(trials[:1])
    text = xc.readme(xc.CASES["TMPJumper"], 2, {"euler": advice})
    sentence = " ".join(text.split())
    assert f"output interval equal to the step (that loop takes one Euler step per output interval), measured at " \
           f"export: {advice}. A variable-step solver" in sentence
    assert "is none of" not in sentence
