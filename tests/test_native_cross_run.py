"""The Windows and ARM Linux binaries of the native FMUs, run: under wine and under qemu-user.

The C host programs of tests/c_host are cross-compiled with the same zig toolchain as the FMUs
(tmpjump.native.platforms) for x86_64 Linux, x86_64 Windows and aarch64 Linux. Each runs the
TMPJumper binary of its own platform from the extracted FMU: the release jump in Co-Simulation
and a short fixed-step Model Exchange run through lift-off (jump_interfaces_host.c, FMI 2 and FMI 3),
and, on Windows, the FMI 2 master with FMU state, reset and error paths (release_jump_host.c).
The results must equal those of the Linux binary on this machine to 1e-12 relative: the same C,
the same IEEE operations (no fused multiply-add), different C libraries (glibc, the Universal C
Runtime) that may differ in the last bit of a sine or a power. The Linux run itself is checked
against the reference solver, so that two equally wrong runs cannot pass. The same holds for a
Linux binary that gcc builds from the FMU's sources/ (the result does not depend on the compiler).

wine starts slowly (seconds): one throwaway prefix is booted once for this module. A missing wine
or qemu skips its tests with a one-line reason (.ci/run installs both).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
from fmpy import extract

from tmpjump.fmi.native_fmus import fmi_header_dir
from tmpjump.native.platforms import BY_NAME
from tmpjump.harness.foreign_platforms import Qemu, Wine, compile_host_program, qemu_missing, wine_missing

HOSTS = Path(__file__).parent / "c_host"
CS_STEP, ME_STEP, ME_STOP = "0.01", "1e-4", "0.1"  # lift-off at 0.0317 s: the ME run has its event
SAME = 1e-12  # relative: what the issue asks of binaries of one source for different platforms


def parse(stdout: str) -> dict[str, float]:
    return {key: float(value) for key, value in (item.split("=") for item in stdout.split())}


def assert_same(values: dict[str, float], native: dict[str, float]) -> None:
    assert values.keys() == native.keys()
    for key, expected in native.items():
        assert values[key] == pytest.approx(expected, rel=SAME, abs=0.0), key


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    """host(source, platform name): the host program compiled for that platform (once per module)."""
    programs: dict[tuple[str, str], Path] = {}
    out = tmp_path_factory.mktemp("hosts")

    def get(source: str, platform: str) -> Path:
        if (source, platform) not in programs:
            programs[(source, platform)] = compile_host_program(HOSTS / source, BY_NAME[platform], out / platform,
                                                                [HOSTS, fmi_header_dir()])
        return programs[(source, platform)]

    return get


@pytest.fixture(scope="module")
def fmu_dirs(native_fmus, tmp_path_factory) -> Path:
    """The extracted jumper FMUs ``fmi2/`` and ``fmi3/`` under one directory (the hosts' working
    directory: relative paths mean the same under wine)."""
    root = tmp_path_factory.mktemp("cross-run")
    for fmi in ("fmi2", "fmi3"):
        extract(str(native_fmus[f"{fmi}/TMPJumper"]), str(root / fmi))
    return root


@pytest.fixture(scope="module")
def native_runs(host, fmu_dirs, native_jump_references) -> dict[str, dict[str, float]]:
    """The hosts on this machine (x86_64 Linux binaries), checked against the reference solver."""
    program = host("jump_interfaces_host.c", "x86_64-linux")
    ref = native_jump_references["nonlinear"]
    runs = {}
    for fmi in ("2", "3"):
        result = subprocess.run([str(program), fmi, f"fmi{fmi}", CS_STEP, ME_STEP, ME_STOP], cwd=fmu_dirs,
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, result.stderr
        runs[fmi] = values = parse(result.stdout)
        assert values["cs_airtime"] == pytest.approx(ref.airtime, rel=1e-6)
        assert values["cs_clearance"] == pytest.approx(ref.clearance, rel=1e-6)
        # the fixed-step ME run finds lift-off within its step (1e-4 s) and is in flight at the end
        assert ref.t_liftoff <= values["me_t_liftoff"] <= ref.t_liftoff + float(ME_STEP) + 1e-12
        assert values["me_jumps"] == 1 and values["me_airborne"] == 1 and values["me_y1"] > 0.1
    return runs


@pytest.fixture(scope="module")
def wine(tmp_path_factory):
    """A throwaway wine prefix, booted once for this module; yields run(args, cwd)."""
    if wine_missing():
        pytest.skip(wine_missing())
    prefix = Wine(tmp_path_factory.mktemp("wineprefix"))
    yield prefix.run
    prefix.close()  # no wineserver left behind


@pytest.fixture(scope="module")
def qemu():
    """Runs an aarch64 Linux program under qemu-user: run(args, cwd)."""
    if qemu_missing():
        pytest.skip(qemu_missing())
    return Qemu().run


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_windows_binary_under_wine_equals_the_linux_binary(wine, host, fmu_dirs, native_runs, fmi) -> None:
    program = host("jump_interfaces_host.c", "x86_64-windows")
    result = wine([str(program), fmi, f"fmi{fmi}", CS_STEP, ME_STEP, ME_STOP], fmu_dirs)
    assert result.returncode == 0, result.stderr
    assert_same(parse(result.stdout), native_runs[fmi])


def test_windows_fmi2_master_paths_under_wine_equal_the_linux_run(wine, host, fmu_dirs) -> None:
    """release_jump_host.c (FMU state, serialization, reset, second instance, illegal call, NaN input)."""
    outputs = {}
    for name in ("x86_64-linux", "x86_64-windows"):
        program = host("release_jump_host.c", name)
        args = [str(program), "fmi2", CS_STEP]
        result = wine(args, fmu_dirs) if name.endswith("windows") else subprocess.run(
            args, cwd=fmu_dirs, capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, result.stderr
        assert "illegal call sequence" in result.stderr and "F_ext = nan rejected" in result.stderr
        outputs[name] = parse(result.stdout)
    assert outputs["x86_64-windows"]["jumps"] == 1
    assert_same(outputs["x86_64-windows"], outputs["x86_64-linux"])


def test_aarch64_linux_binary_under_qemu_equals_the_x86_64_binary(qemu, host, fmu_dirs, native_runs) -> None:
    program = host("jump_interfaces_host.c", "aarch64-linux")
    result = qemu([str(program), "3", "fmi3", CS_STEP, ME_STEP, ME_STOP], fmu_dirs)  # FMI 2 names no ARM Linux
    assert result.returncode == 0, result.stderr
    assert_same(parse(result.stdout), native_runs["3"])


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_a_gcc_build_of_the_shipped_sources_equals_the_zig_build(host, fmu_dirs, native_runs, tmp_path, fmi) -> None:
    """The result must not depend on the compiler beyond last-bit rounding: gcc (the host's compiler)
    builds the FMU's own sources/ into its Linux binary, and the host program's results are the same."""
    from tmpjump.native.compile import compile_shared

    unzipped = tmp_path / f"fmi{fmi}"
    shutil.copytree(fmu_dirs / f"fmi{fmi}", unzipped)
    binary = unzipped / "binaries" / ("linux64" if fmi == "2" else "x86_64-linux") / "TMPJumper.so"
    sources = sorted((unzipped / "sources").glob("*.c"))
    compile_shared(sources, binary, [unzipped / "sources"], f"TMPJumper (FMI {fmi}) with gcc")
    result = subprocess.run([str(host("jump_interfaces_host.c", "x86_64-linux")), fmi, f"fmi{fmi}", CS_STEP, ME_STEP,
                             ME_STOP], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert_same(parse(result.stdout), native_runs[fmi])
