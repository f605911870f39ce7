"""The documentation runs as written: the README's Python section block by block, the
``Examples`` of the public functions' docstrings as doctests, and the README's two commands are
what CI runs (the first installing what the second needs)."""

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


# -- the two commands ----------------------------------------------------------------------------
def readme_commands() -> list[str]:
    """The command lines of the README's "Two commands" block, without their comments."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Two commands", 1)[1]
    block = re.search(r"```bash\n(.*?)```", section, re.S)
    assert block, "the README's 'Two commands' section has no bash block"
    return [line.split("#", 1)[0].strip() for line in block.group(1).splitlines() if line.strip()]


def test_ci_runs_the_readme_commands_as_written() -> None:
    commands = readme_commands()
    assert len(commands) == 2
    ci_lines = [line.strip() for line in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()]
    for command in commands:
        assert command in ci_lines, f"{command!r} is not a line of .ci/run"
    assert not any("pip install" in line for line in ci_lines if line not in commands), \
        ".ci/run installs Python packages the README's commands do not"


def test_the_install_command_brings_the_test_runner() -> None:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    install, test = readme_commands()
    assert test.startswith("python3 -m pytest")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras = re.search(r"-e\s+\"?\.(?:\[([\w,]+)\])?\"?", install)
    assert extras, install
    wanted = project["dependencies"] + [d for e in (extras.group(1) or "").split(",") if e
                                        for d in project["optional-dependencies"][e]]
    assert any(re.match(r"pytest\b", d) for d in wanted), f"{install!r} does not install pytest"
