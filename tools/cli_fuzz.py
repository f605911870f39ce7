"""Long-run bad-input fuzzing of the ``tmpjump`` command line: tracebacks, hangs, silent wrong results.

Every run is one ``tmpjump`` command line with one extreme or malformed value (a design flag at 0,
-1, 5e-324, 1e308, NaN, inf, ...; a size such as ``--points 10**12``; a sweep spec such as
``30:70:1e-9``; a malformed calibration CSV; a FIFO, ``/dev/zero``, a folder or an oversized
file as any input file; an FMU whose modelDescription is not one; a horizon such as
``linearize --fmu X --at-time 1e300``; a flag that does not apply to the command it is given
to). The command runs in-process in a worker child (``tmpjump.cli.main``: no interpreter start
per run), with its stdout and stderr captured, an address-space limit (a huge allocation is a
MemoryError, not a swap storm) and a per-run time limit enforced by the parent (a hang kills and replaces the worker). Each run is classified:

- ``ok``: exit 0, no non-finite number in the output;
- ``clean-error``: a non-zero exit with exactly one stderr line starting with ``error:``;
- ``noisy-error``: a non-zero exit with more on stderr than that one line (e.g. RuntimeWarnings);
- ``traceback``: an exception escaped ``main`` (what the console script prints as a traceback);
- ``silent-wrong``: exit 0 but ``nan`` or ``inf`` in the output (outside rows marked failed);
- ``hang``: no answer within ``--timeout`` seconds;
- ``crash``: the worker process died (a signal).

Usage::

    python tools/cli_fuzz.py [--timeout 60] [--jobs 2] [--commands curve,jump,...] [--stride K]
                             [--limit N] [--json build/cli_fuzz.json] [--fmu build/fmus/fmi2/TMPJumper.fmu]

(``--fmu``: a Model Exchange FMU for the horizon runs of ``linearize --fmu``; without one that
exists they are left out.)

It prints the counts per class and per command and every run that is not ok or clean-error.
The short, deterministic version of this matrix is ``tests/test_cli_bad_input.py``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import re
import select
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

MEMORY_LIMIT_BYTES = 6 * 2**30
"""Address-space limit of a worker: a request for terabytes fails at once as a MemoryError."""

EXTREME_FLOATS = ("0", "-1", "5e-324", "1e-320", "1e-100", "1e-9", "1e9", "1e100", "1e300", "1e308",
                  "nan", "inf", "-inf")
EXTREME_INTS = ("0", "-1", "1000", "1000000000", "99999999999999999999")

DESIGN_FLOATS = ("--alpha-deg", "--c-mm", "--d-mm", "--l-mm", "--m-mm", "--kM-hat", "--kS-hat", "--theta-M0-deg",
                 "--theta-1-deg", "--theta-2-deg", "--main-fold-coefficient")
EXPERIMENT_FLOATS = ("--eta", "--m1-g", "--m2-g", "--compression-mm", "--folding-ratio", "--g")

# The command each design/experiment value is tried in: small, fast settings of every command.
COMMANDS: dict[str, list[str]] = {
    "curve": ["curve", "--points", "21"],
    "jump": ["jump"],
    "linearize": ["linearize"],
    "sweep": ["sweep", "--param", "alpha", "--values", "40,50", "--serial", "--no-progress"],
    "optimize": ["optimize", "jump", "--popsize", "2", "--maxiter", "1", "--serial", "--no-progress"],
    "calibrate": ["calibrate", "--csv", "{curve}", "--fit", "kM_hat", "--max-evaluations", "20"],
}
GOOD_CURVE = "u_mm,F_N\n10,0.9\n30,2.3\n50,3.0\n70,3.5\n90,4.1\n110,4.7\n"
"""A plausible measured force curve (the nonlinear prototype's shape) for the calibrate runs."""
EXPERIMENT_COMMANDS = ("jump", "linearize", "sweep", "optimize", "calibrate")
OTHER_COMMANDS = ("cycle", "validate", "crosscheck", "ssp", "crease-stiffness")
"""Commands tried only with the input-file, horizon and flag runs."""
OVERSIZED_BYTES = 2100 * 2**20
"""A sparse file larger than every input bound (256 MiB for text, 2 GiB for an FMU or SSP archive); no disk used."""


def size_runs() -> list[tuple[str, list[str]]]:
    """Sizes, counts, tolerances and specs outside what a run can do."""
    runs: list[tuple[str, list[str]]] = []
    for v in ("0", "1", "-5", "10000000", "1000000000000"):
        runs.append(("curve", ["curve", "--points", v]))
    sweep = ["sweep", "--serial", "--no-progress"]
    for spec in ("30:70:1e-9", "30:70:0", "70:30:5", "30:70:-5", "nan:70:5", "30:inf:5", "1e308:1e308:1",
                 "30:70", "a,b", "", ",", "30:70:5:1", "1e-320:1e-310:1e-320"):
        runs.append(("sweep", [*sweep, "--param", "alpha", "--values", spec]))
        runs.append(("sweep", [*sweep, "--param", "N", "--values", spec]))
    for spec in ("30:70:20",):
        for flag in ("--c-mm", "--d-mm", "--kM-hat"):
            runs.append(("sweep", [*sweep, "--param", "alpha", "--values", spec, flag, "1e308"]))
    for v in ("0", "-1", "1000000000000"):
        runs.append(("sweep", [*sweep, "--samples", v]))
    for v in ("-1", "1180591620717411303424"):
        runs.append(("sweep", [*sweep, "--samples", "3", "--seed", v]))
    for v in ("0", "-1", "1000000000"):
        runs.append(("sweep", ["sweep", "--param", "alpha", "--values", "40,50", "--no-progress", "--workers", v]))
    for v in ("0", "1000000000000"):
        runs.append(("sweep", [*sweep, "--param", "alpha", "--values", "40,50", "--chunk-size", v]))
    for flag in ("--rtol", "--atol"):
        for v in ("0", "-1", "1e-320", "1e300", "nan"):
            runs.append(("sweep", [*sweep, "--param", "alpha", "--values", "40,50", flag, v]))
            runs.append(("jump", ["jump", flag, v]))
    opt = ["optimize", "jump", "--serial", "--no-progress"]
    for flag in ("--popsize", "--maxiter"):
        for v in ("0", "-1", "1000000000000"):
            runs.append(("optimize", [*opt, "--popsize", "2", "--maxiter", "1", flag, v]))
    for v in ("-1", "1180591620717411303424"):
        runs.append(("optimize", [*opt, "--popsize", "2", "--maxiter", "1", "--seed", v]))
    for v in ("0", "-1", "1000000000000"):
        runs.append(("optimize", ["optimize", "linear-equivalent", "--max-evaluations", v]))
        runs.append(("optimize", ["optimize", "linear-equivalent", "--points", v]))
        runs.append(("calibrate", ["calibrate", "--target", "analytical", "--max-evaluations", v]))
    for v in ("0", "-1", "nan", "1e308"):
        runs.append(("linearize", ["linearize", "--mode", "flight", "--at-time", v]))
    return runs


def csv_runs(folder: Path) -> list[tuple[str, list[str]]]:
    """Malformed calibration CSV files."""
    files = {
        "huge_field.csv": "u_mm,F_N\n" + "1" * 200_000 + ",2\n",
        "empty.csv": "",
        "header_only.csv": "u_mm,F_N\n",
        "text.csv": "u_mm,F_N\nten,two\n",
        "nan.csv": "u_mm,F_N\nnan,1\n10,inf\n",
        "negative_sd.csv": "u_mm,F_N,F_sd_N\n10,1,-1\n20,2,0\n",
        "huge_values.csv": "u_mm,F_N\n1e308,1e308\n20,2\n",
        "binary.csv": "\x00\x01\x02\xff",
    }
    runs = []
    for name, text in files.items():
        path = folder / name
        path.write_bytes(text.encode("latin-1"))
        runs.append(("calibrate", ["calibrate", "--csv", str(path), "--fit", "kM_hat", "--max-evaluations", "20"]))
    return runs


def _input_flags() -> list[tuple[str, list[str], str]]:
    """(command, the command line before the file, what the file is: csv or fmu) of every input flag."""
    return [("cycle", ["cycle", "--csv"], "csv"),
            ("calibrate", ["calibrate", "--fit", "kM_hat", "--max-evaluations", "20", "--csv"], "csv"),
            ("jump", ["jump", "--eta-from"], "csv"),
            ("crosscheck", ["crosscheck", "verify", "--case", "TMPJumper"], "csv"),
            ("linearize", ["linearize", "--fmu"], "fmu"),
            ("validate", ["validate", "--quick", "--no-cosim", "--fmu"], "fmu")]


def _fmu_with(folder: Path, name: str, entries: dict[str, str]) -> Path:
    import zipfile

    path = folder / f"{name}.fmu"
    with zipfile.ZipFile(path, "w") as archive:
        for entry, text in entries.items():
            archive.writestr(entry, text)
    return path


def input_file_runs(folder: Path) -> list[tuple[str, list[str]]]:
    """Every input flag given a FIFO, a device, a folder, an oversized (sparse) file, a missing
    file; the FMU flags also archives whose modelDescription is not one."""
    special = folder / "special"
    special.mkdir(exist_ok=True)
    fifo = special / "fifo.csv"
    if not fifo.exists():
        os.mkfifo(fifo)
    oversized = special / "oversized.csv"
    with open(oversized, "wb") as handle:
        handle.truncate(OVERSIZED_BYTES)
    files = [str(fifo), "/dev/zero", str(special), str(oversized), str(special / "missing.csv")]
    fmus = [_fmu_with(special, "wrong_root", {"modelDescription.xml": '<?xml version="1.0"?><html fmiVersion="2.0"/>'}),
            _fmu_with(special, "no_version", {"modelDescription.xml": "<fmiModelDescription modelName='x'/>"}),
            _fmu_with(special, "not_xml", {"modelDescription.xml": "hello <"}),
            _fmu_with(special, "no_description", {"readme.txt": "x"})]
    not_zip = special / "not_zip.fmu"
    not_zip.write_text("not a zip archive\n")
    runs = []
    for command, prefix, kind in _input_flags():
        for path in files + ([*map(str, fmus), str(not_zip)] if kind == "fmu" else []):
            runs.append((command, [*prefix, path]))
    return runs


def horizon_runs(fmu: Path | None) -> list[tuple[str, list[str]]]:
    """Simulated horizons without bound: the operating time of linearize --fmu, the SSP's step."""
    runs = []
    if fmu is not None and fmu.is_file():
        for t in ("1e300", "1e9", "inf", "nan", "-1", "1e-320"):
            runs.append(("linearize", ["linearize", "--fmu", str(fmu), "--at-time", t]))
    for step in ("1e-320", "5e-324", "0", "-1", "nan", "inf", "1e-9", "1"):
        runs.append(("ssp", ["ssp", "--step", step]))
    return runs


def applicability_runs() -> list[tuple[str, list[str]]]:
    """Flags given where they do not apply, or with bad values where they are not used."""
    runs: list[tuple[str, list[str]]] = []
    for flag in ("--eta", "--g", "--m1-g", "--m2-g", "--liftoff"):
        runs.append(("curve", ["curve", "--points", "21", flag, "nan" if flag != "--liftoff" else "spring-only"]))
    for flag, value in (("--noise-mm", "0.1"), ("--noise-mm", "nan"), ("--u-unit", "mm"), ("--F-unit", "N"),
                        ("--flip-sign", None), ("--preload", "keep")):
        runs.append(("jump", ["jump", flag, *([value] if value else [])]))
        runs.append(("calibrate", ["calibrate", "--target", "experimental", "--max-evaluations", "1", flag,
                                   *([value] if value else [])]))
    for flag, value in (("--g", "nan"), ("--g", "-1"), ("--liftoff", "spring-only"), ("--threads", "1000000000000"),
                        ("--threads", "0")):
        runs.append(("calibrate", ["calibrate", "--target", "experimental", "--max-evaluations", "1", flag, value]))
    # --threads where the NumPy engine runs (the default engine, auto, is the C one where its library loads)
    runs.append(("calibrate", ["calibrate", "--target", "experimental", "--max-evaluations", "1", "--engine", "numpy",
                               "--threads", "2"]))
    sweep = ["sweep", "--param", "alpha", "--values", "40,50", "--serial", "--no-progress"]
    for flag, value in (("--seed", "1000000000000"), ("--seed", "3"), ("--threads", "1000000000000")):
        runs.append(("sweep", [*sweep, flag, value]))
    runs.append(("sweep", [*sweep, "--engine", "numpy", "--threads", "2"]))
    for values in (("--length-mm", "1e-320"), ("--force-N", "1e300", "--lever-mm", "1e300")):
        base = {"--force-N": "0.0176", "--lever-mm": "30", "--theta-deg": "60", "--length-mm": "60"}
        base.update(dict(zip(values[::2], values[1::2])))
        runs.append(("crease-stiffness", ["crease-stiffness", *[x for kv in base.items() for x in kv]]))
    return runs


def matrix(folder: Path, commands: set[str], fmu: Path | None = None) -> list[tuple[str, list[str]]]:
    """Every run, in a fixed order."""
    runs: list[tuple[str, list[str]]] = []
    curve = folder / "curve.csv"
    curve.write_text(GOOD_CURVE)
    for command, template in COMMANDS.items():
        base = [a.replace("{curve}", str(curve)) for a in template]
        flags = DESIGN_FLOATS + (EXPERIMENT_FLOATS if command in EXPERIMENT_COMMANDS else ("--compression-mm",))
        for flag in flags:
            for value in EXTREME_FLOATS:
                runs.append((command, [*base, flag, value]))
        for value in EXTREME_INTS:
            runs.append((command, [*base, "--N", value]))
    runs += size_runs() + csv_runs(folder) + input_file_runs(folder) + horizon_runs(fmu) + applicability_runs()
    return [r for r in runs if r[0] in commands]


# -- the worker: runs command lines in-process -----------------------------------------------------
def worker() -> None:
    """Read one JSON argv per line on stdin; answer one JSON result per line on the real stdout."""
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))
    os.setpgrp()  # the parent kills the whole group (with any dask workers) on a hang
    from tmpjump.cli import main

    answer = os.fdopen(os.dup(1), "w")
    for line in sys.stdin:
        argv = json.loads(line)
        out, err = io.StringIO(), io.StringIO()
        result: dict = {"argv": argv}
        start = time.time()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                result["status"] = main(argv)
            except SystemExit as exc:
                result["status"] = exc.code if isinstance(exc.code, int) else 1
            except BaseException as exc:  # noqa: BLE001 - what escapes main is the finding
                result["status"] = 1
                result["exception"] = f"{type(exc).__name__}: {exc}"[:300]
                err.write(traceback.format_exc())
        result["seconds"] = time.time() - start
        result["stdout"], result["stderr"] = out.getvalue()[-4000:], err.getvalue()[-4000:]
        answer.write(json.dumps(result) + "\n")
        answer.flush()


class Worker:
    """One worker child; restarted after a hang or a crash."""

    def __init__(self) -> None:
        self.process = subprocess.Popen([sys.executable, __file__, "--worker"], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)

    def run(self, argv: list[str], timeout: float) -> dict:
        assert self.process.stdin and self.process.stdout
        self.process.stdin.write(json.dumps(argv) + "\n")
        self.process.stdin.flush()
        ready, _, _ = select.select([self.process.stdout], [], [], timeout)
        if not ready:
            self.kill()
            return {"argv": argv, "kind": "hang", "seconds": timeout}
        line = self.process.stdout.readline()
        if not line:
            code = self.process.wait()
            self.kill()
            return {"argv": argv, "kind": "crash", "status": code}
        return json.loads(line)

    def kill(self) -> None:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.process.pid, signal.SIGKILL)
        with contextlib.suppress(Exception):
            self.process.kill()
        self.process.wait()
        self.__init__()

    def close(self) -> None:
        with contextlib.suppress(Exception):
            assert self.process.stdin
            self.process.stdin.close()
            self.process.wait(timeout=10)
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.process.pid, signal.SIGKILL)


_NON_FINITE = re.compile(r"(?<![\w.])-?(nan|inf|infinity)(?![\w])", re.IGNORECASE)


def _unexplained(stdout: str) -> list[str]:
    """The output lines that would carry an unexplained NaN: not a table row whose last cell (the
    error column of a study) gives the reason, not a line that says a design failed."""
    out = []
    for line in stdout.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.lstrip().startswith("|") else []
        if (cells and _NON_FINITE.search(" ".join(cells[:-1])) and cells[-1] and not _NON_FINITE.fullmatch(cells[-1])) \
                or "failed" in line:
            continue
        out.append(line)
    return out


def classify(result: dict) -> str:
    """The class of one run (see the module docstring)."""
    if "kind" in result:
        return result["kind"]
    if "exception" in result or "Traceback (most recent call last)" in result["stderr"]:
        return "traceback"
    if result["status"] == 0:
        return "silent-wrong" if any(_NON_FINITE.search(l) for l in _unexplained(result["stdout"])) else "ok"
    err = [l for l in result["stderr"].splitlines() if l.strip()]
    return "clean-error" if len(err) == 1 and err[0].startswith("error:") else "noisy-error"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds per run before it is a hang")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--commands", default=",".join((*COMMANDS, *OTHER_COMMANDS)), help="comma-separated subset")
    parser.add_argument("--fmu", type=Path, default=Path("build/fmus/fmi2/TMPJumper.fmu"),
                        help="a Model Exchange FMU for the linearize --fmu horizon runs")
    parser.add_argument("--limit", type=int, default=None, help="only the first N runs")
    parser.add_argument("--stride", type=int, default=1, help="only every STRIDE-th run (a spread-out subset)")
    parser.add_argument("--json", type=Path, default=None, help="write every result here")
    args = parser.parse_args(argv)
    if args.worker:
        worker()
        return 0
    from concurrent.futures import ThreadPoolExecutor
    from queue import Queue

    with tempfile.TemporaryDirectory(prefix="tmpjump-cli-fuzz-") as tmp:
        runs = matrix(Path(tmp), set(args.commands.split(",")), args.fmu)[:: max(1, args.stride)][: args.limit]
        log = open(args.json.with_suffix(".jsonl"), "w") if args.json else None  # noqa: SIM115 - progress
        pool: Queue = Queue()
        workers = [Worker() for _ in range(max(1, args.jobs))]
        for w in workers:
            pool.put(w)

        def one(run: tuple[str, list[str]]) -> dict:
            w = pool.get()
            try:
                result = w.run(run[1], args.timeout)
            finally:
                pool.put(w)
            result["command"], result["class"] = run[0], classify(result)
            if log is not None:
                log.write(json.dumps({k: result.get(k) for k in ("class", "command", "argv", "seconds")}) + "\n")
                log.flush()
            return result

        start = time.time()
        with ThreadPoolExecutor(max_workers=len(workers)) as executor:
            results = list(executor.map(one, runs))
        for w in workers:
            w.close()
        if log is not None:
            log.close()
    counts = Counter(r["class"] for r in results)
    by_command = Counter((r["command"], r["class"]) for r in results)
    print(f"{len(results)} runs in {time.time() - start:.0f} s: " +
          ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    for command in (*COMMANDS, *OTHER_COMMANDS):
        row = {k: v for (c, k), v in by_command.items() if c == command}
        if row:
            print(f"  {command:10s} " + ", ".join(f"{k} {v}" for k, v in sorted(row.items())))
    for r in results:
        if r["class"] not in ("ok", "clean-error"):
            what = r.get("exception") or (r.get("stderr") or "").strip().splitlines()[-1:] or r.get("stdout", "")[-200:]
            print(f"{r['class']:12s} tmpjump {' '.join(r['argv'])}  ->  {str(what)[:200]}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=1))
    bad = sum(v for k, v in counts.items() if k not in ("ok", "clean-error"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
