"""``tmpjump build``: a progress line per compiled binary and written FMU, on one clock (the
validation's too, as ``all`` runs it), and a platform FMI 2.0 has no name for (aarch64-linux) goes
into the FMI 3 FMUs only, said on stderr."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import pytest

from tmpjump.cli import main
from tmpjump.native.platforms import PLATFORMS


def test_fmi2_has_no_aarch64_linux_platform_name() -> None:
    # FMI 2.0 standard, section 2.1: binaries/ knows win32, win64, linux32, linux64, darwin32, darwin64
    names = {p.name: p.fmi2_dir for p in PLATFORMS}
    assert names["aarch64-linux"] is None and names["x86_64-linux"] == "linux64"


def test_build_for_aarch64_linux_only_skips_fmi2_says_so_and_shows_progress(tmp_path: Path,
                                                                           capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["build", "--target", "native", "--platforms", "aarch64-linux", "--out", str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    written = sorted(Path(line) for line in out.splitlines())
    assert written == [tmp_path / "fmi3" / "TMPJumper.fmu", tmp_path / "fmi3" / "TMPSpringDamper.fmu"]
    assert not (tmp_path / "fmi2").exists()  # no FMU without a binary
    for fmu in written:
        with zipfile.ZipFile(fmu) as z:
            binaries = [n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")]
        assert binaries == [f"binaries/aarch64-linux/{fmu.stem}.so"]
    lines = err.splitlines()
    assert any("FMI 2.0 has no platform name for aarch64-linux" in line and "not built" in line for line in lines)
    progress = [re.fullmatch(r"\[build +(\d+) s\] (.*)", line) for line in lines]
    assert all(progress), lines  # every line is a progress line with its elapsed seconds
    messages = [m.group(2) for m in progress if m]
    for model in ("TMPSpringDamper", "TMPJumper"):
        assert f"compiled {model} (FMI 3) for aarch64-linux" in messages
        assert f"wrote {tmp_path / 'fmi3' / model}.fmu" in messages
    seconds = [int(m.group(1)) for m in progress if m]
    assert seconds == sorted(seconds)  # one clock, counting up


def test_the_validation_counts_on_the_clock_it_is_given(native_fmus: dict[str, Path], tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    """``tmpjump all`` passes its start: the validation's progress lines count from there, and its
    summary gives the validation's own duration, said as such."""
    import time

    from tmpjump.harness.report import run_validation

    origin = time.time() - 1000.0  # as if the command had started 1000 s ago
    summary = run_validation([native_fmus["fmi2/TMPSpringDamper"]], tmp_path / "v", quick=True, cosim=False,
                             clock_origin=origin)
    lines = capsys.readouterr().err.splitlines()
    counted = [int(m.group(1)) for m in (re.match(r"\[validate +(\d+) s\]", line) for line in lines) if m]
    assert counted and all(1000 <= s < 1000 + summary.seconds + 2 for s in counted), lines
    assert summary.seconds < 1000.0
    assert f"(validation took {summary.seconds:.0f} s)" in summary.text()
