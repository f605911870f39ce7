"""The build hook of the package: the C physics library prebuilt for every platform of the native FMUs.

Everything else about the package is in pyproject.toml. ``build_py`` also compiles the library of
the C batch engine with zig (``tmpjump.native.physics_library.build_all_prebuilt``: the FMUs'
compiler, sources and flags) into ``tmpjump/native/lib/<platform>/``, so an installed tmpjump runs
the C engine without a compiler: into the wheel, for every platform (a failure fails the build: a
wheel without them would fall back to NumPy on every machine), or for an editable install into the
source tree, for this machine's platform only (an editable install runs nowhere else; a failure is
a warning: the package then builds its platform's library on first use).
"""

from __future__ import annotations

import importlib
import sys
import types
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SRC = Path(__file__).resolve().parent / "src"


def _physics_library_module() -> types.ModuleType:
    """``tmpjump.native.physics_library`` from this source tree, without ``tmpjump/__init__.py``
    (which imports numpy and scipy, not needed to build: only the toolchain modules are run)."""
    if "tmpjump" not in sys.modules:
        package = types.ModuleType("tmpjump")
        package.__path__ = [str(SRC / "tmpjump")]
        sys.modules["tmpjump"] = package
    return importlib.import_module("tmpjump.native.physics_library")


class BuildPyWithPhysicsLibrary(build_py):
    """``build_py`` plus the prebuilt physics libraries."""

    def run(self) -> None:
        super().run()
        editable = bool(getattr(self, "editable_mode", False))
        base = SRC if editable else Path(self.build_lib)
        physics = _physics_library_module()
        try:
            targets = (physics.platforms_.host_platform(),) if editable else physics.platforms_.PLATFORMS
            built = physics.build_all_prebuilt(base / "tmpjump" / "native" / "lib", SRC / "tmpjump" / "fmu_src" / "c",
                                               targets)
        except Exception as exc:  # noqa: BLE001 (a TMPJumpError of the source tree's own class)
            if not editable:
                raise
            self.warn(f"the prebuilt C physics library was not built ({exc}); it is built on first use")
            return
        for path in built:
            self.announce(f"built {path}", level=2)


setup(cmdclass={"build_py": BuildPyWithPhysicsLibrary})
