"""Every native FMU carries a binary for every platform, and each binary loads on old, minimal systems.

Looked at, not run (the runs under wine and qemu are in test_native_cross_run.py; macOS cannot run
here): the ELF files with binutils' readelf, the Windows DLLs with objdump, the Mach-O files with
macholib. What they must be comes from outside the builder: the FMI standard's platform names and
the function list of the FMI headers (fmpy's copy), glibc 2.17 as the oldest C library, the system
DLLs of Windows, libSystem on macOS.
"""

from __future__ import annotations

import re
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import supported_platforms

KEYS = ("fmi2/TMPSpringDamper", "fmi2/TMPJumper", "fmi3/TMPSpringDamper", "fmi3/TMPJumper")
# FMI 3.0 section 2.5.1.4 (platform tuples) and FMI 2.0 section 2.3 (platform names), as asked for
PLATFORMS = {"fmi2": ("win64", "linux64", "darwin64"),
             "fmi3": ("x86_64-windows", "x86_64-linux", "aarch64-linux", "x86_64-darwin", "aarch64-darwin")}
SUFFIX = {"win64": ".dll", "linux64": ".so", "darwin64": ".dylib", "x86_64-windows": ".dll", "x86_64-linux": ".so",
          "aarch64-linux": ".so", "x86_64-darwin": ".dylib", "aarch64-darwin": ".dylib"}
ELF_MACHINE = {"linux64": "Advanced Micro Devices X86-64", "x86_64-linux": "Advanced Micro Devices X86-64",
               "aarch64-linux": "AArch64"}
GLIBC_OLDEST = (2, 17)
# Windows: the kernel and the Universal C Runtime (a system component of Windows 10 and later)
WINDOWS_SYSTEM_DLL = re.compile(r"^(kernel32|api-ms-win-crt-[a-z]+-l1-1-0)\.dll$", re.IGNORECASE)
LIBSYSTEM = "/usr/lib/libSystem.B.dylib"
# Defined by zig's Mach-O linker in every dylib it links (the image's own header), and exported:
# it has no option to hide them. They are not code, and macOS's two-level namespace binds every
# import to a named library, so they cannot capture another image's symbols.
MACHO_LINKER_SYMBOLS = {"_mh_dylib_header", "__dso_handle"}


def standard_functions(fmi: str) -> set[str]:
    """The functions an FMU of this FMI version exports: every ``FMIx_Export ...TYPE name;`` of the header."""
    import fmpy

    header = Path(fmpy.__file__).parent / "c-code" / ("fmi2Functions.h" if fmi == "fmi2" else "fmi3Functions.h")
    names = set(re.findall(r"^\s*FMI[23]_Export\s+\w+TYPE\s+(\w+)\s*;", header.read_text(), re.MULTILINE))
    assert len(names) > 40  # the header was parsed
    return names


@pytest.fixture(scope="module")
def binaries(native_fmus, tmp_path_factory) -> dict[tuple[str, str], Path]:
    """Every binary of every native FMU, extracted: (key, platform) -> path."""
    out: dict[tuple[str, str], Path] = {}
    root = tmp_path_factory.mktemp("binaries")
    for key in KEYS:
        fmi, model = key.split("/")
        with zipfile.ZipFile(native_fmus[key]) as zf:
            for platform in PLATFORMS[fmi]:
                out[(key, platform)] = Path(zf.extract(f"binaries/{platform}/{model}{SUFFIX[platform]}",
                                                       root / fmi))
    return out


def run(*command: str) -> str:
    return subprocess.run(command, capture_output=True, text=True, check=True).stdout


def cases(kind: str) -> list[tuple[str, str]]:
    return [(key, p) for key in KEYS for p in PLATFORMS[key[:4]] if SUFFIX[p] == kind]


@pytest.mark.parametrize("key", KEYS)
def test_every_fmu_carries_exactly_the_binaries_of_its_fmi_version(native_fmus, key) -> None:
    fmi, model = key.split("/")
    with zipfile.ZipFile(native_fmus[key]) as zf:
        shipped = {n for n in zf.namelist() if n.startswith("binaries/")}
    assert shipped == {f"binaries/{p}/{model}{SUFFIX[p]}" for p in PLATFORMS[fmi]}
    # fmpy's own labels: it maps the FMI 3 tuples to win64/linux64/darwin64 and has none for ARM Linux
    assert supported_platforms(str(native_fmus[key])) == ["c-code", "darwin64", "linux64", "win64"]


@pytest.mark.parametrize("key, platform", cases(".so"))
def test_linux_binary_needs_only_glibc_2_17_and_exports_only_the_fmi_api(binaries, key, platform) -> None:
    path = str(binaries[(key, platform)])
    assert f"Machine:                           {ELF_MACHINE[platform]}" in run("readelf", "-h", path)
    needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[(.+?)\]", run("readelf", "-d", path)))
    assert needed <= {"libc.so.6", "libm.so.6"}, needed
    versions = {tuple(map(int, v)) for v in re.findall(r"GLIBC_(\d+)\.(\d+)", run("readelf", "-V", "-W", path))}
    assert versions and max(versions) <= GLIBC_OLDEST, sorted(versions)
    exported = set()
    for line in run("readelf", "--dyn-syms", "-W", path).splitlines():
        fields = line.split()
        if len(fields) == 8 and fields[4] in ("GLOBAL", "WEAK") and fields[6] != "UND":
            exported.add(fields[7].split("@")[0])
    assert exported == standard_functions(key[:4])


@pytest.mark.parametrize("key, platform", cases(".dll"))
def test_windows_dll_imports_only_system_dlls_and_exports_only_the_fmi_api(binaries, key, platform) -> None:
    text = run("objdump", "-p", str(binaries[(key, platform)]))
    assert "file format pei-x86-64" in text
    imported = re.findall(r"DLL Name: (\S+)", text)
    assert imported and all(WINDOWS_SYSTEM_DLL.match(d) for d in imported), imported
    table = text.split("[Ordinal/Name Pointer] Table", 1)[1].split("\n\n", 1)[0]
    assert set(re.findall(r"\[\s*\d+\]\s+(\w+)", table)) == standard_functions(key[:4])


def macho_slices(path: Path) -> list:
    from macholib.MachO import MachO

    macho = MachO(str(path))
    return [(macho, header) for header in macho.headers]


@pytest.mark.parametrize("key, platform", cases(".dylib"))
def test_macos_dylib_is_for_its_architectures_links_libsystem_only_and_exports_the_fmi_api(
        binaries, key, platform) -> None:
    from macholib import mach_o
    from macholib.SymbolTable import SymbolTable

    model = key.split("/")[1]
    expected_arch = {"x86_64-darwin": ["x86_64"], "aarch64-darwin": ["ARM64"],
                     "darwin64": ["x86_64", "ARM64"]}[platform]  # FMI 2: one universal file, both Macs
    slices = macho_slices(binaries[(key, platform)])
    assert [mach_o.CPU_TYPE_NAMES[h.header.cputype] for _, h in slices] == expected_arch
    for macho, header in slices:
        assert header.header.filetype == mach_o.MH_DYLIB
        commands = {}
        for load, command, data in header.commands:
            commands.setdefault(load.get_cmd_name(), []).append((command, data))
        dylibs = [data.rstrip(b"\0").decode() for _, data in commands["LC_LOAD_DYLIB"]]
        assert dylibs == [LIBSYSTEM]
        assert commands["LC_ID_DYLIB"][0][1].rstrip(b"\0").decode() == f"@rpath/{model}.dylib"
        (build, _), = commands["LC_BUILD_VERSION"]
        assert build.platform == 1 and build.minos == 11 << 16  # PLATFORM_MACOS, macOS 11.0
        if mach_o.CPU_TYPE_NAMES[header.header.cputype] == "ARM64":
            assert "LC_CODE_SIGNATURE" in commands  # arm64 macOS loads signed code only (ad hoc is enough)
        symbols = SymbolTable(macho, header)
        exported = {name.decode()[1:] for _, name in symbols.extdefsyms}  # C names: without the leading _
        assert exported - MACHO_LINKER_SYMBOLS == standard_functions(key[:4])


def test_universal_macho_is_the_fat_format(tmp_path) -> None:
    """The fat header written by hand (<mach-o/fat.h>): slice order, offsets, alignment, bytes.

    The real darwin64 files are read back by macholib in the test above."""
    from tmpjump.native.platforms import universal_macho

    thin = [bytes.fromhex("cffaedfe") + (cpu).to_bytes(4, "little") + bytes(4) + bytes(range(5)) * 9
            for cpu in (0x01000007, 0x0100000C)]
    path = tmp_path / "fat.dylib"
    path.write_bytes(universal_macho(thin))
    data = path.read_bytes()
    assert data[:8] == bytes.fromhex("cafebabe00000002")
    offsets = [int.from_bytes(data[8 + 20 * i + 8:8 + 20 * i + 12], "big") for i in range(2)]
    assert offsets == [16384, 32768]
    assert [data[o:o + len(t)] for o, t in zip(offsets, thin)] == thin
    with pytest.raises(ValueError, match="not a thin 64-bit Mach-O"):
        universal_macho([data])


def test_builds_are_byte_for_byte_reproducible(native_fmus, tmp_path, monkeypatch) -> None:
    """Build the jumper FMUs again and compare bytes.

    FMI 3: the generated header is put at another path, so zig's compilation cache misses and the
    model is compiled and linked anew by every toolchain (zig's C libraries stay cached: a build
    with an empty zig cache, minutes long, gave the same bytes when this test was written).
    FMI 2: from zig's cache, so this checks the packaging and the universal darwin64 file.
    """
    from concurrent.futures import ThreadPoolExecutor

    from tmpjump.fmi import native_fmus as builder

    with ThreadPoolExecutor(max_workers=2) as pool:
        again = builder.build_fmu("TMPJumper", 2, tmp_path / "out", tmp_path / "work", submit=pool.submit)
        assert again.read_bytes() == native_fmus["fmi2/TMPJumper"].read_bytes()
        monkeypatch.setattr(builder, "generated_cache_dir", lambda: tmp_path / "cache")
        again = builder.build_fmu("TMPJumper", 3, tmp_path / "out", tmp_path / "work", submit=pool.submit)
        assert again.read_bytes() == native_fmus["fmi3/TMPJumper"].read_bytes()


# ---- tmpjump build --platforms ------------------------------------------------------------------------

def test_build_for_the_host_platform_only(tmp_path, capsys) -> None:
    from tmpjump.cli import main

    assert main(["build", "--target", "native", "--platforms", "host", "--out", str(tmp_path)]) == 0
    for key in KEYS:
        fmi, model = key.split("/")
        with zipfile.ZipFile(tmp_path / fmi / f"{model}.fmu") as zf:
            shipped = [n for n in zf.namelist() if n.startswith("binaries/")]
        assert shipped == [f"binaries/{'linux64' if fmi == 'fmi2' else 'x86_64-linux'}/{model}.so"]


@pytest.mark.parametrize("platforms, message", [
    ("x86_64-linux,sparc-solaris", "unknown platform 'sparc-solaris': choose 'all', 'host' or a comma-separated "
                                   "list of x86_64-linux, aarch64-linux, x86_64-windows, x86_64-darwin, aarch64-darwin"),
    (",", "unknown platform ',': choose"),
])
def test_an_unknown_platform_is_a_one_line_error(tmp_path, capsys, platforms, message) -> None:
    from tmpjump.cli import main

    assert main(["build", "--platforms", platforms, "--out", str(tmp_path)]) != 0
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not any(tmp_path.iterdir())  # nothing built, not even the pythonfmu FMUs


@pytest.mark.parametrize("zig, message", [
    (None, "needs the zig compiler: the Python package 'ziglang' is not installed (pip install 'tmpjump[build]'"),
    ("no-such-zig-tmpjump", "ZIG is set to 'no-such-zig-tmpjump', which was not found"),
])
def test_a_missing_cross_compiler_is_a_one_line_error(tmp_path, capsys, monkeypatch, zig, message) -> None:
    import importlib.util

    from tmpjump.cli import main

    if zig is None:
        monkeypatch.delenv("ZIG", raising=False)
        real = importlib.util.find_spec
        monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ziglang" else real(name, *a))
    else:
        monkeypatch.setenv("ZIG", zig)
    assert main(["build", "--target", "native", "--platforms", "x86_64-windows", "--out", str(tmp_path)]) != 0
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not any(tmp_path.iterdir())
