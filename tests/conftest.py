"""Shared fixtures: the FMUs are built once per test session into a temporary directory.

The session also ends around a known pythonfmu bug (see tmpjump.process_exit): once a pythonfmu
FMU ran in this process, pytest exits with its own status right after it has reported, without
the exit handlers that can abort a finished process.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Iterator

import pytest

PREBUILT_FMUS_VARIABLE = "TMPJUMP_TEST_FMU_DIR"
"""A developer's shortcut: a folder of FMUs built by ``tmpjump build --out DIR`` from the same
sources, used instead of building them anew (CI never sets it; after a change to the C sources or
the code generation, unset it)."""


def _prebuilt(target: str) -> list[Path] | None:
    """The FMUs of ``target`` under $TMPJUMP_TEST_FMU_DIR, or None if it is unset."""
    root = os.environ.get(PREBUILT_FMUS_VARIABLE)
    if not root:
        return None
    folders = ("python",) if target == "python" else ("fmi2", "fmi3")
    found = sorted(p for f in folders for p in (Path(root) / f).glob("*.fmu"))
    if len(found) != 2 * len(folders):
        raise RuntimeError(f"{PREBUILT_FMUS_VARIABLE}={root} lacks the {target} FMUs")
    return found


TEMP_VARIABLES = ("TMPDIR", "TEMP", "TMP")
"""The variables through which :func:`tempfile.gettempdir` finds the system temp folder."""


@pytest.fixture(scope="session", autouse=True)
def session_temp_folder(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Every temporary file of the session lives under pytest's own temporary directory.

    The package makes scratch folders with :mod:`tempfile` (an FMU unzipped for the harness, a
    build's work folder, ...). Pointed here, in this process and in every process it starts
    (fmpy's, dask's workers, the CLI run as a subprocess), none of them is in the system temp
    folder, where another program may delete them mid-run.
    """
    folder = tmp_path_factory.mktemp("tempfile")
    saved = {name: os.environ.get(name) for name in TEMP_VARIABLES}
    saved_tempdir = tempfile.tempdir
    os.environ.update({name: str(folder) for name in TEMP_VARIABLES})
    tempfile.tempdir = str(folder)
    try:
        yield folder
    finally:
        tempfile.tempdir = saved_tempdir
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


@pytest.fixture(scope="session")
def python_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The pythonfmu FMUs, built by ``tmpjump build --target python``: name -> path."""
    from tmpjump.commands.build import build_fmus

    built = _prebuilt("python") or build_fmus("python", tmp_path_factory.mktemp("fmus"))
    return {p.stem: p for p in built}


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The native FMUs, built by ``tmpjump build --target native``: 'fmi2/TMPJumper' -> path, ..."""
    from tmpjump.commands.build import build_fmus

    built = _prebuilt("native") or build_fmus("native", tmp_path_factory.mktemp("fmus"))
    return {f"{p.parent.name}/{p.stem}": p for p in built}


@pytest.fixture(scope="session")
def native_physics_library(tmp_path_factory: pytest.TempPathFactory):
    """The C physics as a shared library (tmpjump.native.physics_library.build_physics_library), ctypes-bound."""
    from tmpjump.native.physics_library import build_physics_library, load_physics_library

    return load_physics_library(build_physics_library(tmp_path_factory.mktemp("native-lib")))


@pytest.fixture(scope="session")
def native_jump_references() -> dict:
    """The reference solver's release jump (tmpjump.simulation.solver.release_jump) of both prototypes, by preset."""
    from tmpjump.model.presets import preset_jumper
    from tmpjump.simulation.solver import release_jump

    return {name: release_jump(preset_jumper(name)) for name in ("nonlinear", "linear")}


_session_status: dict[str, int] = {}


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _session_status["value"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    from tmpjump.process_exit import exit_now, pythonfmu_was_loaded

    if pythonfmu_was_loaded() and "value" in _session_status:
        exit_now(_session_status["value"])
