"""Compile the FMI 2 binary of the pythonfmu FMUs from pythonfmu's own sources, with our fixes.

Every pythonfmu FMU carries pythonfmu's C++ wrapper (``libpythonfmu-export``) as its binary; it
embeds CPython and forwards each FMI call to the slave class. The one that pythonfmu 0.7.0 ships
crashes C and C++ hosts at process exit (``Py_FinalizeEx`` run from a static destructor),
segfaults on a wrong resource location, accepts any GUID and fmuType and drops error messages
unless ``loggingOn`` is set. ``fmu_src/pythonfmu_export/`` holds its sources (pythonfmu 0.7.0,
MIT) with those fixed; its README lists every change. This module compiles them, offline, into
the bytes that replace ``binaries/linux64/<model>.so`` in the FMUs that ``python -m pythonfmu
build`` writes.

The compiler is zig's C++ compiler (``zig c++``: clang with LLVM's libc++ linked in statically),
the one that builds the native FMUs' binaries (:mod:`tmpjump.native.platforms`), for the same
target: x86-64 Linux against zig's glibc 2.17 stubs, so the binary loads on every Linux with
glibc >= 2.17 (a host g++ build needs the build machine's glibc, 2.36 on Debian 12). The Python
headers are the running interpreter's, under the stable ABI (CPython >= 3.8): the binary does not
depend on the interpreter that built it. The build is reproducible: the same sources, compiler
and flags give byte-identical binaries (no absolute paths in the output, ``-ffile-prefix-map``;
no time stamps).
"""

from __future__ import annotations

import platform
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from tmpjump.errors import TMPJumpError
from tmpjump.native.platforms import BY_NAME, Platform, zig_command
from tmpjump.paths import fmu_src_dir

SOURCES: tuple[str, ...] = ("fmi2.cpp", "PySlaveInstance.cpp")
TARGET: Platform = BY_NAME["x86_64-linux"]
"""The platform of the binary: zig's target with the glibc 2.17 stubs, as the native FMUs'."""
PLATFORM_DIR = "linux64"
"""The FMI 2 platform folder this builder makes a binary for."""
GUID_RESOURCE = "resources/fmu_guid.txt"
"""The FMU entry with the GUID that the wrapper's fmi2Instantiate requires (see Resources.hpp)."""
PYTHON_LIMITED_API = "0x03080000"
"""Stable ABI of CPython 3.8: the binary works with every CPython >= 3.8, as pythonfmu's own."""
COMPILE_TIMEOUT_S = 600.0
_FLAGS: tuple[str, ...] = (
    "-std=c++17", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Werror", "-Wno-sign-compare",
    f"-DPy_LIMITED_API={PYTHON_LIMITED_API}", "-g0", "-s",
    # never unmapped by dlclose: the interpreter outlives the instance (it is left to the process's
    # end) and keeps pointers into this library (the slave's types and callbacks), which a host that
    # unloads FMUs (libcosim does, before exit) would leave dangling: a segfault at exit
    "-Wl,-z,nodelete",
    # zig links libc++ in statically, so the FMU needs only the C library of the importing machine;
    # the version script exports only the FMI functions (two pythonfmu FMUs in one process must
    # not share C++ symbols).
)
_EXPORTS = "{\n  global: fmi2*;\n  local: *;\n};\n"


def wrapper_source_dir() -> Path:
    """``fmu_src/pythonfmu_export/src``: pythonfmu's wrapper sources with our fixes."""
    return fmu_src_dir() / "pythonfmu_export" / "src"


def cxx_command() -> list[str]:
    """The C++ compiler: ``zig c++`` (``$ZIG`` or the ``ziglang`` package).

    Raises
    ------
    TMPJumpError
        If zig is not available.
    """
    return [*zig_command(), "c++", "-target", TARGET.zig_target]


def python_include_dir() -> Path:
    """The running interpreter's C headers (``Python.h``).

    Raises
    ------
    TMPJumpError
        If they are not installed.
    """
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        raise TMPJumpError(f"building the Python FMUs needs the Python C headers, and {include} has no Python.h "
                           f"(install them, e.g. 'apt-get install python{sys.version_info[0]}-dev')")
    return include


def check_platform() -> None:
    """Raise TMPJumpError unless this is x86-64 Linux: the Python headers used are the running
    interpreter's, and only a Linux interpreter's ``pyconfig.h`` describes the target."""
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise TMPJumpError(f"the Python FMUs are built on x86-64 Linux only (this is {sys.platform} "
                           f"{platform.machine()})")


def build_wrapper() -> bytes:
    """Compile the wrapper; return the shared library's bytes (for ``binaries/linux64``).

    Raises
    ------
    TMPJumpError
        If a tool or header is missing or the compiler fails.
    """
    from tmpjump.fmi.native_fmus import fmi_header_dir  # fmpy's FMI 2 headers, as for the native FMUs

    check_platform()
    src = wrapper_source_dir()
    missing = [name for name in SOURCES if not (src / name).is_file()]
    if missing:
        raise TMPJumpError(f"the pythonfmu wrapper sources are incomplete: missing {', '.join(missing)} in {src}")
    with tempfile.TemporaryDirectory(prefix="tmpjump-pythonfmu-wrapper-") as tmp:
        exports = Path(tmp) / "exports.map"
        exports.write_text(_EXPORTS)
        library = Path(tmp) / "libpythonfmu-export.so"
        command = [*cxx_command(), *_FLAGS, f"-Wl,--version-script={exports}",
                   f"-ffile-prefix-map={src}=pythonfmu_export",
                   f"-I{src}", f"-I{fmi_header_dir()}", f"-I{python_include_dir()}",
                   "-o", str(library), *[str(src / name) for name in SOURCES]]
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=COMPILE_TIMEOUT_S)
        except subprocess.TimeoutExpired as exc:
            raise TMPJumpError(f"compiling the pythonfmu wrapper took more than {COMPILE_TIMEOUT_S:.0f} s") from exc
        if done.returncode != 0 or not library.is_file():
            tail = (done.stderr or done.stdout).strip().splitlines()[-15:]
            raise TMPJumpError(f"compiling the pythonfmu wrapper failed (exit {done.returncode}): " + " | ".join(tail))
        return library.read_bytes()
