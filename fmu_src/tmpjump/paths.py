"""Where things live in a source checkout (FMU sources, build outputs)."""

from __future__ import annotations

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
