"""A short deterministic fuzz run of every native FMU (tools/fuzz_native_fmus.py).

Random FMI call sequences and random values, each FMU binary in a child process: the binary as
shipped, and the FMU's own sources built with AddressSanitizer and UndefinedBehaviorSanitizer.
No crash, no hang, no call answered OK with a NaN or inf, no two serializations of one state
that differ. The long runs are the same script with more sequences (see its docstring).

That the fuzzer finds what it claims to find is shown on a binary with planted faults
(tests/c_host/broken_fmu.c): a NaN under OK, a segfault, a hang, a heap overflow that only the
sanitizer sees, state bytes that differ between two serializations, and an FMU that refuses its
own serialized states.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BROKEN_SOURCE = Path(__file__).parent / "c_host" / "broken_fmu.c"
SEED = 14
# sequences x calls per FMU; the plain build is cheap, the sanitized one about 5x slower
PLAIN = (30, 200)
SANITIZED = (8, 200)


def _load_fuzzer():
    spec = importlib.util.spec_from_file_location("fuzz_native_fmus", ROOT / "tools" / "fuzz_native_fmus.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


fuzzer = _load_fuzzer()


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    if shutil.which(os.environ.get("CC", "gcc")) is None:
        pytest.fail("the fuzz tests need gcc")
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def hosts(work) -> dict[str, Path]:
    return {build: fuzzer.build_host(work, sanitize=(build == "sanitized")) for build in ("plain", "sanitized")}


@pytest.mark.parametrize("build", ["plain", "sanitized"])
@pytest.mark.parametrize("key", ["fmi2/TMPSpringDamper", "fmi2/TMPJumper", "fmi3/TMPSpringDamper",
                                 "fmi3/TMPJumper"])
def test_random_call_sequences_find_nothing(native_fmus, work, hosts, key, build) -> None:
    unzipped = fuzzer.unpack(native_fmus[key], work / build)
    spec = fuzzer.write_spec(unzipped, work / build / f"{unzipped.name}.spec")
    binary = fuzzer.plain_binary(unzipped) if build == "plain" else fuzzer.sanitized_binary(unzipped, work)
    sequences, calls = PLAIN if build == "plain" else SANITIZED
    report = fuzzer.fuzz_binary(hosts[build], binary, fuzzer.fmi_version(unzipped), spec, seed=SEED,
                                sequences=sequences, calls=calls, hang_timeout=60.0 * (3 if build == "sanitized" else 1),
                                sanitized=build == "sanitized", report=fuzzer.FuzzReport(fmu=key, build=build))
    print(report.line())
    assert report.sequences == sequences
    assert report.crashes == [] and report.hangs == []
    assert report.nonfinite == [] and report.nondeterministic == [] and report.refused_valid == []
    # the sequences reach deep: many calls succeed, many are refused, some steps are discarded
    assert report.statuses["ok"] > 0.2 * report.calls and report.statuses["error"] > 0.1 * report.calls


@pytest.fixture(scope="module")
def broken(work, native_fmus) -> tuple[Path, Path, Path]:
    """The planted-fault binary (plain and sanitized) and a spec (the FMI 2 jumper's variables)."""
    headers = fuzzer.fmi_headers()
    plain, sanitized = work / "broken.so", work / "broken-sanitized.so"
    cc = os.environ.get("CC", "gcc")
    subprocess.run([cc, "-std=c99", "-shared", "-fPIC", f"-I{headers}", "-o", str(plain), str(BROKEN_SOURCE)],
                   check=True)
    subprocess.run([cc, "-std=c99", "-shared", "-fPIC", "-g", *fuzzer.SANITIZE_FLAGS, f"-I{headers}", "-o",
                    str(sanitized), str(BROKEN_SOURCE)], check=True)
    unzipped = fuzzer.unpack(native_fmus["fmi2/TMPJumper"], work / "broken")
    return plain, sanitized, fuzzer.write_spec(unzipped, work / "broken.spec")


@pytest.mark.parametrize("fault, build, finding", [
    ("nan", "plain", "nonfinite"),
    ("crash", "plain", "crashes"),
    ("hang", "plain", "hangs"),
    ("heap", "sanitized", "crashes"),
    ("random", "plain", "nondeterministic"),
    ("refuse", "plain", "refused_valid"),
])
def test_the_fuzzer_finds_planted_faults(broken, hosts, monkeypatch, fault, build, finding) -> None:
    plain, sanitized, spec = broken
    monkeypatch.setenv("BROKEN_FMU_FAULT", fault)
    report = fuzzer.fuzz_binary(hosts[build], sanitized if build == "sanitized" else plain, 2, spec, seed=SEED,
                                sequences=2, calls=100, hang_timeout=2.0, sanitized=build == "sanitized",
                                report=fuzzer.FuzzReport(fmu="broken", build=build))
    assert getattr(report, finding), report.line()
    assert report.sequences == 2  # the run goes on after a crash or a hang
    if fault == "heap":
        assert "heap-buffer-overflow" in report.crashes[0]["stderr"]
    others = {"nonfinite", "crashes", "hangs", "nondeterministic", "refused_valid"} - {finding}
    assert not any(getattr(report, name) for name in others), report.line()
