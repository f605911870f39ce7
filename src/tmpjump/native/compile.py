"""Compile the C sources (``fmu_src/c``) into shared libraries for this machine."""

from __future__ import annotations

from pathlib import Path

from tmpjump.native import platforms as platforms_
from tmpjump.native.platforms import C_FLAGS, LIBRARIES
from tmpjump.paths import compiler_on_path, fmu_src_dir


def c_source_dir() -> Path:
    """``fmu_src/c``: the C sources."""
    return fmu_src_dir() / "c"


def compiler() -> str:
    """The C compiler: ``$CC`` or gcc.

    Raises
    ------
    TMPJumpError
        If it cannot be found.
    """
    return compiler_on_path("CC", "gcc", "building the native FMUs needs a C compiler")


def compile_shared(sources: list[Path], output: Path, include_dirs: list[Path], what: str,
                   defines: tuple[str, ...] = ()) -> Path:
    """Compile C sources into a shared library for this machine with ``$CC`` (gcc); returns ``output``.

    ``defines`` are preprocessor definitions ``NAME=VALUE`` (passed as ``-DNAME=VALUE``). Used for
    host-only libraries (the physics library for batch use, the harness's test FMU); the FMU
    binaries are built by :func:`tmpjump.native.platforms.compile_shared_library` with the same
    :data:`C_FLAGS`.
    """
    command = [compiler(), *C_FLAGS, "-fPIC", "-shared", "-static-libgcc", "-Wl,-z,defs",
               *[f"-I{d}" for d in include_dirs], *[f"-D{d}" for d in defines], "-o", str(output),
               *[str(s) for s in sources], *LIBRARIES]
    output.parent.mkdir(parents=True, exist_ok=True)  # after compiler(): nothing written without one
    platforms_.run_compiler(command, what)
    return output
