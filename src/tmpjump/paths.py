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
FMU_SOURCES_DIR = PACKAGE_DIR / "fmu_src"


def fmu_src_dir() -> Path:
    """The FMU sources shipped with the package: ``c/``, ``pythonfmu/`` and ``pythonfmu_export/``.

    They are package data (``src/tmpjump/fmu_src/``; a clone's top-level ``fmu_src`` links to
    them), so an installed wheel builds the FMUs as a clone does.

    Raises
    ------
    TMPJumpError
        If the installation lacks them (a broken or hand-copied install).
    """
    if not (FMU_SOURCES_DIR / "c").is_dir():
        raise TMPJumpError(f"the FMU sources are missing from this installation of tmpjump "
                           f"(expected {FMU_SOURCES_DIR / 'c'}); reinstall tmpjump")
    return FMU_SOURCES_DIR


def source_checkout() -> Path | None:
    """The clone this package runs from (``src/tmpjump`` two levels below it), or None if installed.

    Only the default output folders depend on it: a clone keeps its outputs in its own ``build/``.
    """
    root = PACKAGE_DIR.parent.parent
    if (root / "pyproject.toml").is_file() and (root / "src" / "tmpjump").is_dir():
        return root
    return None


def output_root() -> Path:
    """Where default outputs go: the clone's root when run from one, else the current folder."""
    root = source_checkout()
    return root if root is not None else Path.cwd()


def default_fmu_dir() -> Path:
    """``build/fmus/`` of :func:`output_root`: where ``tmpjump build`` writes the FMUs by default."""
    return output_root() / "build" / "fmus"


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
