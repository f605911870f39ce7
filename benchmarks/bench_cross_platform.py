"""Cost of the cross-built native FMUs: build time per platform, and the per-doStep cost of the
Windows binary under wine and the ARM Linux binary under qemu-user next to the native one.

Run from a checkout::

    python benchmarks/bench_cross_platform.py [--repeat 20] [--cold] [--json]

Measured in one run, so that the ratios compare like with like on a loaded machine:

* build time of the four native FMUs for each platform alone (``native_fmus.build(out, (p,))``),
  the model's C compiled anew (the generated header put at a fresh path, so zig's compilation
  cache misses) but zig's own C libraries (glibc stubs, mingw/UCRT, compiler_rt) taken from its
  cache; with ``--cold`` an empty zig cache is used instead (minutes: zig compiles the Windows C
  runtime from source once per machine); next to gcc compiling the same four x86-64 Linux
  binaries (the builder before cross builds), and ``build(out, "all")`` both with a fresh header
  path (parallel threads, one zig process per binary) and fully cached (a rebuild of unchanged
  sources);
* wall time of one Co-Simulation doStep (1 ms communication step, the release jump until the first
  landing, the fastest of ``--repeat`` jumps, timed inside the C host program
  tests/c_host/jump_interfaces_host.c): the x86-64 Linux binary natively, the Windows binary
  under wine, the aarch64 binary under qemu-user (FMI 3; FMI 2 as well for Windows).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fmpy import extract

from tmpjump.fmi import native_fmus
from tmpjump.native import compile as native_compile
from tmpjump.native.platforms import BY_NAME, PLATFORMS
from tmpjump.harness.foreign_platforms import Qemu, Wine, compile_host_program, qemu_missing, wine_missing

HOSTS = Path(__file__).resolve().parents[1] / "tests" / "c_host"
STEP = "0.001"


def timed(run) -> float:
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


def build_times(work: Path) -> dict[str, float]:
    """Seconds to build the four native FMUs per platform (model compiled anew), gcc and all."""
    times: dict[str, float] = {}
    fresh = iter(range(100))

    def fresh_headers() -> None:  # a new header path: zig compiles and links the model again
        path = work / f"headers-{next(fresh)}"
        native_fmus.generated_cache_dir = lambda: path

    for platform in PLATFORMS:
        fresh_headers()
        times[platform.name] = timed(lambda: native_fmus.build(work / "out" / platform.name, (platform,)))
    src = native_compile.c_source_dir()

    def gcc_build() -> None:  # as the builder did before: the four binaries in parallel threads
        from concurrent.futures import ThreadPoolExecutor

        from tmpjump.fmi import interface, native_codegen as codegen

        gen = native_fmus.generated_header_dir(work)
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            jobs = [pool.submit(native_compile.compile_shared, [src / f for f in codegen.source_files(model, fmi)],
                                work / "gcc" / f"{model}{fmi}.so", [gen, src, native_fmus.fmi_header_dir()],
                                f"{model} (FMI {fmi})") for model in interface.MODELS for fmi in (2, 3)]
            for job in jobs:
                job.result()

    times["gcc, x86_64-linux only (before)"] = timed(gcc_build)
    fresh_headers()
    times["all five, model compiled anew"] = timed(lambda: native_fmus.build(work / "out" / "all", "all"))
    times["all five, cached (unchanged sources)"] = timed(lambda: native_fmus.build(work / "out" / "all2", "all"))
    return times


def per_step(work: Path, fmus: dict[str, Path], repeat: int) -> dict[str, float]:
    """Seconds per doStep of each (platform, FMI version) that can run here."""
    includes = [HOSTS, native_fmus.fmi_header_dir()]
    dirs = work / "fmus"
    for fmi in ("fmi2", "fmi3"):
        extract(str(fmus[fmi]), str(dirs / fmi))
    programs = {name: compile_host_program(HOSTS / "jump_interfaces_host.c", BY_NAME[name], work / "hosts" / name,
                                           includes) for name in ("x86_64-linux", "x86_64-windows", "aarch64-linux")}
    runners = {"x86_64-linux": lambda args, cwd: subprocess.run(args, cwd=cwd, capture_output=True, text=True)}
    wine = None
    if wine_missing() is None:
        wine = Wine(work / "wineprefix")
        runners["x86_64-windows"] = wine.run
    else:
        print(f"skipped Windows: {wine_missing()}", file=sys.stderr)
    if qemu_missing() is None:
        runners["aarch64-linux"] = Qemu().run
    else:
        print(f"skipped aarch64-linux: {qemu_missing()}", file=sys.stderr)
    out: dict[str, float] = {}
    try:
        for name, run in runners.items():
            for fmi in ("2", "3"):
                if name == "aarch64-linux" and fmi == "2":
                    continue  # FMI 2.0 names no ARM Linux platform
                result = run([str(programs[name]), fmi, f"fmi{fmi}", STEP, "1e-4", "0.1", str(repeat)], dirs)
                if result.returncode != 0:
                    raise RuntimeError(f"{name} FMI {fmi}: {result.stderr}")
                value = dict(item.split("=") for item in result.stdout.split())["cs_seconds_per_step"]
                out[f"{name} FMI {fmi}"] = float(value)
    finally:
        if wine is not None:
            wine.close()
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20, help="release jumps per timing (the fastest counts)")
    parser.add_argument("--cold", action="store_true", help="build with an empty zig cache (minutes)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="tmpjump-bench-cross-") as tmp:
        work = Path(tmp)
        if args.cold:
            os.environ["ZIG_GLOBAL_CACHE_DIR"] = str(work / "zig-cache")
        builds = build_times(work)
        fmus = {fmi: work / "out" / "all" / fmi / "TMPJumper.fmu" for fmi in ("fmi2", "fmi3")}
        steps = per_step(work, fmus, args.repeat)
    if args.json:
        print(json.dumps({"build_seconds": builds, "do_step_seconds": steps}, indent=2))
        return 0
    gcc = builds["gcc, x86_64-linux only (before)"]
    print(f"build of the four native FMUs ({'empty' if args.cold else 'warm'} zig cache; one run, "
          f"{os.cpu_count()} cores, shared machine):")
    for name, seconds in builds.items():
        print(f"  {name:40s} {seconds:7.2f} s   {seconds / gcc:5.1f} x gcc")
    native = steps.get("x86_64-linux FMI 3")
    print(f"one Co-Simulation doStep at {STEP} s (release jump, fastest of {args.repeat}):")
    for name, seconds in steps.items():
        print(f"  {name:40s} {seconds * 1e6:8.2f} us  {seconds / native:5.2f} x native FMI 3")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
