"""The C physics, integrator and release jump (``fmu_src/c``) as a shared library for batch use.

The library's functions are declared in ``fmu_src/c/tmp_batch.h``; :func:`load_physics_library`
binds them with ctypes. :func:`find_physics_library` gives the library of this machine, from the
first of these that loads:

1. **prebuilt**: the copy the package ships (``native/lib/<platform>/``, written into a wheel by
   the build hook, ``setup.py``), compiled by :func:`build_prebuilt` with the zig cross compiler,
   the sources and the flags of the native FMUs' binaries (:mod:`tmpjump.native.platforms`), so
   the C engine computes what the FMUs compute, bit for bit. Nothing is compiled on the machine
   that loads it. A stamp next to it records a digest of the sources and flags it was built from;
   a copy whose stamp does not match the installed sources is never loaded (a clone whose C
   sources changed after a build);
2. **cache**: the same zig build of this machine's platform, made on first use in the user's
   cache (``$XDG_CACHE_HOME/tmpjump/physics/<digest>/<platform>/``): a clone without an install,
   or an installation whose prebuilt copy does not match its sources. Needs the ``ziglang``
   package (a dependency of tmpjump) or ``$ZIG``;
3. **from source**: ``$CC`` (gcc) for a machine none of the platforms fits (another architecture,
   a musl Linux), compiled into a temporary folder that is removed once the library is loaded.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from tmpjump.errors import TMPJumpError
from tmpjump.native import platforms as platforms_
from tmpjump.native.compile import c_source_dir, compile_shared
from tmpjump.native.platforms import C_FLAGS, LIBRARIES, Platform

PHYSICS_LIBRARY_SOURCES = ("tmp_physics.c", "tmp_ode.c", "tmp_simulate.c", "tmp_batch.c")
PHYSICS_LIBRARY_NAME = "libtmpphysics.so"
"""The file name of the library compiled from source (``$CC``, this machine)."""
PREBUILT_DIR = Path(__file__).resolve().parent / "lib"
"""Where the package keeps its prebuilt libraries: ``lib/<platform>/libtmpphysics<ext>``."""
STAMP_NAME = "libtmpphysics.json"
"""The stamp next to a zig-built library: the digest of what it was built from (:func:`source_digest`)."""


def library_file_name(target: Platform) -> str:
    """The file name of the zig-built library for ``target``: ``libtmpphysics.so``, ``.dll`` or ``.dylib``."""
    return "libtmpphysics" + target.extension


def source_digest(src: Path | None = None) -> str:
    """SHA-256 of what decides the library's bytes: its C sources, every header beside them, the flags.

    ``src`` is the C source folder (default :func:`tmpjump.native.compile.c_source_dir`).
    """
    src = c_source_dir() if src is None else Path(src)
    h = hashlib.sha256()
    for path in sorted([src / f for f in PHYSICS_LIBRARY_SOURCES] + list(src.glob("*.h"))):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    h.update(" ".join((*C_FLAGS, *LIBRARIES)).encode())
    return h.hexdigest()


def build_prebuilt(target: Platform, out_dir: Path, src: Path | None = None) -> Path:
    """Compile the library for ``target`` with zig cc, as the FMU binaries are; returns its path.

    Writes ``out_dir/<platform>/libtmpphysics<ext>`` and its stamp (:data:`STAMP_NAME`), and
    nothing else (the import library a Windows link writes beside the DLL is removed).

    Raises
    ------
    TMPJumpError
        If zig is missing or the compilation fails.
    """
    src = c_source_dir() if src is None else Path(src)
    folder = Path(out_dir) / target.name
    with tempfile.TemporaryDirectory(prefix="tmpjump-physics-") as work:
        built = platforms_.compile_shared_library(target, [src / f for f in PHYSICS_LIBRARY_SOURCES],
                                                  Path(work) / library_file_name(target), [src],
                                                  "the physics library")
        folder.mkdir(parents=True, exist_ok=True)
        out = folder / built.name
        shutil.copyfile(built, out)
    stamp = {"sources_sha256": source_digest(src), "zig_target": target.zig_target, "zig": zig_version()}
    (folder / STAMP_NAME).write_text(json.dumps(stamp, indent=1) + "\n")
    return out


def zig_version() -> str:
    """The version zig reports (``zig version``), recorded in each stamp."""
    result = subprocess.run([*platforms_.zig_command(), "version"], capture_output=True, text=True)
    return result.stdout.strip() or "unknown"


def build_all_prebuilt(out_dir: Path, src: Path | None = None,
                       targets: tuple[Platform, ...] = platforms_.PLATFORMS) -> list[Path]:
    """:func:`build_prebuilt` for every platform of the native FMUs (the wheel's build hook)."""
    return [build_prebuilt(t, out_dir, src) for t in targets]


def build_physics_library(out_dir: Path) -> Path:
    """Compile the library from source for this machine with ``$CC`` (gcc) into ``out_dir/lib/``.

    The last resort of :func:`find_physics_library`, where no zig build fits.
    """
    src = c_source_dir()
    out = Path(out_dir) / "lib" / PHYSICS_LIBRARY_NAME
    return compile_shared([src / f for f in PHYSICS_LIBRARY_SOURCES], out, [src], "the physics library")


def load_physics_library(path: Path) -> ctypes.CDLL:
    """Load the library at ``path`` with the argument and result types of tmp_batch.h set.

    The parameter vector's order is ``lib.tmp_param_names().decode().split(",")``, the result
    vector's ``lib.tmp_result_names()``. ctypes releases the GIL during each call, so threads
    run the library in parallel.
    """
    lib = ctypes.CDLL(str(path))
    dp = ctypes.POINTER(ctypes.c_double)
    ip = ctypes.POINTER(ctypes.c_int)
    for name in ("tmp_param_names", "tmp_result_names"):
        getattr(lib, name).restype = ctypes.c_char_p
        getattr(lib, name).argtypes = []
    lib.tmp_status_text.restype = ctypes.c_char_p
    lib.tmp_status_text.argtypes = [ctypes.c_int]
    lib.tmp_params_check.argtypes = [dp, ctypes.c_char_p, ctypes.c_size_t]
    lib.tmp_bellow_curve.argtypes = [dp, ctypes.c_size_t, dp, dp, dp, dp, dp, ip, ctypes.c_char_p, ctypes.c_size_t]
    lib.tmp_jumper_field.argtypes = [dp, ctypes.c_int, ctypes.c_double, dp, dp, dp, dp, dp, ctypes.c_char_p,
                                     ctypes.c_size_t]
    lib.tmp_release_jump.argtypes = [dp, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_double, dp,
                                     ctypes.c_char_p, ctypes.c_size_t]
    lib.tmp_release_jump_batch.argtypes = [ctypes.c_size_t, dp, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                                           ctypes.c_double, dp, ip]
    for name in ("tmp_params_check", "tmp_bellow_curve", "tmp_jumper_field", "tmp_release_jump",
                 "tmp_release_jump_batch"):
        getattr(lib, name).restype = ctypes.c_int
    return lib


@dataclass
class PhysicsLibrary:
    """A loaded physics library and where it came from.

    Attributes
    ----------
    lib : ctypes.CDLL
        The library, bound by :func:`load_physics_library`.
    origin : str
        ``"prebuilt"`` (shipped with the package), ``"cache"`` (zig build in the user's cache)
        or ``"source"`` (compiled here with ``$CC``).
    path : Path
        The file loaded (for ``"source"``, a temporary file already removed).
    platform : str
        The FMI 3 platform of a zig build (``x86_64-linux``), else ``"this machine"``.
    """

    lib: ctypes.CDLL
    origin: str
    path: Path
    platform: str

    def describe(self) -> str:
        """One line: which library, built how, from where."""
        if self.origin == "source":
            return "C physics library compiled from source with $CC (no zig build fits this machine)"
        how = "prebuilt, shipped with the package" if self.origin == "prebuilt" else "zig build in the user's cache"
        return f"C physics library for {self.platform} ({how}, the FMUs' compiler and flags): {self.path}"


def _stamp_matches(folder: Path, digest: str) -> bool:
    try:
        return json.loads((folder / STAMP_NAME).read_text()).get("sources_sha256") == digest
    except (OSError, ValueError, AttributeError):
        return False


def cache_dir() -> Path:
    """The user's cache of zig-built libraries: ``$XDG_CACHE_HOME/tmpjump/physics`` (``~/.cache/...``)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "tmpjump" / "physics"


def _cached_build(target: Platform, digest: str) -> Path:
    """The zig build of ``target`` in the cache, built there first if missing (atomically: a build
    folder renamed into place, so concurrent first uses never load a half-written file)."""
    final = cache_dir() / digest / target.name
    path = final / library_file_name(target)
    if path.is_file() and _stamp_matches(final, digest):
        return path
    final.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".build-", dir=final.parent))
    try:
        build_prebuilt(target, work)
        try:
            os.replace(work / target.name, final)
        except OSError:  # another process got there first: its build is the same bytes
            if not path.is_file():
                raise
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return path


def _from_source() -> PhysicsLibrary:
    with tempfile.TemporaryDirectory(prefix="tmpjump-lib-", ignore_cleanup_errors=True) as work:
        path = build_physics_library(Path(work))
        return PhysicsLibrary(load_physics_library(path), "source", path, "this machine")


def find_physics_library() -> PhysicsLibrary:
    """The physics library of this machine: prebuilt, else a zig build in the cache, else from source.

    Raises
    ------
    TMPJumpError
        If none of the three loads; the message names each one's reason.
    """
    reasons = []
    digest = source_digest()
    try:
        target: Platform | None = platforms_.host_platform()
    except TMPJumpError as exc:
        target = None
        reasons.append(str(exc))
    if target is not None:
        prebuilt = PREBUILT_DIR / target.name / library_file_name(target)
        if not prebuilt.is_file():
            reasons.append("no prebuilt library in this installation")
        elif not _stamp_matches(prebuilt.parent, digest):
            reasons.append(f"the prebuilt library {prebuilt} was built from other C sources than these")
        else:
            try:
                return PhysicsLibrary(load_physics_library(prebuilt), "prebuilt", prebuilt, target.name)
            except OSError as exc:
                reasons.append(f"the prebuilt library does not load here ({exc})")
        try:
            path = _cached_build(target, digest)
            return PhysicsLibrary(load_physics_library(path), "cache", path, target.name)
        except (TMPJumpError, OSError) as exc:
            reasons.append(f"no zig build for {target.name} ({' '.join(str(exc).split())[:300]})")
    try:
        return _from_source()
    except (TMPJumpError, OSError) as exc:
        reasons.append(f"no build from source ({' '.join(str(exc).split())[:300]})")
    raise TMPJumpError("the C physics library is not available: " + "; ".join(reasons))
