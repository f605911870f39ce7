"""Run programs built for another platform on this x86-64 Linux machine: Windows ones under wine,
aarch64 Linux ones under qemu-user.

This is how the native FMUs' Windows and ARM Linux binaries are checked by running them (the test
tests/test_native_cross_run.py and benchmarks/bench_cross_platform.py): a small C host program is
cross-compiled with the FMUs' own toolchain (:func:`compile_host_program`) and run by
:class:`Wine` or :class:`Qemu`, which load the FMU binary of their platform. macOS binaries cannot
be run here.

wine needs a prefix (a fake Windows installation) that takes seconds to boot: a :class:`Wine`
boots one throwaway prefix once and runs every program in it; ``close()`` stops its wineserver.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from tmpjump.errors import TMPJumpError
from tmpjump.native.platforms import Platform, run_compiler, zig_command

AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")  # Debian's libc6-arm64-cross: the ARM C library
WINE_LOADERS = ("wine64", "wine", "/usr/lib/wine/wine64")  # Debian's wine64 package has only the last


def compile_host_program(source: Path, target: Platform, out_dir: Path, include_dirs: list[Path]) -> Path:
    """Cross-compile one C host program for ``target`` with zig cc; returns the executable.

    Raises
    ------
    TMPJumpError
        If zig is missing or the compilation fails.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    program = out_dir / (source.stem + (".exe" if target.os == "windows" else ""))
    libraries = ["-ldl", "-lm"] if target.os == "linux" else []  # glibc 2.17: dlopen is in libdl
    run_compiler([*zig_command(), "cc", "-target", target.zig_target, "-std=c99", "-O1", "-g0", "-s", "-Wall",
                  "-Wextra", "-Werror", *[f"-I{d}" for d in include_dirs], "-o", str(program), str(source),
                  *libraries], f"the host program {source.name}")
    return program


def wine_loader() -> str | None:
    """The wine executable, or None."""
    for name in WINE_LOADERS:
        path = shutil.which(name) if "/" not in name else (name if os.access(name, os.X_OK) else None)
        if path:
            return path
    return None


def wine_missing() -> str | None:
    """Why Windows programs cannot run here (one line), or None if they can."""
    return None if wine_loader() else "wine is not installed (apt-get install wine64; .ci/run does)"


def qemu_missing() -> str | None:
    """Why aarch64 Linux programs cannot run here (one line), or None if they can."""
    if shutil.which("qemu-aarch64") is None:
        return "qemu-user is not installed (apt-get install qemu-user; .ci/run does)"
    if not (AARCH64_SYSROOT / "lib" / "ld-linux-aarch64.so.1").exists():
        return f"no ARM C library in {AARCH64_SYSROOT} (apt-get install libc6-arm64-cross; .ci/run does)"
    return None


class Wine:
    """A throwaway wine prefix in ``prefix`` (a new or empty directory), booted on creation.

    Raises
    ------
    TMPJumpError
        If wine is missing or the prefix does not boot.
    """

    def __init__(self, prefix: Path, timeout: float = 600.0) -> None:
        loader = wine_loader()
        if loader is None:
            raise TMPJumpError(wine_missing())
        self.loader = loader
        self.server = shutil.which("wineserver") or str(Path(loader).with_name("wineserver64"))
        self.env = {**os.environ, "WINEPREFIX": str(prefix), "WINEDEBUG": "-all",
                    "WINEDLLOVERRIDES": "mscoree,mshtml="}  # no Mono or Gecko installer dialogs
        self.env.pop("DISPLAY", None)  # console programs only
        boot = self.run(["wineboot", "--init"], cwd=Path(prefix).parent, timeout=timeout)
        if boot.returncode != 0:
            raise TMPJumpError(f"wine did not boot its prefix {prefix}: {boot.stderr.strip()[-300:]}")

    def run(self, args: list[str], cwd: Path, timeout: float = 300.0) -> subprocess.CompletedProcess:
        """Run a Windows program (path and arguments) with working directory ``cwd``."""
        return subprocess.run([self.loader, *args], env=self.env, cwd=cwd, capture_output=True, text=True,
                              timeout=timeout, stdin=subprocess.DEVNULL)

    def close(self) -> None:
        """Stop this prefix's wineserver (it would otherwise linger a few seconds)."""
        subprocess.run([self.server, "-k"], env=self.env, capture_output=True, timeout=60)


class Qemu:
    """Runs aarch64 Linux programs under qemu-user against Debian's ARM C library.

    Raises
    ------
    TMPJumpError
        If qemu-user or the ARM C library is missing.
    """

    def __init__(self) -> None:
        reason = qemu_missing()
        if reason:
            raise TMPJumpError(reason)
        emulator = shutil.which("qemu-aarch64")
        if emulator is None:  # qemu_missing() checked it; a PATH change since is still an error
            raise TMPJumpError("qemu-user is not installed: qemu-aarch64 not found on PATH")
        self.emulator: str = emulator

    def run(self, args: list[str], cwd: Path, timeout: float = 300.0) -> subprocess.CompletedProcess:
        """Run an aarch64 Linux program (path and arguments) with working directory ``cwd``."""
        return subprocess.run([self.emulator, "-L", str(AARCH64_SYSROOT), *args], cwd=cwd, capture_output=True,
                              text=True, timeout=timeout)
