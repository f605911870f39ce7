"""Builders of the FMUs, one module per kind; ``tmpjump build`` runs them.

Each module in :data:`TARGETS` provides ``build(out_dir: pathlib.Path) -> list[pathlib.Path]``,
which writes its FMUs under ``out_dir`` (``build/fmus/`` by default) and returns their paths,
and raises :class:`~tmpjump.errors.TMPJumpError` with a clear message if a tool is missing.
"""

TARGETS: dict[str, str] = {
    "python": "tmpjump.fmi.python_fmus",
    "native": "tmpjump.fmi.native_fmus",
}
