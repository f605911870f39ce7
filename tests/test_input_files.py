"""The input-file gate (tmpjump.input_files): only regular files of bounded size are read."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from tmpjump.input_files import InputFileError, checked_input_file, read_input_bytes, read_input_text


def test_a_regular_file_is_read_and_a_symlink_is_followed(tmp_path: Path) -> None:
    target = tmp_path / "data.csv"
    target.write_text("u,F\n0,0\n")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    assert read_input_text(link, "the CSV") == "u,F\n0,0\n"
    assert checked_input_file(target, "the CSV") == target


@pytest.mark.parametrize("make, kind", [
    (lambda p: p.mkdir(), "a folder"),
    (lambda p: os.mkfifo(p), "a FIFO"),
])
def test_special_files_are_refused_before_any_read(tmp_path: Path, make, kind: str) -> None:
    path = tmp_path / "x"
    make(path)
    done: list[BaseException] = []

    def attempt() -> None:
        try:
            read_input_bytes(path, "the CSV")
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread
            done.append(exc)

    reader = threading.Thread(target=attempt, daemon=True)
    reader.start()
    reader.join(10)
    assert not reader.is_alive(), "the reader blocked"
    assert isinstance(done[0], InputFileError) and kind in str(done[0])


def test_a_device_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="character device"):
        read_input_bytes("/dev/zero", "the CSV")


def test_a_missing_file_and_one_above_the_bound(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="does not exist"):
        checked_input_file(tmp_path / "none.csv", "the CSV")
    big = tmp_path / "big.csv"
    with big.open("wb") as handle:  # sparse: 3 GiB without writing them
        handle.truncate(3 * 1024 ** 3)
    with pytest.raises(InputFileError, match="3,221,225,472 bytes; at most 1,000 are read"):
        read_input_bytes(big, "the CSV", max_bytes=1000)
    small = tmp_path / "small.csv"
    small.write_bytes(b"x" * 1000)
    assert len(read_input_bytes(small, "the CSV", max_bytes=1000)) == 1000


def test_text_that_is_not_utf8_is_named(tmp_path: Path) -> None:
    path = tmp_path / "latin1.csv"
    path.write_bytes("Weg [\xb5m]\n".encode("latin-1"))
    with pytest.raises(InputFileError, match="not utf-8-sig text"):
        read_input_text(path, "the CSV")
    assert read_input_text(path, "the CSV", encoding="latin-1") == "Weg [µm]\n"
