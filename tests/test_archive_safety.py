"""The archive gate (tmpjump.fmi.archive_safety): crafted zips made here refuse in one line, before
anything is extracted; real FMUs pass; and every command that reads an FMU or SSP goes through it.

The bombs are cheap: a real deflated entry of zeros written as a repeated, fully flushed deflate
block (3 GiB in about 3 MB, built in about a second), or a central directory that claims sizes or
counts its data do not have. The gate must refuse both from what the directory claims.
"""

from __future__ import annotations

import ast
import os
import re
import stat
import struct
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import Callable

import pytest

from tmpjump.cli import build_parser, main
from tmpjump.fmi import archive_safety as gate
from tmpjump.fmi.archive_safety import UnsafeArchiveError, check_archive

SRC = Path(gate.__file__).resolve().parents[1]

_LOCAL = struct.Struct("<4s5H3L2H")
_CENTRAL = struct.Struct("<4s6H3L5H2L")
_END = struct.Struct("<4s4H2LH")


# -- crafted archives --------------------------------------------------------------------------
def plain_zip(path: Path, entries: dict[str, bytes] | None = None, infos: tuple[zipfile.ZipInfo, ...] = ()) -> Path:
    """A small zip with a modelDescription.xml, the ``entries`` and the crafted ``infos`` (data b"x")."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("modelDescription.xml", "<fmiModelDescription/>")
        for name, data in (entries or {}).items():
            archive.writestr(name, data)
        for info in infos:
            archive.writestr(info, b"x")
    return path


def typed_entry(name: str, file_type: int) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name)
    info.create_system = 3  # Unix: the mode in the high 16 bits is what extractors honour
    info.external_attr = (file_type | 0o644) << 16
    return info


def zero_bomb(path: Path, size: int, name: str = "resources/zeros.bin") -> Path:
    """A valid zip whose one deflated entry is ``size`` zero bytes, written streaming.

    After a full flush deflate starts afresh, so the compressed bytes of each 16 MiB block of zeros
    are the same: one block is compressed once and written ``size / 16 MiB`` times.
    """
    block = 1 << 24
    assert size % block == 0 and size < 1 << 32  # no zip64 fields needed
    co = zlib.compressobj(9, zlib.DEFLATED, -15)
    packed = co.compress(bytes(block)) + co.flush(zlib.Z_FULL_FLUSH)
    tail = co.flush(zlib.Z_FINISH)
    zeros, crc = bytes(block), 0
    for _ in range(size // block):
        crc = zlib.crc32(zeros, crc)
    csize = len(packed) * (size // block) + len(tail)
    raw = name.encode()
    with open(path, "wb") as f:
        f.write(_LOCAL.pack(b"PK\x03\x04", 20, 0, 8, 0, 0x21, crc, csize, size, len(raw), 0) + raw)
        for _ in range(size // block):
            f.write(packed)
        f.write(tail)
        directory_at = f.tell()
        central = _CENTRAL.pack(b"PK\x01\x02", 20, 20, 0, 8, 0, 0x21, crc, csize, size, len(raw), 0, 0, 0, 0,
                                0o100644 << 16, 0) + raw
        f.write(central)
        f.write(_END.pack(b"PK\x05\x06", 0, 0, 1, 1, len(central), directory_at, 0))
    return path


def forge_sizes(path: Path, file_size: int, compress_size: int) -> Path:
    """Rewrite every central-directory entry of ``path`` to claim these sizes (bytes)."""
    data = bytearray(path.read_bytes())
    at = data.find(b"PK\x01\x02")
    while at >= 0:
        struct.pack_into("<2L", data, at + 20, compress_size, file_size)
        at = data.find(b"PK\x01\x02", at + 4)
    path.write_bytes(bytes(data))
    return path


def forge_count(path: Path, entries: int) -> Path:
    """Rewrite the end record of ``path`` to claim ``entries`` entries (at most 65,535)."""
    data = bytearray(path.read_bytes())
    at = data.rfind(b"PK\x05\x06")
    struct.pack_into("<2H", data, at + 8, entries, entries)
    path.write_bytes(bytes(data))
    return path


def refusal(path: Path, what: str = "FMU") -> str:
    with pytest.raises(UnsafeArchiveError) as err:
        check_archive(path, what)
    text = str(err.value)
    assert "\n" not in text and text.count(str(path)) == 1, text  # one reason, not one wrapped in another
    return text


# -- the gate on its own -----------------------------------------------------------------------
@pytest.mark.parametrize("name, problem", [
    ("../../outside.txt", "has a '..' component"),
    ("resources/../../outside.txt", "has a '..' component"),
    ("/etc/outside.txt", "is an absolute path"),
    ("\\windows\\outside.txt", "is an absolute path"),
    ("C:outside.txt", "is an absolute path"),
    ("resources\\data.txt", "has a backslash"),
])
def test_names_that_leave_the_folder_are_refused(tmp_path: Path, name: str, problem: str) -> None:
    fmu = plain_zip(tmp_path / "evil.fmu", infos=(zipfile.ZipInfo(name),))
    assert f"its entry {name!r} {problem}" in refusal(fmu)


@pytest.mark.parametrize("file_type, words", [
    (stat.S_IFLNK, "is a symbolic link"), (stat.S_IFCHR, "is a character device"),
    (stat.S_IFBLK, "is a block device"), (stat.S_IFIFO, "is a FIFO"), (stat.S_IFSOCK, "is a socket"),
])
def test_links_and_devices_are_refused(tmp_path: Path, file_type: int, words: str) -> None:
    fmu = plain_zip(tmp_path / "typed.fmu", infos=(typed_entry("resources/thing", file_type),))
    assert f"'resources/thing' {words}" in refusal(fmu)


def test_a_name_given_twice_and_an_encrypted_entry_are_refused(tmp_path: Path) -> None:
    with pytest.warns(UserWarning, match="Duplicate name"):
        twice = plain_zip(tmp_path / "twice.fmu", {"resources/a.txt": b"1"}, (zipfile.ZipInfo("resources/a.txt"),))
    assert "'resources/a.txt' is given twice" in refusal(twice)
    locked = plain_zip(tmp_path / "locked.fmu", {"resources/locked.bin": b"secret"})
    data = bytearray(locked.read_bytes())  # Python writes no encrypted entries: set the flag in place
    at = data.rfind(b"PK\x01\x02")  # the last directory entry is resources/locked.bin
    data[at + 8] |= 0x1
    locked.write_bytes(bytes(data))
    assert "'resources/locked.bin' is encrypted" in refusal(locked)


def test_a_bomb_by_ratio_is_refused_before_it_is_read(tmp_path: Path) -> None:
    """A real 3 GiB entry of zeros in a 3 MB file: the issue's bomb; refused in well under its inflate time."""
    bomb = zero_bomb(tmp_path / "bomb.fmu", 3 * 1024 ** 3)
    assert bomb.stat().st_size < 4 * 1024 ** 2
    text = refusal(bomb)
    assert "'resources/zeros.bin' expands 1,0" in text and "3,221,225,472 bytes" in text
    # the same construction, small, is a valid archive: the refusal is for the ratio, not for a broken file
    small = zero_bomb(tmp_path / "small.zip", 1 << 24)
    with zipfile.ZipFile(small) as archive:
        assert archive.testzip() is None and archive.read("resources/zeros.bin") == bytes(1 << 24)
    assert "expands" in refusal(small)


def test_the_ratio_limit_starts_at_its_floor(tmp_path: Path) -> None:
    """Zeros just below the floor pass however well they compress; just above they do not."""
    below = plain_zip(tmp_path / "below.fmu", {"resources/zeros": bytes(gate.RATIO_FLOOR_BYTES - 1)})
    assert check_archive(below).total_bytes == gate.RATIO_FLOOR_BYTES - 1 + len("<fmiModelDescription/>")
    above = plain_zip(tmp_path / "above.fmu", {"resources/zeros": bytes(gate.RATIO_FLOOR_BYTES)})
    assert "expands" in refusal(above)


def test_a_bomb_by_total_size_is_refused(tmp_path: Path) -> None:
    """Two entries each claiming 1.5 GiB at a plausible ratio (150): only their sum is too large."""
    fmu = plain_zip(tmp_path / "big.fmu", {"resources/a.bin": b"a", "resources/b.bin": b"b"})
    each = 3 * 1024 ** 3 // 4
    forge_sizes(fmu, each, each // 150)
    text = refusal(fmu)
    assert "expand to" in text and f"at most {gate.MAX_TOTAL_BYTES:,}" in text


def test_a_bomb_by_entry_count_is_refused(tmp_path: Path) -> None:
    many = tmp_path / "many.fmu"
    with zipfile.ZipFile(many, "w") as archive:
        for k in range(gate.MAX_ENTRIES + 1):
            archive.writestr(f"resources/{k}", b"")
    assert f"claims {gate.MAX_ENTRIES + 1:,} entries" in refusal(many)
    # a directory claiming 60,000 entries is refused from its end record, before it is parsed
    claimed = forge_count(plain_zip(tmp_path / "claimed.fmu"), 60_000)
    assert "claims 60,000 entries" in refusal(claimed)


def test_a_zip64_directory_claiming_200000_entries_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Over 65,535 entries the count lives in the zip64 end record (the classic one says 0xFFFF):
    the issue's 200,000-entry FMU, whose directory alone takes seconds to parse."""
    monkeypatch.setattr(zipfile, "ZIP_FILECOUNT_LIMIT", 1)  # Python then writes the zip64 records
    fmu = plain_zip(tmp_path / "zip64.fmu", {"resources/a": b"a"})
    monkeypatch.undo()
    data = bytearray(fmu.read_bytes())
    at = data.rfind(b"PK\x06\x06")
    assert at > 0
    struct.pack_into("<2Q", data, at + 24, 200_000, 200_000)
    struct.pack_into("<2H", data, data.rfind(b"PK\x05\x06") + 8, 0xFFFF, 0xFFFF)
    fmu.write_bytes(bytes(data))
    assert "claims 200,000 entries" in refusal(fmu)


def test_data_that_disagree_with_the_directory_are_refused(tmp_path: Path) -> None:
    """A directory that understates a size (the stream is longer) fails the data check."""
    fmu = forge_sizes(plain_zip(tmp_path / "liar.fmu", {"resources/a.txt": b"0123456789" * 100}), 10, 10)
    assert "does not match the archive's directory" in refusal(fmu)


@pytest.mark.parametrize("make, words", [
    (lambda p: (p.write_text("not a zip"), p)[1], "not a readable zip archive"),
    (lambda p: (p.write_bytes(b""), p)[1], "not a readable zip archive"),
    (lambda p: (os.mkfifo(p), p)[1], "FIFO"),
    (lambda p: p, "does not exist"),
    (lambda p: (p.symlink_to("/dev/zero"), p)[1], "character device"),
])
def test_files_that_are_not_archives_are_refused(tmp_path: Path, make: Callable[[Path], Path], words: str) -> None:
    assert words in refusal(make(tmp_path / "odd.fmu"))


def test_an_ssp_is_checked_with_the_fmus_inside_it(tmp_path: Path) -> None:
    inner = plain_zip(tmp_path / "inner.fmu", infos=(zipfile.ZipInfo("../../escape"),))
    ssp = plain_zip(tmp_path / "system.ssp", {"SystemStructure.ssd": b"<ssd/>", "resources/x.fmu": inner.read_bytes()})
    assert "system.ssp:resources/x.fmu is refused as an FMU: its entry '../../escape'" in refusal(ssp, "SSP")
    good = plain_zip(tmp_path / "good.ssp", {"SystemStructure.ssd": b"<ssd/>",
                                            "resources/x.fmu": plain_zip(tmp_path / "ok.fmu").read_bytes()})
    assert check_archive(good, "SSP").entries == 3


def test_real_fmus_pass(native_fmus: dict[str, Path], python_fmus: dict[str, Path]) -> None:
    for fmu in [*native_fmus.values(), *python_fmus.values()]:
        summary = check_archive(fmu)
        with zipfile.ZipFile(fmu) as archive:
            assert summary.entries == len(archive.infolist())
            assert summary.total_bytes == sum(i.file_size for i in archive.infolist())


# -- every command that reads an archive goes through the gate ---------------------------------
CRAFTED = "tmpjump-crafted-entry.bin"


def _fmu_dir(tmp: Path, bomb: Path) -> Path:
    for fmi in ("fmi2", "fmi3"):
        (tmp / "fmus" / fmi).mkdir(parents=True)
        for model in ("TMPJumper", "TMPSpringDamper"):
            os.link(bomb, tmp / "fmus" / fmi / f"{model}.fmu")
    return tmp / "fmus"


def _tree(tmp: Path, bomb: Path) -> Path:
    from tmpjump.harness import crosscheck as xc

    case = tmp / "tree" / "fmus" / "2.0" / "me" / "linux64" / "tmpjump" / xc.__version__ / "TMPJumper"
    case.mkdir(parents=True)
    os.link(bomb, case / "TMPJumper.fmu")
    return tmp / "tree"


ARCHIVE_INPUTS: dict[tuple[str, str], Callable[[Path, Path], list[str]]] = {
    ("validate", "--fmu"): lambda t, b: ["validate", "--fmu", str(b), "--out", str(t / "report"), "--quick"],
    ("linearize", "--fmu"): lambda t, b: ["linearize", "--fmu", str(b)],
    ("crosscheck export", "--fmu-dir"): lambda t, b: ["crosscheck", "export", "--out", str(t / "x"),
                                                      "--fmu-dir", str(_fmu_dir(t, b))],
    ("crosscheck run", "--tree"): lambda t, b: ["crosscheck", "run", "--tree", str(_tree(t, b)), "--out", str(t / "r")],
}
"""Every CLI option that names an FMU, or a folder of them, and how to hand it a bomb."""


def _options(parser, prefix: str = "") -> list[tuple[str, str, str]]:
    """(command, option, help) of every option of every (sub)command."""
    import argparse

    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out += _options(sub, f"{prefix} {name}".strip())
        elif action.option_strings:
            out.append((prefix, action.option_strings[-1], action.help or ""))
    return out


def test_the_table_holds_every_option_that_names_an_fmu() -> None:
    """An option named for an FMU, an SSP or an exported tree of FMUs is in the table."""
    found = {(command, option) for command, option, _help in _options(build_parser())
             if re.search(r"fmu|ssp|tree", option, re.I)}
    assert found == set(ARCHIVE_INPUTS)


CRAFTED_FMUS: dict[str, tuple[Callable[[Path], Path], str]] = {
    "bomb": (lambda p: zero_bomb(p, 1 << 30, f"resources/{CRAFTED}"), "expands"),
    "slip": (lambda p: plain_zip(p, {f"../../../{CRAFTED}": b"written outside"}), "has a '..' component"),
    "absolute": (lambda p: plain_zip(p, {f"/tmp/{CRAFTED}": b"written anywhere"}), "is an absolute path"),
}


@pytest.mark.parametrize("crafted", sorted(CRAFTED_FMUS))
@pytest.mark.parametrize("key", sorted(ARCHIVE_INPUTS), ids=" ".join)
def test_each_command_refuses_a_crafted_fmu_in_one_line_extracting_nothing(
        key: tuple[str, str], crafted: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    make, words = CRAFTED_FMUS[crafted]
    work = tmp_path / "a" / "b" / "c"
    work.mkdir(parents=True)
    fmu = make(work / "crafted.fmu")
    scratch = work / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))  # where fmpy and libcosim would extract
    argv = ARCHIVE_INPUTS[key](work, fmu)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is refused as an FMU" in err and words in err, err
    written = [p for p in tmp_path.rglob("*") if p.is_file() and p.stat().st_ino != fmu.stat().st_ino]
    assert not any(p.name == CRAFTED for p in written) and not Path("/tmp", CRAFTED).exists()
    assert sum(p.stat().st_size for p in written) < 1 << 20


OPENERS = re.compile(r"zipfile\.ZipFile\((?![^)]*['\"]w['\"])|\bextract\(|read_model_description\(|simulate_fmu\(|"
                     r"CosimLocalSlave\(|from_ssp_file\(")
GATES = re.compile(r"check_archive\(|check_fmu_archive\(|check_ssp_archive\(|inspect_fmu\(")
OWN_ARCHIVES = {
    "fmi/python_fmus.py": "reads the FMU pythonfmu has just built in a temporary folder",
    "harness/reference.py": "simulates an FMUInfo, made by inspect_fmu (gated)",
    "harness/linear.py": "simulates an FMUInfo, made by inspect_fmu (gated)",
}
"""Modules that open an archive without calling the gate themselves, and why that is safe."""


def test_every_module_that_opens_an_archive_calls_the_gate() -> None:
    openers = {}
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC).as_posix()
        if "fmu_src" in rel or rel == "fmi/archive_safety.py":
            continue
        code = ast.unparse(ast.parse(path.read_text()))  # without comments and docstrings' layout
        body = "\n".join(line for line in code.splitlines() if not line.lstrip().startswith(("'", '"')))
        if OPENERS.search(body):
            openers[rel] = bool(GATES.search(body))
    assert openers, "the scan found no module that opens an archive"
    ungated = sorted(rel for rel, gated in openers.items() if not gated and rel not in OWN_ARCHIVES)
    assert ungated == []
    assert set(OWN_ARCHIVES) <= set(openers)  # the list names no module that no longer opens one
