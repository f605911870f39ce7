"""Where things live in a source checkout (FMU sources, build outputs)."""

from __future__ import annotations

import os
import shutil
import sys
import sysconfig
from importlib import metadata
from pathlib import Path

from tmpjump.errors import TMPJumpError

PACKAGE_DIR = Path(__file__).resolve().parent


def repo_root() -> Path:
    """The source checkout holding this package (``fmu_src/tmpjump`` two levels below it).

    Raises
    ------
    TMPJumpError
        If tmpjump was installed without its source tree (building FMUs needs ``fmu_src/``).
    """
    root = PACKAGE_DIR.parent.parent
    if not (root / "fmu_src").is_dir() or not (root / "pyproject.toml").is_file():
        raise TMPJumpError(
            f"no source checkout found above {PACKAGE_DIR}: building FMUs needs the repository's "
            "fmu_src/ tree; install with 'pip install -e .' from a clone")
    return root


def fmu_src_dir() -> Path:
    """``fmu_src/``: the Python package, the pythonfmu slaves and the C sources."""
    return repo_root() / "fmu_src"


def default_fmu_dir() -> Path:
    """``build/fmus/``: where ``tmpjump build`` writes the FMUs."""
    return repo_root() / "build" / "fmus"


def environment_tool(name: str) -> list[str] | None:
    """The command line that runs console script ``name`` of the running interpreter's environment.

    A tool installed with tmpjump (``fmutool`` of fmu-manipulation-toolbox) lives next to the
    interpreter, which is not on PATH when the environment is not activated
    (``venv/bin/tmpjump validate``). In order: the script next to ``sys.executable`` (not
    resolved: a virtual environment's ``python`` is a link to the base interpreter), the
    environment's scripts folder, the package's console-script entry point run by this
    interpreter (a tool of a base environment that a ``--system-site-packages`` environment sees),
    and last PATH. None if there is no such tool.
    """
    for folder in (Path(sys.executable).parent, Path(sysconfig.get_path("scripts"))):
        for candidate in (folder / name, folder / f"{name}.exe"):
            if candidate.is_file():
                return [str(candidate)]
    for entry in metadata.entry_points(group="console_scripts"):
        if entry.name == name:
            module, _, attr = entry.value.partition(":")
            call = attr.strip() or "main"
            return [sys.executable, "-c", f"import sys; sys.argv[0] = {name!r}; "
                                          f"from {module.strip()} import {call.split('.')[0]}; sys.exit({call}())"]
    found = shutil.which(name)
    return [found] if found else None


def compiler_on_path(variable: str, default: str, needed_for: str) -> str:
    """The compiler named by environment variable ``variable`` (else ``default``), found on PATH.

    Raises
    ------
    TMPJumpError
        If it cannot be found; the message says what ``needed_for`` it and how to get it.
    """
    name = os.environ.get(variable, default)
    path = shutil.which(name)
    if path is None:
        raise TMPJumpError(f"{needed_for}: '{name}' was not found on PATH "
                           f"(install {default}, e.g. 'apt-get install {default}', or set {variable})")
    return path
