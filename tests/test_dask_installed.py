"""dask workers without a compiler run the C engine from their installed package.

The installation is what the wheel carries: setup.py's ``build_py`` (the wheel's build hook: the
package files plus the physics library prebuilt by zig for every platform of the native FMUs) into
a folder of this test. A real scheduler (``dask scheduler``) gets workers (``dask worker``) started
from a clean environment: that folder as their only tmpjump, a ``PATH`` holding nothing but a
``python``, no ``CC`` or ``ZIG``, an empty home and cache. They must load the prebuilt library (no
compilation) and compute a sweep with the default engine bit for bit as this process's C engine
does (the same zig build of the same sources and flags).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tmpjump.model.presets import preset_jumper
from tmpjump.native import physics_library as physics
from tmpjump.native import platforms
from tmpjump.simulation.batch import BatchOptions, engine_report
from tmpjump.studies.distributed import evaluate
from tmpjump.studies.loopback_cluster import LoopbackCluster
from tmpjump.studies.sweep import StudyBase, random_points, study_bounds

distributed = pytest.importorskip("distributed")
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The package as its wheel holds it (setup.py build_py), in a folder of its own."""
    try:
        platforms.host_platform()
    except Exception as exc:  # the prebuilt libraries exist for the FMUs' platforms only
        pytest.skip(str(exc))
    out = tmp_path_factory.mktemp("installed")
    metadata = tmp_path_factory.mktemp("egg-info")  # not into the source tree
    result = subprocess.run([sys.executable, "setup.py", "-q", "egg_info", "--egg-base", str(metadata),
                             "build_py", "--build-lib", str(out)], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    return out


@pytest.fixture(scope="module")
def clean_env(tmp_path_factory) -> dict[str, str]:
    """A worker's environment without compilers: PATH is one folder holding only python."""
    root = tmp_path_factory.mktemp("clean")
    (root / "bin").mkdir()
    os.symlink(sys.executable, root / "bin" / "python3")
    (root / "home").mkdir()
    return {"PATH": str(root / "bin"), "HOME": str(root / "home"), "XDG_CACHE_HOME": str(root / "home" / "cache"),
            "LANG": "C.UTF-8"}


def test_the_installation_carries_the_library_of_every_fmu_platform(installed) -> None:
    lib = installed / "tmpjump" / "native" / "lib"
    assert sorted(p.name for p in lib.iterdir()) == sorted(p.name for p in platforms.PLATFORMS)
    digest = physics.source_digest()
    for target in platforms.PLATFORMS:
        assert (lib / target.name / physics.library_file_name(target)).stat().st_size > 10_000
        assert digest in (lib / target.name / physics.STAMP_NAME).read_text()


def test_compilerless_workers_run_the_c_engine_from_the_installed_package(installed, clean_env, tmp_path) -> None:
    env = {**clean_env, "PYTHONPATH": str(installed)}
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    jumpers = [base.jumper(p) for p in random_points(study_bounds(), 60, seed=29)]
    here = evaluate(jumpers, BatchOptions(engine="c"), chunk_size=15, serial=True)
    with LoopbackCluster(tmp_path / "dask", workers=2, worker_env=env) as cluster, cluster.client() as client:
        assert set(client.run(shutil.which, "gcc").values()) == {None}
        assert set(client.run(shutil.which, "cc").values()) == {None}
        assert set(client.run(os.getenv, "PATH").values()) == {clean_env["PATH"]}
        reports = client.run(engine_report)
        where = str(installed / "tmpjump" / "native" / "lib" / platforms.host_platform().name)
        for report in reports.values():
            assert report.startswith("batch engine (auto): c;") and "prebuilt, shipped with the package" in report
            assert where in report, report
        assert not (Path(clean_env["XDG_CACHE_HOME"]) / "tmpjump").exists()  # nothing was compiled
        remote = evaluate(jumpers, BatchOptions(), chunk_size=15, scheduler=cluster.address)
    for which in ("tmp", "linear"):
        for name in ("airtime", "clearance", "t_liftoff", "t_landing", "steps"):
            np.testing.assert_array_equal(getattr(getattr(remote, which), name), getattr(getattr(here, which), name))
    assert remote.error == here.error
