"""Fuzz the native FMUs: random FMI call sequences and random values, each FMU in a child process.

The child is ``tools/fuzz/fmu_fuzz_host.c`` (a random importer in C, compiled here with gcc against
fmpy's FMI headers). It reports every call that answered OK with a NaN or inf value and every FMU
state whose two serializations differ; this script adds what only a parent can see: crashes (the
child dies from a signal, or AddressSanitizer/UBSan report an error) and hangs (no new sequence
within ``--hang-timeout`` seconds). After a crash or a hang the run goes on with the next sequence,
so one run counts them all; each is reported with its sequence number, which replays it alone
(``--first N --sequences 1``).

Two builds of every FMU binary:

* ``plain``: the binary inside the FMU, as an importer loads it;
* ``sanitized``: the FMU's own ``sources/`` compiled with ``-fsanitize=address,undefined``
  (no recovery: the first finding ends the child and counts as a crash), driven by a host
  compiled the same way.

Short deterministic runs are part of the tests (``tests/test_native_fuzz.py``); long runs::

    tmpjump build --target native --out build/fmus
    python tools/fuzz_native_fmus.py --fmus build/fmus --sequences 2000 --calls 300 --seed 1

print one line per FMU and build and write the findings as JSON (``--json``).

Bit-flip mode (``--bitflip STRIDE``): each sequence brings an instance to a state (mostly a
plausible run: in flight, landed, at rest, after a fold limit; sometimes random calls), serializes
it and flips every STRIDE-th bit of the bytes, one flip at a time. Each flipped state must be
refused, leaving an FMU state it was to be deserialized into unchanged, or give a continuation
(a few steps, every Real after each) identical to that of the unflipped state. Every single-bit
flip of every state::

    python tools/fuzz_native_fmus.py --fmus build/fmus --bitflip 1 --sequences 20 --builds plain

With ``--redigest`` the host rewrites the state's trailing CRC-64 after each flip, as an attacker
with the sources would: the refusals are then those of the field and consistency checks alone (a
measurement, not a pass criterion: a flipped low bit of a velocity is a different valid state).
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

HOST_SOURCE = Path(__file__).resolve().parent / "fuzz" / "fmu_fuzz_host.c"
SANITIZE_FLAGS = ("-fsanitize=address,undefined", "-fno-sanitize-recover=undefined", "-fno-omit-frame-pointer")
# A finding of either sanitizer ends the child with these codes (and a report on stderr).
SANITIZER_ENV = {"ASAN_OPTIONS": "exitcode=86:detect_leaks=1:abort_on_error=0",
                 "UBSAN_OPTIONS": "halt_on_error=1:exitcode=87:print_stacktrace=1"}
MODELS = ("TMPSpringDamper", "TMPJumper")


@dataclass
class FuzzReport:
    """What one run of the fuzzer found on one FMU binary.

    ``calls`` counts the FMI calls of the sequences that ran to their end (a crashed or hung
    sequence's calls are not reported by the child); ``crashes`` and ``hangs`` hold the
    sequence numbers with the child's exit status or the last lines of its stderr.
    """

    fmu: str
    build: str
    sequences: int = 0
    calls: int = 0
    statuses: dict[str, int] = field(default_factory=dict)
    nonfinite: list[str] = field(default_factory=list)
    nondeterministic: list[str] = field(default_factory=list)
    refused_valid: list[str] = field(default_factory=list)
    crashes: list[dict] = field(default_factory=list)
    hangs: list[int] = field(default_factory=list)
    flips: int = 0
    flips_refused: int = 0
    flips_accepted_same: int = 0
    flips_changed: list[str] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def clean(self) -> bool:
        """No crash, no hang, no NaN/inf under OK, deterministic state bytes that the FMU takes back."""
        return not (self.crashes or self.hangs or self.nonfinite or self.nondeterministic or self.refused_valid
                    or self.flips_changed)

    def line(self) -> str:
        return (f"{self.fmu:22s} {self.build:9s} sequences={self.sequences} calls={self.calls} "
                f"crashes={len(self.crashes)} hangs={len(self.hangs)} nonfinite_under_ok={len(self.nonfinite)} "
                f"nondeterministic_states={len(self.nondeterministic)} refused_own_states={len(self.refused_valid)} "
                + (f"flips={self.flips} refused={self.flips_refused} accepted_same={self.flips_accepted_same} "
                   f"accepted_changed={len(self.flips_changed)} " if self.flips else "")
                + " ".join(f"{k}={v}" for k, v in self.statuses.items()) + f" ({self.seconds:.1f} s)")


def _cc() -> str:
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise RuntimeError(f"the fuzzer needs a C compiler: {cc!r} is not on PATH")
    return cc


def fmi_headers() -> Path:
    """fmpy's copy of the FMI 2 and FMI 3 headers."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def build_host(work: Path, sanitize: bool) -> Path:
    """Compile the random importer (with the sanitizers for the sanitized build)."""
    out = work / ("fmu_fuzz_host_sanitized" if sanitize else "fmu_fuzz_host")
    flags = [*SANITIZE_FLAGS, "-O1"] if sanitize else ["-O2"]
    subprocess.run([_cc(), "-std=c99", "-g", *flags, "-Wall", "-Wextra", "-Werror", f"-I{fmi_headers()}",
                    "-o", str(out), str(HOST_SOURCE), "-ldl", "-lm"], check=True, capture_output=True, text=True)
    return out


def unpack(fmu: Path, work: Path) -> Path:
    """Extract an FMU (ours: no absolute or parent entries) into ``work/<fmi>-<name>``."""
    target = work / f"{fmu.parent.name}-{fmu.stem}"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(target)
    return target


def fmi_version(unzipped: Path) -> int:
    return 3 if 'fmiVersion="3.0"' in (unzipped / "modelDescription.xml").read_text() else 2


def plain_binary(unzipped: Path) -> Path:
    """The linux binary the FMU ships."""
    platform = "linux64" if fmi_version(unzipped) == 2 else "x86_64-linux"
    return next((unzipped / "binaries" / platform).glob("*.so"))


def _includes(source: Path, seen: set[Path] | None = None) -> set[Path]:
    """The local headers a C file includes, transitively (``#include "..."`` found beside it)."""
    seen = set() if seen is None else seen
    for line in source.read_text().splitlines():
        if line.startswith('#include "'):
            header = source.parent / line.split('"')[1]
            if header.is_file() and header not in seen:
                seen.add(header)
                _includes(header, seen)
    return seen


def sanitized_binary(unzipped: Path, work: Path) -> Path:
    """The FMU's ``sources/`` compiled as a shared library with ASan and UBSan.

    Object files are cached in ``work/objects`` by the content of the C file and of the headers
    it includes, so the physics and the glue that the four FMUs share are compiled once.
    """
    import hashlib

    objects_dir = work / "objects"
    objects_dir.mkdir(parents=True, exist_ok=True)
    objects = []
    for source in sorted((unzipped / "sources").glob("*.c")):
        digest = hashlib.sha256(source.read_bytes())
        for header in sorted(_includes(source), key=lambda h: h.name):
            digest.update(header.name.encode() + header.read_bytes())
        obj = objects_dir / f"{source.stem}-{digest.hexdigest()[:16]}.o"
        if not obj.is_file():
            subprocess.run([_cc(), "-std=c99", "-g", "-O1", *SANITIZE_FLAGS, "-fPIC", "-c", "-Wall", "-Wextra",
                            "-Werror", f"-I{unzipped / 'sources'}", "-o", str(obj), str(source)],
                           check=True, capture_output=True, text=True)
        objects.append(obj)
    out = work / f"{unzipped.name}-sanitized.so"
    subprocess.run([_cc(), *SANITIZE_FLAGS, "-shared", "-o", str(out), *map(str, objects), "-lm"],
                   check=True, capture_output=True, text=True)
    return out


def write_spec(unzipped: Path, path: Path) -> Path:
    """The host's description of the model: token, sizes, and every variable with its bounds."""
    from fmpy import read_model_description

    md = read_model_description(str(unzipped))
    codes = {"Real": "R", "Float64": "R", "Integer": "I", "Int32": "I", "Int64": "I", "Boolean": "B",
             "Enumeration": "E"}
    causalities = {"parameter": "p", "calculatedParameter": "c", "input": "i", "output": "o", "local": "l",
                   "independent": "t"}
    lines = [f"token {md.guid}", f"states {len(md.modelExchange and md.derivatives or [])}",
             f"indicators {md.numberOfEventIndicators or 0}"]

    def number(x) -> str:
        return "nan" if x is None else repr(float(x))

    for v in md.modelVariables:
        lines.append(f"var {v.valueReference} {codes[v.type]} {causalities[v.causality]} {number(v.min)} "
                     f"{number(v.max)} {number(v.start) if v.start is not None else 'nan'}")
    path.write_text("\n".join(lines) + "\n")
    return path


def _reader(stream, lines: queue.Queue) -> None:
    for line in iter(stream.readline, ""):
        lines.put(line)
    lines.put(None)


def fuzz_binary(host: Path, binary: Path, fmi: int, spec: Path, *, seed: int, sequences: int, calls: int,
                hang_timeout: float, sanitized: bool, report: FuzzReport, first: int = 0,
                bitflip: int = 0, redigest: bool = False) -> FuzzReport:
    """Run sequences ``first ... first + sequences - 1`` in child processes; fills ``report``.

    ``bitflip`` > 0: the bit-flip mode, every ``bitflip``-th bit of each sequence's state.
    """
    env = dict(os.environ, **(SANITIZER_ENV if sanitized else {}))
    start = time.perf_counter()
    next_sequence, end = first, first + sequences
    while next_sequence < end:
        child = subprocess.Popen([str(host), str(binary), str(fmi), str(spec), str(seed), str(next_sequence),
                                  str(end - next_sequence), str(calls),
                                  *(["bitflip", str(bitflip)] if bitflip > 0 else []),
                                  *(["redigest"] if bitflip > 0 and redigest else [])],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        lines: queue.Queue = queue.Queue()
        errors: queue.Queue = queue.Queue()
        threading.Thread(target=_reader, args=(child.stdout, lines), daemon=True).start()
        threading.Thread(target=_reader, args=(child.stderr, errors), daemon=True).start()
        current, hung, summary = next_sequence, False, None
        while True:
            try:
                line = lines.get(timeout=hang_timeout)
            except queue.Empty:
                hung = True
                child.kill()
                break
            if line is None:
                break
            if line.startswith("seq "):
                current = int(line.split()[1])
            elif line.startswith("NONFINITE"):
                report.nonfinite.append(line.strip())
            elif line.startswith("NONDETERMINISTIC"):
                report.nondeterministic.append(line.strip())
            elif line.startswith("REFUSEDVALID"):
                report.refused_valid.append(line.strip())
            elif line.startswith("FLIPCHANGED"):
                report.flips_changed.append(line.strip())
            elif line.startswith("summary"):
                summary = dict(item.split("=") for item in line.split()[1:])
        status = child.wait()
        stderr: list[str] = []
        while True:
            try:
                item = errors.get(timeout=5)
            except queue.Empty:
                break
            if item is None:
                break
            stderr.append(item)
        if summary is not None and status == 0:
            report.sequences += int(summary["sequences"])
            report.calls += int(summary["calls"])
            for key in ("ok", "warning", "discard", "error", "fatal"):
                report.statuses[key] = report.statuses.get(key, 0) + int(summary[key])
            report.flips += int(summary["flips"])
            report.flips_refused += int(summary["flips_refused"])
            report.flips_accepted_same += int(summary["flips_accepted_same"])
            break
        report.sequences += current - next_sequence + 1
        if hung:
            report.hangs.append(current)
        else:
            report.crashes.append({"sequence": current, "exit_status": status, "stderr": "".join(stderr[-40:])})
        next_sequence = current + 1
    report.seconds += time.perf_counter() - start
    return report


def fuzz_fmus(fmus: list[Path], work: Path, *, seed: int, sequences: int, calls: int, builds: tuple[str, ...],
              hang_timeout: float = 60.0, progress: bool = False, first: int = 0,
              bitflip: int = 0, redigest: bool = False) -> list[FuzzReport]:
    """Fuzz every FMU in every build; returns one report per FMU and build."""
    work.mkdir(parents=True, exist_ok=True)
    hosts = {b: build_host(work, sanitize=(b == "sanitized")) for b in builds}
    reports = []
    for fmu in fmus:
        unzipped = unpack(fmu, work)
        spec = write_spec(unzipped, work / f"{unzipped.name}.spec")
        for b in builds:
            binary = plain_binary(unzipped) if b == "plain" else sanitized_binary(unzipped, work)
            report = FuzzReport(fmu=f"{fmu.parent.name}/{fmu.stem}", build=b)
            fuzz_binary(hosts[b], binary, fmi_version(unzipped), spec, seed=seed, sequences=sequences, calls=calls,
                        hang_timeout=hang_timeout * (3 if b == "sanitized" else 1), sanitized=(b == "sanitized"),
                        report=report, first=first, bitflip=bitflip, redigest=redigest)
            reports.append(report)
            if progress:
                print(report.line(), flush=True)
    return reports


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmus", type=Path, default=Path("build/fmus"),
                        help="folder with fmi2/ and fmi3/ native FMUs (tmpjump build --target native)")
    parser.add_argument("--sequences", type=int, default=500, help="random call sequences per FMU and build")
    parser.add_argument("--calls", type=int, default=250, help="calls per sequence")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--first", type=int, default=0, help="number of the first sequence (to replay one)")
    parser.add_argument("--only", help="fuzz only this FMU, e.g. fmi2/TMPJumper")
    parser.add_argument("--builds", default="plain,sanitized", help="plain, sanitized or both (comma separated)")
    parser.add_argument("--work", type=Path, default=Path("build/fuzz"), help="scratch folder")
    parser.add_argument("--hang-timeout", type=float, default=60.0,
                        help="seconds without a new sequence that count as a hang (x3 for the sanitized build)")
    parser.add_argument("--json", type=Path, help="write the reports here")
    parser.add_argument("--bitflip", type=int, default=0, metavar="STRIDE",
                        help="bit-flip mode: flip every STRIDE-th bit of each sequence's state (1: every bit)")
    parser.add_argument("--redigest", action="store_true",
                        help="bit-flip mode: rewrite the state's digest after each flip (the field checks alone)")
    args = parser.parse_args(argv)
    fmus = [args.fmus / f"fmi{v}" / f"{m}.fmu" for v in (2, 3) for m in MODELS
            if args.only in (None, f"fmi{v}/{m}")]
    missing = [str(p) for p in fmus if not p.is_file()]
    if missing:
        print(f"fuzz_native_fmus: missing FMUs: {', '.join(missing)} (run: tmpjump build --target native "
              f"--out {args.fmus})", file=sys.stderr)
        return 2
    builds = tuple(b.strip() for b in args.builds.split(",") if b.strip())
    reports = fuzz_fmus(fmus, args.work, seed=args.seed, sequences=args.sequences, calls=args.calls, builds=builds,
                        hang_timeout=args.hang_timeout, progress=True, first=args.first, bitflip=args.bitflip,
                        redigest=args.redigest)
    total = {k: sum(getattr(r, k) if isinstance(getattr(r, k), int) else len(getattr(r, k)) for r in reports)
             for k in ("sequences", "calls", "crashes", "hangs", "nonfinite", "nondeterministic", "refused_valid",
                       "flips", "flips_refused", "flips_accepted_same", "flips_changed")}
    print("total " + " ".join(f"{k}={v}" for k, v in total.items()))
    if args.json:
        args.json.write_text(json.dumps([asdict(r) for r in reports], indent=2))
    if args.redigest:  # a measurement of the field checks: an accepted, changed flip is no failure here
        return 0 if all(r.clean or (r.flips_changed and not (r.crashes or r.hangs or r.nonfinite or
                                                             r.refused_valid)) for r in reports) else 1
    return 0 if all(r.clean for r in reports) else 1


if __name__ == "__main__":
    sys.exit(main())
