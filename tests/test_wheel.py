"""The wheel is a real package: it carries the FMU sources and works away from the clone.

The wheel is built from a copy of the repository's tracked files (``pip wheel``, with build
isolation as a user's ``pip install .`` has) and installed with ``pip install --target`` into a
folder of its own; from an empty folder, with only that folder on ``PYTHONPATH`` (the clone's
``src`` and any editable install shadowed), it builds native FMUs (``tmpjump build --out DIR``),
validates one (``validate --fmu``), runs ``sweep --engine c`` and writes an SSP archive
(``ssp``). ``twine check`` passes on the wheel.

This is the reduced check: the dependencies come from the running environment, and it builds the
host platform's native FMUs only. ``tools/check_wheel.py`` does the whole run: sdist and wheel
with ``python -m build``, a fresh virtual environment that installs the wheel and its
dependencies, ``tmpjump build --out DIR`` of all six FMUs, ``crosscheck export`` and the
install sizes with and without the ``[build]`` extra (minutes; not part of the suite).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tmpjump.cli import main

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 600


def tracked_copy(destination: Path) -> Path:
    """The repository's tracked files (as a fresh clone has them) copied to ``destination``."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    destination.mkdir(parents=True)
    for name in filter(None, listed.decode().split("\0")):
        source = ROOT / name
        target = destination / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if source.is_symlink():
            target.symlink_to(os.readlink(source))
        elif source.is_file():
            target.write_bytes(source.read_bytes())
    return destination


@pytest.fixture(scope="module")
def wheel_build(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(the built wheel, the copy of the repository it was built in)."""
    base = tmp_path_factory.mktemp("wheel")
    source = tracked_copy(base / "repo")
    dist = base / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(source)],
                   check=True, capture_output=True, timeout=TIMEOUT_S)
    wheels = sorted(dist.glob("tmpjump-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0], source


@pytest.fixture(scope="module")
def installed(wheel_build: tuple[Path, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel installed (without its dependencies) into a folder of its own."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target),
                    str(wheel_build[0])], check=True, capture_output=True, timeout=TIMEOUT_S)
    return target


def tmpjump(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``tmpjump ARGS`` of the installed wheel, run in ``cwd``."""
    env = dict(os.environ, PYTHONPATH=str(site))
    env.pop("TMPJUMP_TEST_FMU_DIR", None)
    return subprocess.run([sys.executable, "-m", "tmpjump.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=TIMEOUT_S)


def test_the_wheel_carries_the_fmu_sources_and_the_harness(wheel_build: tuple[Path, Path]) -> None:
    wheel, source = wheel_build
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
    package_data = {str(p.relative_to(source / "src")) for folder in ("fmu_src", "harness/mass_fmu")
                    for p in (source / "src" / "tmpjump" / folder).rglob("*") if p.is_file()}
    assert package_data and package_data <= names, sorted(package_data - names)
    modules = {str(p.relative_to(source / "src")) for p in (source / "src" / "tmpjump").rglob("*.py")}
    assert modules <= names, sorted(modules - names)
    assert "tmpjump/harness/__init__.py" in names and "tmpjump/fmu_src/c/tmp_physics.c" in names
    # setuptools' intermediate files stay in one folder of build/, not beside build/fmus
    assert sorted(p.name for p in (source / "build").iterdir()) == ["README.md", "setuptools"]


def test_the_installed_wheel_is_not_the_clone(installed: Path, tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(installed))
    where = subprocess.run([sys.executable, "-c", "import tmpjump, tmpjump.paths as p; "
                            "print(tmpjump.__file__); print(p.source_checkout())"],
                           cwd=tmp_path, env=env, capture_output=True, text=True, check=True).stdout.split("\n")
    assert Path(where[0]).is_relative_to(installed) and where[1] == "None"


def test_from_an_empty_folder_it_builds_validates_sweeps_and_writes_ssp(installed: Path, tmp_path: Path) -> None:
    work = tmp_path / "empty"
    work.mkdir()
    done = tmpjump(installed, work, "build", "--out", "out", "--target", "native", "--platforms", "host")
    assert done.returncode == 0, done.stderr
    assert sorted(p.relative_to(work).as_posix() for p in (work / "out").rglob("*.fmu")) == [
        "out/fmi2/TMPJumper.fmu", "out/fmi2/TMPSpringDamper.fmu", "out/fmi3/TMPJumper.fmu", "out/fmi3/TMPSpringDamper.fmu"]
    done = tmpjump(installed, work, "validate", "--fmu", "out/fmi2/TMPSpringDamper.fmu", "--no-cosim", "--quick",
                   "--out", "validation")
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr
    assert (work / "validation" / "report.md").is_file()
    sweep = ["sweep", "--param", "alpha", "--values", "40,50", "--serial", "--no-progress", "--json"]
    done = tmpjump(installed, work, *sweep, "--engine", "c")
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)["rows"]
    # the C engine of the installed copy against the NumPy engine of this process (a second implementation)
    with contextlib.redirect_stdout(io.StringIO()) as numpy_out:
        assert main([*sweep, "--engine", "numpy"]) == 0
    expected = json.loads(numpy_out.getvalue())["rows"]
    assert len(rows) == len(expected) == 2
    for row, reference in zip(rows, expected):
        assert row["error"] is None
        for key in ("airtime_s", "clearance_m"):
            # each engine is within 3e-8 of the reference solver (tests/test_batch_accuracy.py), so within 6e-8 of each other
            assert row["metrics"][key] == pytest.approx(reference["metrics"][key], rel=6e-8)
    done = tmpjump(installed, work, "ssp", "--out", "system.ssp")
    assert done.returncode == 0, done.stderr
    with zipfile.ZipFile(work / "system.ssp") as archive:
        assert "SystemStructure.ssd" in archive.namelist()
    # the default output folder of an installed copy is the current folder's build/
    assert not (installed / "build").exists()


def test_twine_check_passes(wheel_build: tuple[Path, Path]) -> None:
    pytest.importorskip("twine", reason="twine is part of the test extra: pip install -e '.[test]'")
    done = subprocess.run([sys.executable, "-m", "twine", "check", "--strict", str(wheel_build[0])],
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0 and "PASSED" in done.stdout, done.stdout + done.stderr
