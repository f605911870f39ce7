"""Every command's outputs: paths checked before the work starts, a reader that leaves early, umask.

For each command and each of its file outputs: an unsupported figure format, a path that is a
folder (or a file where a folder is wanted), and a folder where nothing can be created (a full
disk or a read-only folder) must end the command with one ``error:`` line and exit status 2
before the work starts. These run in-process, with the command's work replaced by a function that
fails the test if it is called. A reader that closes the pipe early (``tmpjump jump | head -1``)
must end the command quietly (exit 0 or 141, nothing on stderr); those run as real processes,
since the command redirects the process's stdout when its reader has gone.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tmpjump.cli import main

EXIT_QUIET = (0, 141)  # 141 = 128 + SIGPIPE, what shells report for a tool whose reader left


# -- places that cannot be written ------------------------------------------------------------------
def _cannot_create_in(folder: Path) -> bool:
    try:
        (folder / ".tmpjump-probe").touch()
    except OSError:
        return True
    (folder / ".tmpjump-probe").unlink()
    return False


@pytest.fixture
def read_only_folder(tmp_path: Path) -> Any:
    """A folder in which no file can be created, standing in for a full disk.

    chmod 555 does not stop root (who runs CI here); then a folder of a read-only system
    filesystem is used, if this machine has one."""
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        if _cannot_create_in(folder):
            yield folder
            return
        for candidate in (Path("/sys"), Path("/proc")):
            if candidate.is_dir() and _cannot_create_in(candidate):
                yield candidate
                return
        pytest.skip("no folder on this machine refuses new files to this user")
    finally:
        folder.chmod(0o755)


@pytest.fixture
def places(tmp_path: Path, read_only_folder: Path) -> dict[str, str]:
    """{dir}: an existing folder ({ssp_dir} one named like an SSP archive); {file}: an existing file;
    {ro}: a folder nothing can be created in."""
    (tmp_path / "a-folder").mkdir()
    (tmp_path / "a-folder.ssp").mkdir()
    (tmp_path / "a-file.txt").write_text("not a folder\n")
    return {"dir": str(tmp_path / "a-folder"), "file": str(tmp_path / "a-file.txt"), "ro": str(read_only_folder),
            "ssp_dir": str(tmp_path / "a-folder.ssp")}


def _forbid(monkeypatch: pytest.MonkeyPatch, target: str) -> None:
    def work_started(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError(f"{target} ran although an output path is unusable")

    monkeypatch.setattr(target, work_started)


# (command line, what the message must say, the work that must not start)
JUMP = "tmpjump.commands.jump.release_jump"
CURVE = "tmpjump.commands.curve.force"
SWEEP = "tmpjump.commands.sweep.run_study"
OPT_LINEAR = "tmpjump.studies.optimize_linear.optimise_reading"
OPT_JUMP = "tmpjump.studies.optimize_jump.maximise"
CALIBRATE = "tmpjump.commands.calibrate.calibrate"
REPORT = "tmpjump.report.paper_report.write_paper_report"
BUILD = "tmpjump.commands.build.build_fmus"
VALIDATE = "tmpjump.harness.report.run_validation"
CYCLE = "tmpjump.commands.cycle.analyse_from_args"
LINEARIZE_FMU = "tmpjump.harness.fmu_linearize.linearization"
SSP = "tmpjump.fmi.native_fmus.build_fmu"

BAD_OUTPUTS = [
    ("jump --plot out.xyz", "unsupported figure format .xyz", JUMP),
    ("jump --plot out", "unsupported figure format (no extension)", JUMP),
    ("jump --plot {dir}", "is a folder", JUMP),
    ("jump --plot {ro}/jump.png", "cannot write", JUMP),
    ("jump --plot {file}/jump.png", "is a file, not a folder", JUMP),
    ("curve --plot curve.docx", "unsupported figure format .docx", CURVE),
    ("curve --plot {dir}", "is a folder", CURVE),
    ("curve --plot {ro}/curve.png", "cannot write", CURVE),
    ("sweep --param alpha --values 30,40 --csv {dir}", "is a folder", SWEEP),
    ("sweep --param alpha --values 30,40 --csv {ro}/a.csv", "cannot write", SWEEP),
    ("sweep --param alpha --values 30,40 --plot-dir {file}", "is a file, not a folder", SWEEP),
    ("sweep --param alpha --values 30,40 --plot-dir {ro}/figs", "cannot write", SWEEP),
    ("sweep --param alpha --values 30,40 --checkpoint {dir}", "is a folder", SWEEP),
    ("sweep --param alpha --values 30,40 --checkpoint {ro}/sweep.ckpt", "cannot write", SWEEP),
    ("optimize linear-equivalent --out {dir}", "is a folder", OPT_LINEAR),
    ("optimize linear-equivalent --out {ro}/opt.json", "cannot write", OPT_LINEAR),
    ("optimize jump --out {dir}", "is a folder", OPT_JUMP),
    ("optimize jump --out {ro}/opt.json", "cannot write", OPT_JUMP),
    ("calibrate --target analytical --out {dir}", "is a folder", CALIBRATE),
    ("calibrate --target analytical --out {ro}/fit.json", "cannot write", CALIBRATE),
    ("report paper --out {file}", "is a file, not a folder", REPORT),
    ("report paper --out {ro}/paper", "cannot write", REPORT),
    ("build --out {file}", "is a file, not a folder", BUILD),
    ("build --out {ro}/fmus", "cannot write", BUILD),
    ("validate --out {file}", "is a file, not a folder", VALIDATE),
    ("validate --out {ro}/validation", "cannot write", VALIDATE),
    ("cycle --csv cycles.csv --plot cycles.txt", "unsupported figure format .txt", CYCLE),
    ("cycle --csv cycles.csv --plot {ro}/cycles.png", "cannot write", CYCLE),
    ("ssp --out {ssp_dir}", "is a folder", SSP),
    ("ssp --out {ro}/system.ssp", "cannot write", SSP),
    ("linearize --fmu model.fmu --bode bode.txt", "unsupported figure format .txt", LINEARIZE_FMU),
    ("linearize --fmu model.fmu --bode {ro}/bode.png", "cannot write", LINEARIZE_FMU),
    ("all --reports {file}", "is a file, not a folder", BUILD),
    ("all --reports {ro}/reports", "cannot write", BUILD),
]


@pytest.mark.parametrize("command, says, work", BAD_OUTPUTS, ids=[c for c, _, _ in BAD_OUTPUTS])
def test_unusable_output_path_is_one_line_before_the_work(command: str, says: str, work: str,
                                                          places: dict[str, str], monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str],
                                                          tmp_path: Path) -> None:
    monkeypatch.chdir(tmp_path)
    _forbid(monkeypatch, work)
    status = main(command.format(**places).split())
    out, err = capsys.readouterr()
    assert status == 2
    assert out == ""
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert says in err, err
    assert not any(p.name.startswith(".tmpjump") for p in tmp_path.rglob("*")), "a probe file was left behind"


def test_unsupported_format_names_the_supported_ones(capsys: pytest.CaptureFixture[str],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    _forbid(monkeypatch, JUMP)
    assert main(["jump", "--plot", "out.xyz"]) == 2
    err = capsys.readouterr().err
    assert ".png" in err and ".pdf" in err and ".svg" in err


def test_jump_plot_says_what_it_wrote(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    figure = tmp_path / "figures" / "jump.png"
    assert main(["jump", "--rtol", "1e-6", "--atol", "1e-9", "--plot", str(figure)]) == 0
    assert f"wrote {figure}" in capsys.readouterr().out
    assert figure.stat().st_size > 1000


# -- permissions ------------------------------------------------------------------------------------
def test_sweep_outputs_get_the_permissions_of_the_umask(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--csv and --plot-dir files follow the umask (not rw------- whatever it is)."""
    old = os.umask(0o027)
    try:
        status = main(["sweep", "--param", "alpha", "--values", "40,50", "--serial", "--no-progress", "--rtol", "1e-6",
                       "--csv", str(tmp_path / "alpha.csv"), "--plot-dir", str(tmp_path / "figs")])
    finally:
        os.umask(old)
    assert status == 0, capsys.readouterr().err
    written = [tmp_path / "alpha.csv", *sorted((tmp_path / "figs").iterdir())]
    assert len(written) >= 2
    for path in written:
        assert stat.S_IMODE(path.stat().st_mode) == 0o640, path


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_json_output_gets_the_permissions_of_the_umask(umask: int, mode: int, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "opt.json"
    old = os.umask(umask)
    try:
        status = main(["optimize", "linear-equivalent", "--readings", "printed", "--points", "20",
                       "--max-evaluations", "20", "--json", "--out", str(out)])
    finally:
        os.umask(old)
    assert status == 0, capsys.readouterr().err
    assert stat.S_IMODE(out.stat().st_mode) == mode


def test_rewriting_a_file_keeps_its_permissions(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fit.json"
    out.write_text("{}\n")
    out.chmod(0o640)
    assert main(["optimize", "linear-equivalent", "--readings", "printed", "--points", "20",
                 "--max-evaluations", "20", "--json", "--out", str(out)]) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o640
    assert out.read_text() != "{}\n"


# -- a reader that leaves early ---------------------------------------------------------------------
# Real runs of the quick commands (looser tolerances: only the output matters here), the help of
# the long ones (minutes of work; their output goes through the same console script).
PIPED = [
    ["jump", "--rtol", "1e-6", "--atol", "1e-9"],
    ["curve", "--points", "401"],
    ["linearize"],
    ["sweep", "--param", "alpha", "--values", "30:70:20", "--serial", "--no-progress", "--rtol", "1e-6"],
    ["optimize", "linear-equivalent", "--readings", "printed", "--points", "20", "--max-evaluations", "20"],
] + [[command, "--help"] for command in ("all", "report", "build", "validate", "calibrate", "optimize", "ssp",
                                         "cycle", "crease-stiffness")] + [
    ["optimize", "jump", "--help"], ["--help"]]

# One child process runs every command of PIPED as the console script does (run_console), each
# with stdout a fresh pipe whose read end is already closed (as in `tmpjump jump | head -1` when
# head has exited) and stderr a file of its own; it prints each command's status and stderr.
CHILD = r"""
import json, os, sys, tempfile
from tmpjump.cli import run_console

report = os.fdopen(os.dup(1), "w")
for args in json.loads(sys.argv[1]):
    read_end, write_end = os.pipe()
    os.close(read_end)
    os.dup2(write_end, 1)
    os.close(write_end)
    err = tempfile.TemporaryFile()
    os.dup2(err.fileno(), 2)
    sys.stdout = os.fdopen(os.dup(1), "w")
    sys.stderr = os.fdopen(os.dup(2), "w")
    status = run_console(args)
    sys.stderr.flush()
    err.seek(0)
    report.write(json.dumps([args, status, err.read().decode()]) + "\n")
    report.flush()
os._exit(0)
"""


def test_a_reader_that_leaves_early_ends_every_command_quietly() -> None:
    import json

    done = subprocess.run([sys.executable, "-c", CHILD, json.dumps(PIPED)], capture_output=True, text=True,
                          timeout=600, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, done.stderr
    results = [json.loads(line) for line in done.stdout.splitlines()]
    assert [r[0] for r in results] == PIPED, done.stderr
    for args, status, err in results:
        assert status in EXIT_QUIET, (args, status, err)
        assert err == "", (args, err)


def test_head_reads_the_first_lines_and_the_command_ends_quietly() -> None:
    """Through a shell: ``tmpjump sweep ... | head -3``."""
    command = (f"{sys.executable} -c 'from tmpjump.cli import entry_point; entry_point()' sweep --param alpha "
               "--values 30:70:10 --serial --no-progress --rtol 1e-6 | head -3; echo \"status ${PIPESTATUS[0]}\" >&2")
    done = subprocess.run(["bash", "-c", command], capture_output=True, text=True, timeout=300)
    assert done.stdout.splitlines()[0].startswith("| # | alpha")
    assert len(done.stdout.splitlines()) == 3
    assert done.stderr.strip() in ("status 0", "status 141"), done.stderr
