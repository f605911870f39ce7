"""Shared fixtures: the FMUs are built once per test session into a temporary directory."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def python_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The pythonfmu FMUs, built by ``tmpjump build --target python``: name -> path."""
    from tmpjump.commands.build import build_fmus

    out = tmp_path_factory.mktemp("fmus")
    return {p.stem: p for p in build_fmus("python", out)}


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The native FMUs, built by ``tmpjump build --target native``: 'fmi2/TMPJumper' -> path, ..."""
    from tmpjump.commands.build import build_fmus

    out = tmp_path_factory.mktemp("fmus")
    return {f"{p.parent.name}/{p.stem}": p for p in build_fmus("native", out)}
