"""No Python needed: a C program (tests/c_host/release_jump_host.c) runs the FMI 2 TMPJumper binary.

The host is compiled here with gcc, dlopens the binary of the extracted FMU, runs the release
jump in Co-Simulation and prints the airtime and clearance, which must match the reference
solver. Under valgrind memcheck the same run (which also walks FMU state save/restore/serialize,
reset, a second instance, an illegal call and a rejected NaN input) must show zero errors and
zero leaks.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest
from fmpy import extract

HOST_SOURCE = Path(__file__).parent / "c_host" / "release_jump_host.c"


@pytest.fixture(scope="module")
def host(native_fmus, tmp_path_factory) -> tuple[Path, Path]:
    """The compiled host program and the extracted FMI 2 TMPJumper."""
    import fmpy

    if shutil.which(os.environ.get("CC", "gcc")) is None:
        pytest.fail("the C host test needs gcc")
    work = tmp_path_factory.mktemp("c-host")
    program = work / "release_jump_host"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([os.environ.get("CC", "gcc"), "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror",
                    f"-I{headers}", "-o", str(program), str(HOST_SOURCE), "-ldl", "-lm"], check=True)
    unzipped = Path(extract(str(native_fmus["fmi2/TMPJumper"]), str(work / "fmu")))
    return program, unzipped


def parse(stdout: str) -> dict[str, float]:
    return {key: float(value) for key, value in (item.split("=") for item in stdout.split())}


@pytest.mark.parametrize("step", ["0.001", "0.05"])
def test_c_host_runs_the_release_jump(host, native_jump_references, step) -> None:
    program, unzipped = host
    result = subprocess.run([str(program), str(unzipped), step], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    values = parse(result.stdout)
    ref = native_jump_references["nonlinear"]
    assert values["jumps"] == 1
    assert values["airtime"] == pytest.approx(ref.airtime, rel=1e-6)
    assert values["clearance"] == pytest.approx(ref.clearance, rel=1e-6)
    assert values["t_liftoff"] == pytest.approx(ref.t_liftoff, rel=1e-6)
    # the two expected error paths were logged through the callback
    assert "illegal call sequence" in result.stderr and "F_ext = nan rejected" in result.stderr


def test_c_host_under_valgrind_has_no_errors_and_no_leaks(host) -> None:
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (.ci/run installs it: apt-get install valgrind)")
    program, unzipped = host
    result = subprocess.run([valgrind, "--tool=memcheck", "--leak-check=full", "--errors-for-leak-kinds=all",
                             "--show-leak-kinds=all", "--error-exitcode=99", str(program), str(unzipped), "0.01"],
                            capture_output=True, text=True, timeout=600)
    report = result.stderr
    assert result.returncode == 0, report
    assert "ERROR SUMMARY: 0 errors from 0 contexts" in report, report
    assert "All heap blocks were freed -- no leaks are possible" in report, report
    assert parse(result.stdout)["jumps"] == 1
