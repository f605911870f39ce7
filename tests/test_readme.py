"""The documentation runs as written: the README's Python section block by block, and the
``Examples`` of the public functions' docstrings as doctests."""

from __future__ import annotations

import doctest
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

DOCTEST_MODULES = (
    "tmpjump.model.design", "tmpjump.model.jumper", "tmpjump.model.presets", "tmpjump.model.bellow_force",
    "tmpjump.simulation.solver", "tmpjump.simulation.batch",
)


def python_section_blocks() -> list[str]:
    """The ```python blocks of the README's "## Python" section, in order."""
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Python\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


@pytest.mark.parametrize("module", DOCTEST_MODULES)
def test_docstring_examples(module: str) -> None:
    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0, f"{module} has no Examples"
    assert result.failed == 0


def test_readme_python_section_has_its_blocks() -> None:
    assert len(python_section_blocks()) == 4


@pytest.mark.parametrize("index", [0, 1, 3])
def test_readme_python_block_runs(index: int, native_fmus: dict[str, Path], tmp_path: Path,
                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """Each block in a fresh namespace, in a scratch folder; ``build/fmus/`` is this session's build.

    Block 2 (the validation harness on one FMU) is the call of tests/test_harness_validate.py and is
    not repeated here: a quick validation of one FMU takes about a minute.
    """
    block = python_section_blocks()[index]
    fmu_dir = next(iter(native_fmus.values())).parent.parent
    monkeypatch.chdir(tmp_path)
    exec(compile(block.replace("build/fmus/", f"{fmu_dir}/"), f"README block {index}", "exec"), {})
    if index == 0:
        assert (tmp_path / "jump.png").stat().st_size > 0
