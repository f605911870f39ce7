"""``tmpjump validate`` end to end: every FMU built by the session fixtures, every check, once.

The full harness runs once per session (quick sine set, fewer co-simulation steps); the tests
below read its summary. What must hold: every check passes on a fresh
build, the report and its figures are written, the three linearisations agree to 1e-6, the
small-signal gain and phase agree to 1 %, and the co-simulation converges with order ~1.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tmpjump.harness.report import run_validation
from tmpjump.cli import main


@pytest.fixture(scope="module")
def validation(python_fmus: dict[str, Path], native_fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("validation")
    paths = sorted(python_fmus.values()) + sorted(native_fmus.values())
    return run_validation(paths, out, quick=True, cosim=True)


def _rows(validation, subject: str | None = None, contains: str = "") -> list:
    return [c for c in validation.checks if (subject is None or c.subject == subject) and contains in c.name]


def test_every_check_passes_on_a_fresh_build(validation) -> None:
    bad = [f"{c.subject}: {c.name} = {c.measured} (limit {c.relation} {c.threshold}) {c.detail}"
           for c in validation.checks if not c.passed]
    assert not bad, "\n".join(bad)
    subjects = {c.subject for c in validation.checks}
    for label in ("python/TMPJumper", "python/TMPSpringDamper", "fmi2/TMPJumper", "fmi2/TMPSpringDamper",
                  "fmi3/TMPJumper", "fmi3/TMPSpringDamper"):
        assert label in subjects


def test_report_summary_and_figures_are_written(validation) -> None:
    report = validation.report.read_text()
    assert report.startswith("# FMU validation report")
    summary = json.loads((validation.out_dir / "summary.json").read_text())
    assert summary["failed"] == 0 and summary["passed"] == len(validation.checks)
    assert len(summary["figures"]) >= 20
    for fig in summary["figures"]:
        path = Path(fig)
        assert path.is_file() and path.stat().st_size > 10_000, fig
        assert f"]({path.relative_to(validation.out_dir).as_posix()})" in report


@pytest.mark.parametrize("label", ("fmi2/TMPJumper", "fmi3/TMPJumper"))
def test_three_linearisations_agree(validation, label: str) -> None:
    rows = _rows(validation, label, "vs analytic Jacobian")
    assert len(rows) == 16  # 2 operating points x (directional derivatives, finite differences) x A, B, C, D
    assert all(r.threshold == 1e-6 and r.passed for r in rows)


@pytest.mark.parametrize("label", ("python/TMPJumper", "fmi2/TMPJumper", "fmi3/TMPJumper"))
def test_small_signal_gain_and_phase_within_one_percent(validation, label: str) -> None:
    gains, phases = _rows(validation, label, "gain rel. error"), _rows(validation, label, "phase error")
    interfaces = 1 if label.startswith("python") else 2
    assert len(gains) == len(phases) == 2 * interfaces  # ground and flight at w_n, per interface
    assert all(r.threshold == 0.01 and r.passed for r in gains + phases)
    steps = _rows(validation, label, ": step ")
    assert len(steps) == 2 * interfaces and all(r.passed for r in steps)


def test_cosimulation_converges_with_first_order(validation) -> None:
    orders = [r for r in validation.checks if r.group == "cosim" and "order of" in r.name]
    assert {r.name.split(" release")[0] for r in orders} == {"libcosim", "fmpy"}
    assert all(r.passed and 0.8 <= r.measured < 1.5 for r in orders), [(r.name, r.measured) for r in orders]
    demos = [r for r in validation.checks if r.group == "cosim" and "demo" in r.name]
    assert len(demos) >= 4 and all(r.passed for r in demos)  # the three-FMU system and each TMPJumper
    assert (validation.out_dir / "figures" / "cosim_convergence.png").is_file()


def test_cli_exit_status_counts_failed_checks(python_fmus: dict[str, Path], tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    # The harness's own mass FMU is a valid FMU but not one of ours: one failed row, exit status 1.
    from tmpjump.harness.massfmu import build_mass_fmu

    mass = build_mass_fmu(tmp_path / "m")
    status = main(["validate", "--fmu", str(mass), "--out", str(tmp_path / "v"), "--json", "--no-cosim"])
    out = json.loads(capsys.readouterr().out)
    assert status == 1 and out["failed"] == 1
    assert "not one of TMPSpringDamper, TMPJumper" in out["checks"][0]["detail"]
    assert main(["validate", "--fmu", str(tmp_path / "missing.fmu")]) == 2
    assert capsys.readouterr().err.startswith("error: no such FMU file")
