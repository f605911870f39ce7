"""The harness can fail: deliberately wrong FMUs must give FAIL on the right rows, and only there.

1. A copy of the native FMI 2 TMPJumper whose modelDescription.xml says kM_hat is 3 % stiffer
   than the nonlinear preset (the binary is unchanged; an importer that applies the start values,
   as the harness does for the nonlinear preset, runs the stiffer bellow).
2. The pythonfmu TMPJumper with its doStep replaced by a naive one that checks lift-off and
   landing only at the communication points (the mistake ARCHITECTURE.md's "CS: an internal
   adaptive integrator that locates lift-off and landing inside doStep" rules out).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tmpjump.harness import linear, reference, static
from tmpjump.harness.fmus import inspect_fmu
from tmpjump.model.presets import preset_jumper

KM_FACTOR = 1.03


def _rewrite(src: Path, dst: Path, edit: dict[str, "callable"]) -> Path:
    """A copy of an FMU archive with some members rewritten by ``edit[name](bytes) -> bytes``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename in edit:
                data = edit[item.filename](data)
            zout.writestr(item, data)
    return dst


def _perturb_start(xml: bytes, name: str, factor: float) -> bytes:
    text = xml.decode()
    block = re.search(rf'<(ScalarVariable|Float64)[^>]*name="{name}"[^>]*?(/>|>.*?</\1>)', text, re.S)
    assert block, f"no variable {name} in the modelDescription"
    start = re.search(r'start="([^"]+)"', block.group(0))
    assert start
    new_block = block.group(0).replace(start.group(0), f'start="{float(start.group(1)) * factor!r}"')
    return text.replace(block.group(0), new_block).encode()


STEP_BOUNDARY_SLAVE = '''

# --- appended by tests/test_harness_wrong.py: a deliberately wrong variant ------------------------
from scipy.integrate import solve_ivp as _solve_ivp

_CorrectTMPJumper = TMPJumper


class TMPJumper(_CorrectTMPJumper):
    """Deliberately wrong: lift-off and landing are checked only at the communication points."""

    def _step(self, model, t, h):
        system, F, mode = model.system, float(self._values["F_ext"]), self._mode
        sol = _solve_ivp(lambda tt, y: system.derivatives(y, mode, F), (t, t + h), self._x,
                         method="DOP853", rtol=1e-10, atol=1e-12)
        x, rec = sol.y[:, -1].copy(), self._record
        if mode == FLIGHT:
            rec.clearance = max(rec.clearance, float(np.max(sol.y[0])))
            if x[0] <= 0.0:  # landed somewhere in the step: noticed only now
                x[0] = x[1] = 0.0
                mode = GROUND
                rec.t_landing = t + h
                rec.airtime = rec.t_landing - rec.t_liftoff
        elif system.liftoff_indicator(x) <= 0.0:  # lifted off somewhere in the step
            mode = FLIGHT
            rec.t_liftoff, rec.clearance, rec.jumps = t + h, 0.0, rec.jumps + 1
        self._x, self._mode = x, mode
'''


@pytest.fixture(scope="module")
def stiff_fmu(native_fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory):
    dst = tmp_path_factory.mktemp("wrong") / "TMPJumper.fmu"
    _rewrite(native_fmus["fmi2/TMPJumper"], dst,
             {"modelDescription.xml": lambda b: _perturb_start(b, "kM_hat", KM_FACTOR)})
    info = inspect_fmu(dst)
    yield info
    info.cleanup()


@pytest.fixture(scope="module")
def step_boundary_fmu(python_fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory):
    dst = tmp_path_factory.mktemp("wrong_cs") / "TMPJumper.fmu"
    _rewrite(python_fmus["TMPJumper"], dst,
             {"resources/TMPJumper.py": lambda b: b + STEP_BOUNDARY_SLAVE.encode()})
    info = inspect_fmu(dst)
    yield info
    info.cleanup()


def _verdicts(checks) -> dict[str, bool]:
    return {c.name: c.passed for c in checks}


def test_perturbed_stiffness_fails_the_start_value_and_nonlinear_rows_only(stiff_fmu) -> None:
    v = _verdicts(static.static_checks(stiff_fmu))
    assert v.pop("start values vs nonlinear preset: max rel. deviation") is False
    assert all(v.values()), v  # fmpy, fmutool, interface: the file itself is a valid FMU
    checks, _ = reference.validate_jumper(stiff_fmu, cs_steps=(1e-2,))
    v = _verdicts(checks)
    for itf in ("ME (CVode)", "CS 10 ms"):
        for quantity in ("airtime rel. error", "clearance rel. error", "t_liftoff rel. error", "y1 max abs error",
                         "y2 max abs error"):
            # the nonlinear preset runs with the FMU's start values: the stiffer bellow
            assert v[f"nonlinear {itf}: {quantity}"] is False, (itf, quantity)
            # the linear preset sets every parameter: the same binary is right
            assert v[f"linear {itf}: {quantity}"] is True, (itf, quantity)


def test_perturbed_stiffness_fails_the_state_matrix_not_the_input_matrix(stiff_fmu) -> None:
    cmp = linear.compare_matrices(stiff_fmu, "ground")
    v = _verdicts(linear.matrix_checks(stiff_fmu, cmp))
    for src in ("directional derivatives", "finite differences"):
        assert v[f"ground: A from {src} vs analytic Jacobian, max rel. error"] is False
        # B = -1/m2, C and D are geometry: a stiffness does not enter them
        for M in "BCD":
            assert v[f"ground: {M} from {src} vs analytic Jacobian, max rel. error"] is True
    # and the FMU's own two linearisations still agree with each other (it is self-consistent)
    assert linear.matrix_error(cmp.finite_difference.A, cmp.directional.A) < 1e-6


# pythonfmu imports a slave by its module name ("TMPJumper") into the importing process, and a
# later FMU with the same module name would run the cached code: the wrong FMU runs in a process
# of its own, so that it can neither pass for nor contaminate the genuine python/TMPJumper.
_CHILD = """
import json, sys
from tmpjump.harness import reference, static
from tmpjump.harness.fmus import inspect_fmu
info = inspect_fmu(sys.argv[1])
checks = static.static_checks(info)
checks += reference.validate_jumper(info, presets=("nonlinear",), cs_steps=(1e-2,))[0]
print(json.dumps([[c.name, c.passed, c.measured] for c in checks]))
"""


def test_step_boundary_events_fail_the_event_rows(step_boundary_fmu) -> None:
    done = subprocess.run([sys.executable, "-c", _CHILD, str(step_boundary_fmu.path)], capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = json.loads(done.stdout.strip().splitlines()[-1])
    v = {name: ok for name, ok, _ in rows}
    assert all(ok for name, ok in v.items() if name in [c.name for c in static.static_checks(step_boundary_fmu)])
    for quantity in ("airtime rel. error", "t_liftoff rel. error", "clearance rel. error", "y1 max abs error"):
        assert v[f"nonlinear CS 10 ms: {quantity}"] is False, quantity
    # a late landing is the larger error: the airtime is off by more than a millisecond (> 1.7e-3 relative)
    assert {name: m for name, _, m in rows}["nonlinear CS 10 ms: airtime rel. error"] > 1.7e-3


def test_a_second_pythonfmu_with_the_same_module_is_refused(python_fmus: dict[str, Path], step_boundary_fmu) -> None:
    # What run_validation does before it loads an FMU (nothing is loaded here): the first pythonfmu
    # FMU of a slave module is validated, a second one with the same module gets one failed row.
    from tmpjump.harness.report import _pythonfmu_clash

    genuine = inspect_fmu(python_fmus["TMPJumper"])
    try:
        seen: dict[str, str] = {}
        assert _pythonfmu_clash(genuine, seen) is None
        clash = _pythonfmu_clash(step_boundary_fmu, seen)
        assert clash is not None and [c.passed for c in clash.checks] == [False]
        assert "already loaded from python/TMPJumper" in clash.checks[0].detail
    finally:
        genuine.cleanup()


def test_the_unperturbed_originals_pass_the_same_rows(native_fmus: dict[str, Path]) -> None:
    # The control group: the same checks on the file the stiff copy was made from.
    info = inspect_fmu(native_fmus["fmi2/TMPJumper"])
    try:
        assert all(c.passed for c in static.static_checks(info))
        checks, _ = reference.validate_jumper(info, presets=("nonlinear",), cs_steps=(1e-2,))
        assert all(c.passed for c in checks), [c.name for c in checks if not c.passed]
    finally:
        info.cleanup()
    assert preset_jumper("nonlinear").design.kM_hat == 0.0186


def test_the_fixtures_unzip_under_pytests_temporary_directory(stiff_fmu, step_boundary_fmu,
                                                              tmp_path_factory: pytest.TempPathFactory) -> None:
    # Under the system temp folder, another program may delete an unzipped FMU mid-run
    # (tests/conftest.py points tempfile at the session's own folder).
    base = tmp_path_factory.getbasetemp().resolve()
    for info in (stiff_fmu, step_boundary_fmu):
        assert info.unzipdir.resolve().is_relative_to(base), info.unzipdir
        assert (info.unzipdir / "modelDescription.xml").is_file()
