"""The documentation runs as written: the README's Python section block by block, the
``Examples`` of the public functions' docstrings as doctests, every shell example of the README
(its printed output to the digit), and the README's two commands are what CI runs (the first
installing what the second needs)."""

from __future__ import annotations

import doctest
import importlib
import re
import shlex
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


# -- every shell example ---------------------------------------------------------------------------
FAST_VARIANTS = {
    # the README's command -> the same command and flags, made short (the real one takes long)
    "tmpjump sweep --param alpha --values 30:70:5 --csv alpha.csv":
        "tmpjump sweep --param alpha --values 30:70:20 --csv alpha.csv --serial --no-progress",
    "tmpjump optimize jump --max-force-N 5 --max-folding-ratio 0.8":
        "tmpjump optimize jump --max-force-N 5 --max-folding-ratio 0.8 --popsize 2 --maxiter 2 --serial --no-progress",
}


def shell_examples() -> list[tuple[str, list[str] | None]]:
    """Every command of the README's ```console and ```bash blocks but the two commands (CI runs those):
    (command, the output lines the README shows, or None where it shows none)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    two = text.split("## Two commands", 1)[1]
    two_block = re.search(r"```bash\n.*?```", two, re.S)
    assert two_block
    text = text.replace(two_block.group(0), "")
    examples: list[tuple[str, list[str] | None]] = []
    for block in re.findall(r"```console\n(.*?)```", text, re.S):
        for chunk in re.split(r"^\$ ", block, flags=re.M)[1:]:
            command, *output = chunk.rstrip("\n").split("\n")
            examples.append((command.split("  #", 1)[0].strip(), output))
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.splitlines():
            command = line.split("#", 1)[0].strip()
            if command:
                examples.append((command, None))
    return examples


def test_the_readme_has_shell_examples_and_every_fast_variant_keeps_the_command_and_its_flags() -> None:
    commands = [c for c, _ in shell_examples()]
    assert len(commands) >= 8 and all(c.startswith("tmpjump ") for c in commands), commands
    for real, fast in FAST_VARIANTS.items():
        assert real in commands, f"{real!r} is no longer in the README: update FAST_VARIANTS"
        words, fast_words = shlex.split(real), shlex.split(fast)
        assert fast_words[:3] == words[:3]
        assert {w for w in words if w.startswith("--")} <= set(fast_words)


@pytest.mark.parametrize("command, output", shell_examples(), ids=[c for c, _ in shell_examples()])
def test_readme_shell_example(command: str, output: list[str] | None, tmp_path: Path,
                              monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """Each example runs in a scratch folder (the README's relative paths: ``examples/`` of the clone);
    an example that shows its output must print exactly that, to every digit."""
    from tmpjump.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    run = FAST_VARIANTS.get(command, command)
    status = main(shlex.split(run)[1:])
    out, err = capsys.readouterr()
    if output is not None and output and output[0].startswith("error:"):
        assert status == 2 and out == "" and err.splitlines() == output
        return
    assert status == 0, err
    if output is not None and run == command:
        assert out.splitlines() == output


def test_readme_fmu_example(native_fmus: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    """The fmpy example of "## The FMUs" prints what its comment says."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## The FMUs\n", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    expected = re.search(r"print\(.*\)\s+# (.*)$", block, flags=re.M)
    assert expected, "the example's print has no comment saying what it prints"
    fmu_dir = next(iter(native_fmus.values())).parent.parent
    exec(compile(block.replace("build/fmus/", f"{fmu_dir}/"), "README FMU example", "exec"), {})
    assert capsys.readouterr().out.strip() == expected.group(1).strip()
