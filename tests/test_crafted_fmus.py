"""Crafted FMU files: the harness and ``tmpjump validate`` refuse or fail them, never crash or obey them.

- zip slip: an entry named ``../x``, an absolute name or a symbolic link would be written outside
  the extraction folder by libcosim's unpacker; such FMUs are refused before anything extracts them;
- a pythonfmu FMU whose modelDescription.xml has another GUID than the FMU was built with fails
  validation (its binary refuses to instantiate);
- a validation stage that raises (e.g. a NaN start value deep inside python-control) fails that
  stage's checks with the exception's text instead of ending the whole run with a traceback.
"""

from __future__ import annotations

import re
import stat
import zipfile
from pathlib import Path

import pytest

from tmpjump.cli import main
from tmpjump.fmi.archive_safety import UnsafeFMUError, check_fmu_archive
from tmpjump.harness import report
from tmpjump.harness.fmus import HarnessError, inspect_fmu

WRONG_GUID = "{12345678-1234-1234-1234-123456789abc}"


def _zip(path: Path, names: list[str], link: str | None = None) -> Path:
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("modelDescription.xml", "<fmiModelDescription/>")
        for name in names:
            archive.writestr(zipfile.ZipInfo(name), b"x")
        if link is not None:
            info = zipfile.ZipInfo(link)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            archive.writestr(info, "/etc/passwd")
    return path


def _rewrite(src: Path, dst: Path, name: str, edit) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, edit(data) if item.filename == name else data)
    return dst


@pytest.mark.parametrize("name, problem", [
    ("../../../x", "has a '..' component"),
    ("resources/../../x", "has a '..' component"),
    ("resources\\..\\..\\x", "has a '..' component"),
    ("/tmp/x", "is an absolute path"),
    ("\\windows\\x", "is an absolute path"),
    ("C:/x", "is an absolute path"),
])
def test_entries_outside_the_folder_are_refused(tmp_path: Path, name: str, problem: str) -> None:
    fmu = _zip(tmp_path / "evil.fmu", ["resources/ok.txt", name])
    with pytest.raises(UnsafeFMUError) as err:
        check_fmu_archive(fmu)
    assert f"its entry {name!r} {problem}" in str(err.value) and "\n" not in str(err.value)


def test_symbolic_links_and_non_zips_are_refused(tmp_path: Path) -> None:
    with pytest.raises(UnsafeFMUError, match="'resources/link' is a symbolic link"):
        check_fmu_archive(_zip(tmp_path / "link.fmu", ["resources/ok.txt"], link="resources/link"))
    (tmp_path / "text.fmu").write_text("not a zip")
    with pytest.raises(UnsafeFMUError, match="not a readable zip archive"):
        check_fmu_archive(tmp_path / "text.fmu")
    # names that merely contain dots are fine
    check_fmu_archive(_zip(tmp_path / "fine.fmu", ["resources/a..b.txt", "resources/.hidden", "binaries/x/y.so"]))


def test_validate_refuses_a_zip_slip_fmu_before_extracting_it(tmp_path: Path, capsys) -> None:
    target = tmp_path / "outside" / "written.txt"
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    fmu = _zip(work / "evil.fmu", ["../../outside/written.txt"])
    assert main(["validate", "--fmu", str(fmu), "--out", str(tmp_path / "report"), "--quick"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "'../../outside/written.txt' has a '..' component" in err
    assert not target.exists()
    with pytest.raises(HarnessError, match="refused"):  # the harness's own entry point refuses it too
        inspect_fmu(fmu)


def test_validate_fails_a_pythonfmu_fmu_with_a_wrong_guid(python_fmus, tmp_path: Path) -> None:
    def wrong_guid(xml: bytes) -> bytes:
        text, n = re.subn(r'guid="\{[^}]*\}"', f'guid="{WRONG_GUID}"', xml.decode(), count=1)
        assert n == 1
        return text.encode()

    (tmp_path / "wrong_guid").mkdir()
    fmu = _rewrite(python_fmus["TMPSpringDamper"], tmp_path / "wrong_guid" / "TMPSpringDamper.fmu",
                   "modelDescription.xml", wrong_guid)
    summary = report.run_validation([fmu], tmp_path / "report", quick=True, cosim=False)
    assert summary.failed > 0
    details = " ".join(c.detail for s in summary.sections for c in s.checks if not c.passed)
    assert "Failed to instantiate" in details


def test_a_validation_stage_that_raises_fails_its_checks(python_fmus, monkeypatch, tmp_path: Path) -> None:
    """The class of the NaN-start-value IndexError from control.forced_response: any exception."""
    def broken(info, quick=False):
        raise IndexError("index -1 is out of bounds for axis 0 with size 0")

    monkeypatch.setattr(report.static, "static_checks", lambda info: [])
    monkeypatch.setattr(report.reference, "validate_reference", lambda info: ([], []))
    monkeypatch.setattr(report.linear, "validate_linear", broken)
    info = inspect_fmu(python_fmus["TMPJumper"])
    try:
        section = report.validate_one(info, tmp_path, quick=True)
    finally:
        info.cleanup()
    [row] = section.checks
    assert not row.passed and row.group == "linear"
    assert "the linear checks stopped: IndexError: index -1 is out of bounds" in row.detail
