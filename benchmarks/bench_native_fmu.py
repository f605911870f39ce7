"""Speed of the native C FMUs, side by side with the pythonfmu FMU, and of the C physics itself.

Run from a checkout (builds the FMUs into a temporary directory unless --fmu-dir holds them)::

    python benchmarks/bench_native_fmu.py [--repeat 5] [--fmu-dir build/fmus] [--json] [--baseline REV] [--baseline-fmus DIR] [--physics-only]

Measured, each as the best of ``--repeat`` runs (wall clock, ``time.perf_counter``):

* the standard release jump (nonlinear preset, stop at 0.63 s) through ``fmpy.simulate_fmu`` in
  Co-Simulation at a 1 ms communication step, with the native FMI 2 FMU and with the pythonfmu FMU
  (``build/fmus/python/TMPJumper.fmu``, ``tmpjump build --target python``), and their ratio;
* the native FMU through fmpy at 10 and 50 ms, in Model Exchange (fmpy's CVode, tolerance 1e-10),
  FMI 2 and FMI 3, and a bare FMU2Slave doStep loop at 1 ms (fmpy's recording left out);
* the whole release jump inside C (``tmp_release_jump`` of the physics library, no FMI) at rtol
  1e-9 and 1e-10 with its force evaluations and airtime error (against rtol 1e-13), and with
  ``--baseline REV`` the same jump of an earlier revision's library in the same run, taking turns
  (benchmarks/baseline.py); the reference solver (``tmpjump.simulation.solver.release_jump``) for scale;
* one force evaluation F(u) in C, and one F, dF/du and U(u) together, averaged over 10^6 points;
* from a C host (benchmarks/c_host/fmu_step_timing.c, no Python in the loop): one Co-Simulation
  doStep at 1 ms communication steps, and one Model Exchange right-hand side (SetTime,
  SetContinuousStates, GetDerivatives) with the number of heap allocations it made (must be 0);
  with ``--baseline-fmus DIR`` the same two for ``DIR/fmi2/TMPJumper.fmu`` (an earlier build, e.g. of
  main), alternating with this build's in the same run, and the ratios.

Absolute times depend on the machine; the ratios much less.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from fmu_timing import bare_do_steps, best_of, fmpy_jump



def physics_library(work: Path):
    from tmpjump.native.physics_library import build_physics_library, load_physics_library

    return load_physics_library(build_physics_library(work))


def jumper_params(lib) -> np.ndarray:
    from tmpjump.model.presets import preset_jumper

    values = preset_jumper("nonlinear").to_dict()
    values["crease_law"] = 0
    values["liftoff"] = 0
    return np.array([float(values[n]) for n in lib.tmp_param_names().decode().split(",")])


def force_cost(lib, repeat: int, full: bool) -> float:
    """Seconds per evaluation over 10^6 compressions of the nonlinear design."""
    dp = ctypes.POINTER(ctypes.c_double)
    p = jumper_params(lib)
    u = np.linspace(-0.03, 0.2, 1_000_000)
    F, k, U = np.empty_like(u), np.empty_like(u), np.empty_like(u)
    extra = (k.ctypes.data_as(dp), U.ctypes.data_as(dp)) if full else (None, None)
    elapsed, _ = best_of(repeat, lambda: lib.tmp_bellow_curve(p.ctypes.data_as(dp), u.size, u.ctypes.data_as(dp),
                                                                F.ctypes.data_as(dp), *extra, None, None, None, 0))
    return elapsed / u.size


def c_release_jump(lib, rtol: float = 1e-9, atol: float = 1e-12, repeat: int = 1) -> tuple[float, float]:
    """The nonlinear preset's release jump in C (``repeat`` times, the arguments prepared once):
    airtime (s) and force evaluations."""
    dp = ctypes.POINTER(ctypes.c_double)
    names = lib.tmp_result_names().decode().split(",")
    p, out = jumper_params(lib), np.empty(len(names))
    p_arg, out_arg = p.ctypes.data_as(dp), out.ctypes.data_as(dp)
    for _ in range(repeat):
        assert lib.tmp_release_jump(p_arg, 0, rtol, atol, 0.0, out_arg, None, 0) == 0
    return float(out[names.index("airtime")]), float(out[names.index("rhs_evaluations")])


def release_jump_rows(libs: dict[str, object], repeat: int) -> list[dict]:
    """The C release jump of each library at rtol 1e-9 and 1e-10: ms (best of ``repeat`` x 50
    jumps, the libraries taking turns), force evaluations and airtime error against this
    checkout's library at rtol 1e-13 (atol 1e-16)."""
    reference, _ = c_release_jump(libs["this checkout"], 1e-13, 1e-16)
    rows = []
    for rtol in (1e-9, 1e-10):
        best = {name: float("inf") for name in libs}
        for _ in range(repeat):
            for name, lib in libs.items():
                seconds, _ = best_of(1, lambda: c_release_jump(lib, rtol, repeat=50))
                best[name] = min(best[name], seconds / 50)
        for name, lib in libs.items():
            airtime, evaluations = c_release_jump(lib, rtol)
            rows.append({"library": name, "rtol": rtol, "ms": best[name] * 1e3, "evaluations": evaluations,
                         "airtime_error": abs(airtime - reference) / reference})
    return rows


def c_host_timing(fmu: Path, work: Path, mode: str, python_fmu: bool = False, name: str | None = None) -> dict[str, float]:
    """Compile benchmarks/c_host/fmu_step_timing.c and run it on the extracted FMI 2 TMPJumper
    (extracted into ``work/x-<name>``, by default the name of the FMU's directory).

    A pythonfmu FMU needs libpython in the host process (LD_PRELOAD) and this interpreter's packages.
    """
    import os
    import site
    import subprocess
    import sysconfig

    import fmpy
    from fmpy import extract

    from tmpjump.native.compile import compiler

    program = work / "fmu_step_timing"
    if not program.exists():
        source = Path(__file__).parent / "c_host" / "fmu_step_timing.c"
        subprocess.run([compiler(), "-O2", "-std=c99", f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-rdynamic",
                        "-o", str(program), str(source), "-ldl", "-lm"], check=True)
    unzipped = extract(str(fmu), str(work / f"x-{name or fmu.parent.name}"))
    env = dict(os.environ)
    repeats = "10"
    if python_fmu:
        env["LD_PRELOAD"] = os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY"))
        env["PYTHONPATH"] = os.pathsep.join(site.getsitepackages() + sys.path)
        repeats = "1"
    out = subprocess.run([str(program), unzipped, mode, "1e-3", repeats], capture_output=True, text=True, check=True,
                         env=env).stdout
    return {k: float(v) for k, v in (item.split("=") for item in out.split())}


def c_host_side_by_side(fmu: Path, baseline: Path, work: Path, rounds: int = 3) -> dict[str, dict[str, float]]:
    """The C host's doStep and ME figures of this build's and a baseline's FMI 2 TMPJumper, taken in
    alternation (``rounds`` times each, best kept) so that both see the same machine load."""
    best: dict[str, dict[str, float]] = {}
    for _ in range(rounds):
        for key, path in (("cs", fmu), ("me", fmu), ("baseline cs", baseline), ("baseline me", baseline)):
            got = c_host_timing(path, work, key.split()[-1], name="baseline" if "baseline" in key else None)
            if key not in best or got["ns_per_call"] < best[key]["ns_per_call"]:
                best[key] = got
    return best


def fmu_paths(fmu_dir: Path | None, work: Path) -> dict[str, Path]:
    """The native and pythonfmu TMPJumper FMUs: from --fmu-dir if there, else built into work."""
    from tmpjump.commands.build import build_fmus

    wanted = {"fmi2": "fmi2/TMPJumper.fmu", "fmi3": "fmi3/TMPJumper.fmu", "python": "python/TMPJumper.fmu"}
    paths = {k: fmu_dir / v for k, v in wanted.items()} if fmu_dir else {}
    if not all(p.is_file() for p in paths.values()) or not paths:
        out = work / "fmus"
        build_fmus("native", out)
        try:
            build_fmus("python", out)
        except Exception as exc:  # the pythonfmu target belongs to another module; report, do not fail
            print(f"(pythonfmu FMU not built: {exc})", file=sys.stderr)
        paths = {k: out / v for k, v in wanted.items()}
    return {k: p for k, p in paths.items() if p.is_file()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per measurement (best is kept)")
    parser.add_argument("--fmu-dir", type=Path, default=None, help="directory with fmi2/, fmi3/, python/ FMUs")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--baseline", metavar="REV", default=None,
                        help="also time the C release jump of git revision REV (built by its own code; benchmarks/baseline.py)")
    parser.add_argument("--physics-only", action="store_true",
                        help="only the C physics (release jump, force evaluation): no FMU builds")
    parser.add_argument("--baseline-fmus", type=Path, default=None,
                        help="directory with fmi2/TMPJumper.fmu of an earlier build: its C-host doStep and ME "
                             "figures in the same run, and the ratios")
    args = parser.parse_args(argv)
    from tmpjump.model.presets import preset_jumper
    from tmpjump.simulation.solver import release_jump

    rows: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="bench-native-") as tmp:
        work = Path(tmp)
        lib = physics_library(work)
        libs = {"this checkout": lib}
        if args.baseline:
            from baseline import baseline_library

            libs[f"baseline {args.baseline}"] = baseline_library(args.baseline, work)
        jumps = release_jump_rows(libs, args.repeat)
        if args.physics_only:
            rows["one force evaluation F(u) in C"] = force_cost(lib, args.repeat, full=False)
            rows["one F, dF/du and U(u) in C"] = force_cost(lib, args.repeat, full=True)
            return report_physics(jumps, rows, args.json)
        fmus = fmu_paths(args.fmu_dir, work)
        native = fmus["fmi2"]
        rows["native FMI2 CS 1 ms (fmpy.simulate_fmu)"], _ = best_of(args.repeat, lambda: fmpy_jump(native, 1e-3, "CoSimulation"))
        if "python" in fmus:
            rows["pythonfmu CS 1 ms (fmpy.simulate_fmu)"], _ = best_of(
                max(1, min(args.repeat, 3)), lambda: fmpy_jump(fmus["python"], 1e-3, "CoSimulation"))
        rows["native FMI2 CS 10 ms"], _ = best_of(args.repeat, lambda: fmpy_jump(native, 1e-2, "CoSimulation"))
        rows["native FMI2 CS 50 ms"], _ = best_of(args.repeat, lambda: fmpy_jump(native, 5e-2, "CoSimulation"))
        rows["native FMI3 CS 1 ms"], _ = best_of(args.repeat, lambda: fmpy_jump(fmus["fmi3"], 1e-3, "CoSimulation"))
        rows["native FMI2 ME (fmpy CVode, 1 ms output)"], _ = best_of(args.repeat, lambda: fmpy_jump(native, 1e-3, "ModelExchange"))
        rows["native FMI3 ME (fmpy CVode, 1 ms output)"], _ = best_of(args.repeat, lambda: fmpy_jump(fmus["fmi3"], 1e-3, "ModelExchange"))
        rows["native FMI2 CS 1 ms, bare doStep loop"], _ = best_of(args.repeat, lambda: bare_do_steps(native, 1e-3)[1])
        rows["reference solver (tmpjump.simulation.solver.release_jump)"], _ = best_of(
            max(1, min(args.repeat, 2)), lambda: release_jump(preset_jumper("nonlinear")))
        rows["one force evaluation F(u) in C"] = force_cost(lib, args.repeat, full=False)
        rows["one F, dF/du and U(u) in C"] = force_cost(lib, args.repeat, full=True)
        baseline = None
        if args.baseline_fmus:
            both = c_host_side_by_side(native, args.baseline_fmus / "fmi2" / "TMPJumper.fmu", work)
            cs, me, baseline = both["cs"], both["me"], {"cs": both["baseline cs"], "me": both["baseline me"]}
            rows["baseline FMI2 CS doStep at 1 ms, C host"] = baseline["cs"]["ns_per_call"] * 1e-9
            rows["baseline FMI2 ME SetTime+SetStates+GetDerivatives, C host"] = baseline["me"]["ns_per_call"] * 1e-9
        else:
            cs = c_host_timing(native, work, "cs")
            me = c_host_timing(native, work, "me")
        rows["native FMI2 CS doStep at 1 ms, C host"] = cs["ns_per_call"] * 1e-9
        rows["native FMI2 ME SetTime+SetStates+GetDerivatives, C host"] = me["ns_per_call"] * 1e-9
        allocations = int(me["allocations"])
        if "python" in fmus:
            rows["pythonfmu CS doStep at 1 ms, C host"] = c_host_timing(fmus["python"], work, "cs", True)["ns_per_call"] * 1e-9
    python_key = "pythonfmu CS 1 ms (fmpy.simulate_fmu)"
    ratio = rows[python_key] / rows["native FMI2 CS 1 ms (fmpy.simulate_fmu)"] if python_key in rows else None
    against = None
    if baseline:
        against = {"cs_doStep": baseline["cs"]["ns_per_call"] / cs["ns_per_call"],
                   "me_rhs": baseline["me"]["ns_per_call"] / me["ns_per_call"],
                   "me_allocations": int(baseline["me"]["allocations"])}
    if args.json:
        print(json.dumps({"seconds": rows, "release_jumps": jumps, "pythonfmu_over_native_cs_1ms": ratio,
                          "me_allocations": allocations, "baseline_over_this": against}, indent=2))
        return 0
    print_rows(rows)
    print_release_jumps(jumps)
    print(f"\nheap allocations in {int(me['calls'])} Model Exchange right-hand sides: {allocations} (goal 0)")
    print(f"doStep at 1 ms from a C host: {cs['ns_per_call']:.0f} ns (goal <= 1000 ns)")
    if against:
        print(f"against the baseline (same run): doStep {against['cs_doStep']:.2f}x faster, ME right-hand side "
              f"{against['me_rhs']:.2f}x faster, its allocations {against['me_allocations']}")
    if ratio is not None:
        print(f"\nsame co-simulation (fmpy, CS, 1 ms): the native FMU is {ratio:.0f}x faster than the pythonfmu FMU"
              f" (goal >= 20x)")
    return 0


def print_rows(rows: dict[str, float]) -> None:
    width = max(len(k) for k in rows)
    for key, value in rows.items():
        shown = f"{value * 1e9:10.1f} ns" if value < 1e-5 else f"{value * 1e3:10.2f} ms"
        print(f"{key:<{width}}  {shown}")


def print_release_jumps(jumps: list[dict]) -> None:
    print("\nC release jump of the nonlinear preset (tmp_release_jump, no FMI):")
    print("| library | rtol | ms per jump | force evaluations | airtime error |\n|---|---|---|---|---|")
    for r in jumps:
        print(f"| {r['library']} | {r['rtol']:g} | {r['ms']:.3f} | {r['evaluations']:.0f} | {r['airtime_error']:.1e} |")
    names = list(dict.fromkeys(r["library"] for r in jumps))
    for other in names[1:]:
        for rtol in (1e-9, 1e-10):
            this = next(r for r in jumps if r["library"] == names[0] and r["rtol"] == rtol)
            old = next(r for r in jumps if r["library"] == other and r["rtol"] == rtol)
            print(f"rtol {rtol:g}: this checkout {old['ms'] / this['ms']:.2f}x faster than {other}")


def report_physics(jumps: list[dict], rows: dict[str, float], as_json: bool) -> int:
    if as_json:
        print(json.dumps({"seconds": rows, "release_jumps": jumps}, indent=2))
    else:
        print_rows(rows)
        print_release_jumps(jumps)
    return 0


if __name__ == "__main__":
    sys.exit(main())
