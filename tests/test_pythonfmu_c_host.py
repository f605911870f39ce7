"""The pythonfmu FMUs in a C host (tests/c_host/pythonfmu_host.c), as fmusim or OMSimulator run them.

A C program dlopens the FMU's binary with libpython preloaded (as the README tells users of C
hosts), runs a Co-Simulation, frees the instance and returns from main. pythonfmu 0.7.0's own
binary segfaulted at that exit in 12 of 20 runs (Py_Finalize from a static destructor); the
binary we compile from its sources (fmu_src/pythonfmu_export) must exit cleanly every time, give
the reference solver's jump, and refuse a wrong resource location, GUID or fmuType with NULL
and a message.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

HOST_SOURCE = Path(__file__).parent / "c_host" / "pythonfmu_host.c"
RUNS = 20
TIMEOUT_S = 120


def libpython() -> Path:
    """The running interpreter's shared libpython (what a C host preloads)."""
    library = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not library.is_file():
        pytest.skip(f"this Python has no shared libpython ({library}); a C host cannot load a pythonfmu FMU")
    return library


@pytest.fixture(scope="module")
def host(python_fmus, tmp_path_factory) -> dict:
    """The compiled host, the extracted FMUs and what the host needs to run them."""
    import fmpy

    if shutil.which(os.environ.get("CC", "gcc")) is None:
        pytest.fail("the C host test needs gcc")
    work = tmp_path_factory.mktemp("pythonfmu-c-host")
    program = work / "pythonfmu_host"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([os.environ.get("CC", "gcc"), "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror",
                    f"-I{headers}", "-o", str(program), str(HOST_SOURCE), "-ldl"], check=True)
    fmus = {}
    for name in ("TMPJumper", "TMPSpringDamper"):
        unzipped = Path(extract(str(python_fmus[name]), str(work / name)))
        description = read_model_description(str(unzipped))
        vrs = {v.name: v.valueReference for v in description.modelVariables}
        fmus[name] = (unzipped, description.guid, vrs)
    env = dict(os.environ, LD_PRELOAD=str(libpython()))
    return {"program": program, "fmus": fmus, "env": env}


def run_host(host: dict, model: str, mode: str, t_end: float, step: float, outputs=()) -> subprocess.CompletedProcess:
    unzipped, guid, vrs = host["fmus"][model]
    command = [str(host["program"]), str(unzipped), model, guid, mode, repr(t_end), repr(step),
               *[str(vrs[name]) for name in outputs]]
    return subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S, env=host["env"])


def test_c_host_release_jump_matches_the_reference(host, native_jump_references) -> None:
    # 0.63 s: after the landing at 0.608 s, before the small second lift-off
    done = run_host(host, "TMPJumper", "run", 0.63, 0.01, ("airtime", "t_liftoff"))
    assert done.returncode == 0, done.stderr[-2000:]
    _, _, vrs = host["fmus"]["TMPJumper"]
    values = {int(k): float(v) for k, v in (line.split("=") for line in done.stdout.split())}
    ref = native_jump_references["nonlinear"]
    # the pythonfmu FMUs' promised tolerance (README: 1e-5 relative)
    assert values[vrs["airtime"]] == pytest.approx(ref.airtime, rel=1e-5)
    assert values[vrs["t_liftoff"]] == pytest.approx(ref.t_liftoff, rel=1e-5)


def test_c_host_exits_cleanly_every_time(host) -> None:
    """20 runs (both FMUs), each ending through exit(): no segfault, no abort."""
    models = ["TMPJumper", "TMPSpringDamper"] * (RUNS // 2)
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda m: run_host(host, m, "run", 0.03, 0.01), models))
    failed = [(m, r.returncode, r.stderr[-500:]) for m, r in zip(models, results) if r.returncode != 0]
    assert failed == [], f"{len(failed)} of {RUNS} runs failed: {failed[:3]}"


@pytest.mark.parametrize("mode, message", [
    ("bad-resource", "is not the resources folder of this FMU"),
    ("bad-guid", "GUID {00000000-1111-2222-3333-444444444444} is not this FMU's GUID"),
    ("bad-type", "this FMU implements Co-Simulation only"),
])
def test_c_host_bad_instantiate_gets_null_and_a_message(host, mode, message) -> None:
    done = run_host(host, "TMPJumper", mode, 0.01, 0.01)
    assert done.returncode == 0, done.stderr  # 0: fmi2Instantiate returned NULL, no crash
    assert done.stdout.strip() == "refused"
    assert message in done.stderr
    assert "(status 3)" in done.stderr  # fmi2Error, logged although the host set loggingOn = false
