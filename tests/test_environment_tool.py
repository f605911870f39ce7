"""Tools of the running interpreter's environment are found without PATH (an environment used
without activating it, ``venv/bin/tmpjump validate``)."""

from __future__ import annotations

import subprocess

import pytest

from tmpjump.paths import environment_tool


def test_fmutool_is_found_and_runs_without_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PATH", "/nonexistent")
    command = environment_tool("fmutool")
    assert command is not None
    done = subprocess.run([*command, "-h"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "usage: fmutool" in done.stdout, done.stderr


def test_an_unknown_tool_is_none(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PATH", "/nonexistent")
    assert environment_tool("tmpjump-no-such-tool") is None
