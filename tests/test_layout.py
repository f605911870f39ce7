"""The layout of docs/ARCHITECTURE.md holds: imports run downward through the layers, the package has
no import cycles, and no file names a document that the repository does not carry."""

from __future__ import annotations

import ast
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "tmpjump"

# docs/ARCHITECTURE.md, "Layers": a module may import only from its own layer or below.
LAYERS: dict[str, int] = {
    "errors": 0, "units": 0, "paths": 0, "process_exit": 0, "file_io": 0, "input_files": 0,
    "model": 1, "native": 1,
    "fmi": 2, "paper": 2,
    "simulation": 3,
    "studies": 4, "measurements": 4,
    "report": 5,
    "harness": 6,
    "commands": 7, "cli": 7,
}


KNOWN_CYCLES: list[list[str]] = []


def module_files() -> dict[str, Path]:
    """Every module of the package, by dotted name (the FMU sources' scripts are package data, not modules)."""
    out = {}
    for base, prefix in ((PACKAGE, "tmpjump"),):
        for path in base.rglob("*.py"):
            if "fmu_src" in path.relative_to(base).parts:
                continue
            parts = path.relative_to(base).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join((prefix, *parts))] = path
    return out


def imported_modules(name: str, path: Path, known: set[str]) -> set[str]:
    """The package modules that ``path`` imports anywhere in its body (function-level imports too)."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def import_graph() -> dict[str, set[str]]:
    files = module_files()
    return {name: imported_modules(name, path, set(files)) for name, path in files.items()}


def layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_module_belongs_to_a_layer() -> None:
    unknown = sorted({layer(m) for m in module_files()} - set(LAYERS) - {"__init__"})
    assert not unknown, f"modules outside the layers of docs/ARCHITECTURE.md: {unknown}"


def test_imports_run_downward() -> None:
    upward = []
    for module, targets in import_graph().items():
        if layer(module) == "__init__":
            continue  # the package's public API re-exports from every layer
        for target in targets:
            if target == "tmpjump" or LAYERS[layer(target)] > LAYERS[layer(module)]:
                upward.append(f"{module} -> {target}")
    assert not upward, "imports that run upward through the layers:\n" + "\n".join(sorted(upward))


def cycles_of(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan's algorithm), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return cycles


def test_no_import_cycles() -> None:
    cycles = [c for c in cycles_of(import_graph()) if c not in KNOWN_CYCLES]
    assert not cycles, f"import cycles: {cycles}"


def subpackage_graph() -> dict[str, set[str]]:
    """Which layer entries (subpackages and top-level modules) import which others."""
    graph: dict[str, set[str]] = {name: set() for name in LAYERS}
    for module, targets in import_graph().items():
        if layer(module) == "__init__":
            continue  # the package's public API re-exports from every layer
        graph[layer(module)].update(layer(t) for t in targets if layer(t) not in ("__init__", layer(module)))
    return graph


def test_no_cycles_between_subpackages() -> None:
    # Modules of one layer may import each other, but two subpackages importing each other (even
    # through different modules, so the module graph has no cycle) are one component in two folders.
    cycles = cycles_of(subpackage_graph())
    assert not cycles, f"subpackages that import each other: {cycles}"


def test_cycle_check_finds_a_cycle_between_subpackages() -> None:
    graph = {"studies": {"measurements"}, "measurements": {"file_io", "studies"}, "file_io": set()}
    assert cycles_of(graph) == [["measurements", "studies"]]


def tracked_text_files() -> list[Path]:
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    files = [ROOT / line for line in listed.splitlines()]
    return [f for f in files if f.is_file() and f.suffix in {".py", ".md", ".c", ".h", ".toml", ".txt", ".cfg", ""}]


@pytest.mark.parametrize("check", ["documents", "outside paths"])
def test_no_file_names_what_the_repository_does_not_carry(check: str) -> None:
    documents = {p.name for p in ROOT.rglob("*.md") if ".git" not in p.parts}
    problems = []
    for path in tracked_text_files():
        if path == Path(__file__).resolve():
            continue  # this file spells the patterns it looks for
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        if check == "documents":
            # Documents are named in capitals (MODEL.md) or under docs/; lower-case *.md are outputs.
            names = re.findall(r"(?<![\w.])([A-Z][A-Z0-9_-]*\.md)\b", text)
            names += re.findall(r"docs/([\w-]+\.md)\b", text)
            for name in set(names):
                if name not in documents:
                    problems.append(f"{path.relative_to(ROOT)} names {name}")
        else:
            for hit in re.findall(r"(?:\.\./shared|/work/|/home/|/root/|/tmp/tmp\w+)[\w./-]*", text):
                problems.append(f"{path.relative_to(ROOT)} names {hit}")
    assert not problems, "\n".join(sorted(problems))


# -- docs/ARCHITECTURE.md against the code -----------------------------------------------------------
ARCHITECTURE = ROOT / "docs" / "ARCHITECTURE.md"


def documented_layers(text: str) -> list[tuple[int, list[str]]]:
    """The doc's layer block: (level, entries) per line, top to bottom (``model/`` -> ``model``)."""
    section = text.split("## Layers", 1)[1]
    block = section.split("```", 2)[1]
    rows = []
    for line in block.strip().splitlines():
        level, *words = line.split()
        entries = []
        for word in words:
            if not (word.endswith("/") or word.endswith(".py")):
                break  # the description starts
            entries.append(word.removesuffix("/").removesuffix(".py"))
        rows.append((int(level), entries))
    return rows


def test_the_documented_layers_are_the_tested_ones() -> None:
    rows = documented_layers(ARCHITECTURE.read_text())
    documented = {entry: level for level, entries in rows for entry in entries}
    expected_lines = "\n".join(f"{level}  " + " ".join(sorted(n for n, v in LAYERS.items() if v == level))
                               for level in sorted(set(LAYERS.values()), reverse=True))
    assert documented == LAYERS, f"docs/ARCHITECTURE.md's layer block should list, top to bottom:\n{expected_lines}"
    levels = [level for level, _ in rows]
    assert levels == sorted(set(levels), reverse=True), "one line per layer, the highest first"


def test_the_documented_layer_block_is_parsed_as_meant() -> None:
    text = "## Layers\n\n```\n2  fmi/ paper/  builders; the paper\n0  errors.py units.py  shared (no physics)\n```\n"
    assert documented_layers(text) == [(2, ["fmi", "paper"]), (0, ["errors", "units"])]


def documented_paths(text: str) -> set[str]:
    """Every path the doc names in backticks: a name with a ``/`` or a source/document suffix."""
    found = set()
    for span in re.findall(r"`([^`\s]+)`", text):
        span = span.rstrip(".,;:")
        if "/" in span or re.search(r"\.(py|md|c|h)$", span):
            found.add(span)
    # and in the diagrams (code blocks): source files named with their folder
    for block in text.split("```")[1::2]:
        found.update(re.findall(r"[\w*]+(?:/[\w*]+)*/[\w*]+\.(?:py|md|c|h)\b", block))
    return found


def path_exists(name: str) -> bool:
    """``name`` as the doc means it: from the repository root, the package, docs/ or the C sources
    (``*`` and ``{a,b}`` as in a shell; outputs under ``build/`` other than its README are not in git)."""
    if name.startswith("build/") and name != "build/README.md":
        return (ROOT / "build").is_dir()
    names = [name]
    braces = re.search(r"\{([^}]*)\}", name)
    if braces:
        names = [name[:braces.start()] + part + name[braces.end():] for part in braces.group(1).split(",")]
    bases = (ROOT, PACKAGE, ROOT / "docs", PACKAGE / "fmu_src" / "c")
    return all(any(list(base.glob(n.rstrip("/"))) for base in bases) for n in names)


def test_every_path_the_architecture_names_exists() -> None:
    missing = sorted(n for n in documented_paths(ARCHITECTURE.read_text()) if not path_exists(n))
    assert not missing, f"docs/ARCHITECTURE.md names paths that do not exist: {missing}"


def test_the_path_check_can_fail() -> None:
    assert documented_paths("see `report/paper.py`, `model/` and `x y`") == {"report/paper.py", "model/"}
    assert documented_paths("```\nmodel/ ──► model/dynamics.py (x)\n```") == {"model/dynamics.py"}
    assert not path_exists("report/paper.py") and path_exists("model/") and path_exists("fmu_src/c/*.c")
