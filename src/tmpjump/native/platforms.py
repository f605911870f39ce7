"""The platforms a native FMU carries binaries for, and the cross compiler that builds them.

Every binary of every native FMU is compiled on this (Linux) machine by the C compiler of the zig
toolchain (``zig cc``, clang with zig's bundled C libraries), which the ``ziglang`` package on PyPI
ships: one compiler, one set of flags (:data:`C_FLAGS`), five targets. The Linux targets link
against zig's glibc 2.17 stubs, so the binaries need nothing newer than glibc 2.17; the Windows
target links against the Universal C Runtime (system DLLs of Windows 10+); the macOS targets link
against libSystem only. Only the FMI functions are exported (``-fvisibility=hidden``; the FMI
headers mark the API ``visibility("default")`` / ``dllexport``).

FMI 2.0 names three of the platforms (``win64``, ``linux64``, ``darwin64``); its ``darwin64``
binary is a universal Mach-O holding the x86_64 and the arm64 slices (:func:`universal_macho`),
so FMI 2 importers on Intel and on Apple-silicon Macs both find a binary they can load.
``aarch64-linux`` has no FMI 2.0 name: the FMI 2 FMUs do not carry it.
"""

from __future__ import annotations

import importlib.util
import os
import platform as host_info
import shutil
import struct
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from tmpjump.errors import TMPJumpError

# The flags of every C compile of the native model, for every platform and compiler (gcc for the
# host's physics library, zig cc for the FMU binaries). -ffp-contract=off: no fused multiply-add,
# so aarch64 and x86_64 evaluate the same IEEE operations (results differ only where libm does).
# -O3 without the vectorisers: gcc's -O3 peels and unrolls the integrator's 4-component loops (the C
# release jump 1.23x faster than at -O2, same results to the bit), while vectorised stage sums cost
# more than they save: they load two components at once from a stage that the vector field has just
# stored one component at a time, and such a load cannot be forwarded from the stores (it waits for
# them to reach the cache, on every evaluation's critical path). gcc's -fno-tree-vectorize turns off
# both of its vectorisers; clang's (zig cc) only the loop one, so -fno-tree-slp-vectorize (a name both
# compilers take) turns off clang's SLP vectoriser too: the zig-built release jump 1.17x faster, as
# fast as gcc's (benchmarks/bench_native_fmu.py).
C_FLAGS: tuple[str, ...] = ("-std=c99", "-O3", "-fno-tree-vectorize", "-fno-tree-slp-vectorize", "-Wall", "-Wextra",
                            "-Werror", "-ffp-contract=off", "-fvisibility=hidden")
LIBRARIES: tuple[str, ...] = ("-lm",)
# macOS: the oldest release the binaries load on; older than zig's minimum is not possible.
MACOS_MINIMUM = "11.0"
GLIBC_MINIMUM = "2.17"


@dataclass(frozen=True)
class Platform:
    """One target platform of the native FMUs.

    Attributes
    ----------
    name : str
        The FMI 3.0 platform tuple (``binaries/<name>/`` of an FMI 3 FMU), e.g. ``"x86_64-windows"``.
    fmi2_dir : str or None
        The FMI 2.0 platform directory (``"win64"``, ``"linux64"``, ``"darwin64"``), or None where
        FMI 2.0 defines none.
    zig_target : str
        The ``-target`` of ``zig cc`` (architecture, OS with minimum version, C library).
    extension : str
        The shared library suffix: ``.so``, ``.dll`` or ``.dylib``.
    """

    name: str
    fmi2_dir: str | None
    zig_target: str
    extension: str

    @property
    def os(self) -> str:
        """``linux``, ``windows`` or ``darwin``."""
        return self.name.split("-", 1)[1]

    @property
    def arch(self) -> str:
        """``x86_64`` or ``aarch64``."""
        return self.name.split("-", 1)[0]

    def link_flags(self, library_name: str) -> tuple[str, ...]:
        """Flags of a shared-library link for this platform; ``library_name`` is the file's name."""
        if self.os == "linux":
            return ("-fPIC", "-shared", "-Wl,-z,defs")
        if self.os == "darwin":
            # the install name is fixed (not the build path): the same bytes from any build directory
            return ("-shared", f"-Wl,-install_name,@rpath/{library_name}")
        return ("-shared",)


PLATFORMS: tuple[Platform, ...] = (
    Platform("x86_64-linux", "linux64", f"x86_64-linux-gnu.{GLIBC_MINIMUM}", ".so"),
    Platform("aarch64-linux", None, f"aarch64-linux-gnu.{GLIBC_MINIMUM}", ".so"),
    Platform("x86_64-windows", "win64", "x86_64-windows-gnu", ".dll"),
    Platform("x86_64-darwin", "darwin64", f"x86_64-macos.{MACOS_MINIMUM}", ".dylib"),
    Platform("aarch64-darwin", "darwin64", f"aarch64-macos.{MACOS_MINIMUM}", ".dylib"),
)
BY_NAME: dict[str, Platform] = {p.name: p for p in PLATFORMS}


def host_platform() -> Platform:
    """The platform of the running machine.

    Raises
    ------
    TMPJumpError
        If this machine is none of :data:`PLATFORMS`.
    """
    arch = {"amd64": "x86_64", "x86_64": "x86_64", "arm64": "aarch64", "aarch64": "aarch64"}.get(
        host_info.machine().lower())
    system = {"linux": "linux", "win32": "windows", "darwin": "darwin"}.get(sys.platform)
    name = f"{arch}-{system}"
    if name not in BY_NAME:
        raise TMPJumpError(f"this machine ({host_info.machine()}, {sys.platform}) is not a platform the native "
                           f"FMUs are built for; choose from {', '.join(BY_NAME)}")
    return BY_NAME[name]


def select(spec: str) -> tuple[Platform, ...]:
    """The platforms of ``spec``: ``all``, ``host``, or a comma-separated list of FMI 3 platform names.

    Raises
    ------
    TMPJumpError
        For an unknown name or an empty list.
    """
    spec = spec.strip()
    if spec == "all":
        return PLATFORMS
    if spec == "host":
        return (host_platform(),)
    names = [n.strip() for n in spec.split(",") if n.strip()]
    unknown = [n for n in names if n not in BY_NAME]
    if unknown or not names:
        raise TMPJumpError(f"unknown platform {', '.join(map(repr, unknown)) or repr(spec)}: choose 'all', 'host' "
                           f"or a comma-separated list of {', '.join(BY_NAME)}")
    return tuple(p for p in PLATFORMS if p.name in names)  # the table's order: reproducible output


def zig_command() -> list[str]:
    """The command that runs zig: ``$ZIG`` if set, else the ``ziglang`` package (``python -m ziglang``).

    Raises
    ------
    TMPJumpError
        If neither is available (one line saying what to install).
    """
    zig = os.environ.get("ZIG")
    if zig:
        path = shutil.which(zig)
        if path is None:
            raise TMPJumpError(f"ZIG is set to '{zig}', which was not found; unset it to use the ziglang package")
        return [path]
    if importlib.util.find_spec("ziglang") is None:
        raise TMPJumpError("building FMU binaries needs the zig compiler: the Python package 'ziglang' is not "
                           "installed (pip install 'tmpjump[build]', or set ZIG to a zig executable)")
    return [sys.executable, "-m", "ziglang"]


def compile_shared_library(target: Platform, sources: list[Path], output: Path, include_dirs: list[Path],
                           what: str) -> Path:
    """Compile C sources into a shared library for ``target`` with zig cc; returns ``output``.

    ``output`` should be alone in its directory: on Windows the linker also writes an import
    library (``.lib``) next to the DLL.

    Raises
    ------
    TMPJumpError
        If zig is missing or the compilation fails (with the compiler's messages).
    """
    output.parent.mkdir(parents=True, exist_ok=True)
    command = [*zig_command(), "cc", "-target", target.zig_target, *C_FLAGS, "-g0", "-s",
               *target.link_flags(output.name), *[f"-I{d}" for d in include_dirs], "-o", str(output),
               *[str(s) for s in sources], *LIBRARIES]
    run_compiler(command, f"{what} for {target.name}")
    return output


def run_compiler(command: list[str], what: str) -> None:
    """Run a compiler command; a failure raises TMPJumpError with the command and its output."""
    try:
        result = subprocess.run(command, capture_output=True, text=True)
    except FileNotFoundError as exc:
        raise TMPJumpError(f"compiling {what}: {command[0]} was not found") from exc
    if result.returncode != 0:
        raise TMPJumpError(f"compiling {what} failed:\n{' '.join(command)}\n{result.stdout}{result.stderr}")


_FAT_MAGIC = 0xCAFEBABE
_MACHO_64_MAGIC = 0xFEEDFACF
_FAT_ALIGN = 14  # 2**14 = 16 KiB, the arm64 page size (lipo's alignment for arm64 slices)


def universal_macho(slices: list[bytes]) -> bytes:
    """A universal ("fat") Mach-O file holding the given thin 64-bit Mach-O files, in that order.

    The format (``<mach-o/fat.h>``): a big-endian header (magic, count), one (cputype,
    cpusubtype, offset, size, align) record per slice, then each slice at a 2**align boundary.
    Written here because no ``lipo`` exists on Linux by default; every slice keeps its own code
    signature.
    """
    if not slices:
        raise ValueError("a universal Mach-O needs at least one slice")
    header = struct.pack(">II", _FAT_MAGIC, len(slices))
    offset = len(header) + 20 * len(slices)
    records, body = [], b""
    alignment = 1 << _FAT_ALIGN
    for data in slices:
        magic, cputype, cpusubtype = struct.unpack_from("<III", data, 0)
        if magic != _MACHO_64_MAGIC:
            raise ValueError("a slice of a universal Mach-O is not a thin 64-bit Mach-O file")
        start = -(-(offset + len(body)) // alignment) * alignment
        body += b"\0" * (start - offset - len(body)) + data
        records.append(struct.pack(">IIIII", cputype, cpusubtype, start, len(data), _FAT_ALIGN))
    return header + b"".join(records) + body
