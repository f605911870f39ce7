"""A previous revision's C physics library, to time side by side with this checkout's (the baseline).

``--baseline REV`` of bench_batch.py and bench_native_fmu.py: the C sources and the build code of
revision ``REV`` (any git revision of this repository, e.g. ``main`` or a commit) are taken with
``git archive`` into a temporary folder and built there by that revision's own
``build_physics_library`` (so with its own compiler flags), in a subprocess whose ``tmpjump`` is
that revision's. The library is then loaded into this process with ctypes, so both libraries run
in the same process on the same parameter vectors, one after the other: their ratio holds even
on a loaded machine.
"""

from __future__ import annotations

import ctypes
import io
import os
import subprocess
import sys
import tarfile
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]


def checkout(revision: str, into: Path) -> Path:
    """The files of ``revision`` (its package tree and pyproject.toml: a source checkout to tmpjump) unpacked below ``into``; returns their root."""
    try:
        # before the src layout the package lived in fmu_src/tmpjump; from it on in src/tmpjump
        trees = subprocess.run(["git", "-C", str(REPOSITORY), "ls-tree", "--name-only", revision],
                               capture_output=True, check=True, text=True).stdout.split()
        tree = "src" if "src" in trees else "fmu_src"
        archive = subprocess.run(["git", "-C", str(REPOSITORY), "archive", revision, tree, "pyproject.toml"],
                                 capture_output=True, check=True).stdout
    except subprocess.CalledProcessError as exc:
        raise SystemExit(f"baseline: git archive {revision!r} failed: {exc.stderr.decode().strip()}") from None
    root = into / f"baseline-{revision.replace('/', '_')}"
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(root, filter="data")
    return root


def baseline_library(revision: str, work: Path) -> ctypes.CDLL:
    """The physics library of ``revision``, built by that revision's code, loaded here."""
    from tmpjump.native.physics_library import load_physics_library

    root = checkout(revision, work)
    env = dict(os.environ, PYTHONPATH=str(root / "src" if (root / "src").is_dir() else root / "fmu_src"))
    code = ("import sys; from pathlib import Path; from tmpjump.native.physics_library import build_physics_library; "
            "print(build_physics_library(Path(sys.argv[1])))")
    out = subprocess.run([sys.executable, "-c", code, str(work / "baseline-build")], env=env, cwd=str(root),
                         capture_output=True, text=True, check=True).stdout
    return load_physics_library(Path(out.strip().splitlines()[-1]))
