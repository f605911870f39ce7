"""The cross-check kit: the exported tree passes fmpy's cross-check validation, its references agree
with the independent oracle, importers we run pass it, and ``verify`` fails a wrong result."""

from __future__ import annotations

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
