"""Throughput and accuracy of the batch engines side by side, with their anchors (designs per second).

Workload: random designs inside the parametric study's bounds (N, alpha, c, d, l, m), the
parametric-base creases, masses and eta, released at R_F = 0.75, each jumped with its TMP
bellow and with its equivalent linear spring (what ``tmpjump sweep`` does per design).

* reference: ``tmpjump.simulation.solver.release_jump`` (TMP + linear) once per design, in a loop;
* NumPy engine: ``evaluate_jumpers`` on the same few designs, on the large batch in one chunk and
  in four chunks, four calls (the engine's fixed cost per call makes the second slower), and the
  four chunks through ``studies.distributed.evaluate`` in this process (one call: no loss);
  ``--cost-model`` fits seconds = fixed + per-design cost of one call over a few batch sizes;
* C engine: the large batch in one thread and in two (``BatchOptions(engine="c", threads=2)``);
* numba (if installed: ``pip install .[bench]``): benchmarks/numba_jump.py, the same DOP853 with
  kink stops written in numba, at the same tolerances (compilation excluded);
* dask (``--dask``): the large batch in 4 chunks on a LocalCluster of 1 and of 2 worker processes.

Accuracy: the largest relative difference of airtime and of clearance, over every design and both
springs, from a high-accuracy reference (the C engine at rtol 1e-13, which agrees with the NumPy
engine at rtol 1e-12 to about 1e-11: tests/test_batch_accuracy.py). ``--scaling`` prints the
README's table (designs 10 to 10,000 for each engine). Every ratio comes from one run; on a loaded
machine the absolute numbers move, the ratios much less.

``--baseline REV`` adds the C library of an earlier git revision (built by its own code,
benchmarks/baseline.py) on the same designs, next to this checkout's, taking the same path
(``tmp_release_jump_batch``, one thread).

Run: ``python benchmarks/bench_batch.py [--designs 1000] [--reference 20] [--dask] [--scaling] [--cost-model] [--baseline REV] [--rtol R]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from tmpjump.errors import TMPJumpError
from tmpjump.model.design_batch import JumperBatch
from tmpjump.model.presets import preset_jumper
from tmpjump.simulation.batch import BatchOptions, evaluate_jumpers
from tmpjump.simulation.solver import release_jump
from tmpjump.studies.distributed import evaluate
from tmpjump.studies.sweep import StudyBase, random_points, study_bounds

REFERENCE_TOLERANCES = dict(rtol=1e-13, atol=1e-16, t_end=10.0)


def study_jumpers(n: int, seed: int) -> list:
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    return [base.jumper(p) for p in random_points(study_bounds(), n, seed)]


def columns(ev) -> np.ndarray:
    """(n, 4): airtime and clearance of the TMP and of the linear jump (NaN where one failed)."""
    return np.column_stack([ev.tmp.airtime, ev.tmp.clearance, ev.linear.airtime, ev.linear.clearance])


def reference_loop(jumpers) -> tuple[float, np.ndarray]:
    """Seconds, and (n, 4) airtime/clearance of TMP and linear (NaN where a jump failed)."""
    out = np.full((len(jumpers), 4), np.nan)
    t0 = time.perf_counter()
    for i, j in enumerate(jumpers):
        for k, linear in enumerate((False, True)):
            try:
                r = release_jump(j, linear=linear)
                out[i, 2 * k:2 * k + 2] = r.airtime, r.clearance
            except TMPJumpError:
                pass
    return time.perf_counter() - t0, out


def high_accuracy(jumpers) -> np.ndarray:
    """(n, 4) from the C engine at rtol 1e-13 (the accuracy reference of every row)."""
    from tmpjump.simulation.batch_native import release_jumps_native

    batch = JumperBatch.from_jumpers(jumpers)
    runs = [release_jumps_native(batch, linear=linear, **REFERENCE_TOLERANCES) for linear in (False, True)]
    return np.column_stack([runs[0].airtime, runs[0].clearance, runs[1].airtime, runs[1].clearance])


def timed(run) -> tuple[float, np.ndarray]:
    t0 = time.perf_counter()
    out = run()
    return time.perf_counter() - t0, out


def batch_run(jumpers, options: BatchOptions, chunks: int = 1) -> tuple[float, np.ndarray]:
    size = math.ceil(len(jumpers) / chunks)
    parts = [jumpers[i:i + size] for i in range(0, len(jumpers), size)]
    return timed(lambda: np.vstack([columns(evaluate_jumpers(p, options)) for p in parts]))


def serial_chunks_run(jumpers, options: BatchOptions, chunks: int) -> tuple[float, np.ndarray]:
    """The chunks through studies.distributed.evaluate in this process (what ``tmpjump sweep --serial`` does)."""
    size = math.ceil(len(jumpers) / chunks)
    return timed(lambda: columns(evaluate(jumpers, options, chunk_size=size, serial=True)))


def cost_model(seed: int, sizes=(50, 250, 1000)) -> dict:
    """Seconds of one NumPy-engine call against its designs, fitted as fixed + per design (best of two)."""
    jumpers = study_jumpers(max(sizes), seed)
    seconds = [min(batch_run(jumpers[:n], BatchOptions())[0] for _ in range(2)) for n in sizes]
    per_design, fixed = np.polyfit(sizes, seconds, 1)
    return {"sizes": list(sizes), "seconds": seconds, "fixed_s": float(fixed), "per_design_s": float(per_design)}


def numba_run(jumpers, options: BatchOptions) -> tuple[float, np.ndarray] | str:
    """The numba anchor at the same tolerances (compiled first), or why it is not available."""
    try:
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import numba_jump
    except ImportError as exc:
        return f"not available ({exc}; pip install .[bench])"
    numba_jump.release_jumps(jumpers[:1], linear=False, rtol=options.rtol, atol=options.atol)  # compile

    def run() -> np.ndarray:
        return np.hstack([numba_jump.release_jumps(jumpers, linear=linear, rtol=options.rtol, atol=options.atol)
                          for linear in (False, True)])

    return timed(run)


def library_run(lib, jumpers, options: BatchOptions) -> tuple[float, np.ndarray]:
    """TMP and linear jumps of ``jumpers`` through ``tmp_release_jump_batch`` of ``lib`` (a C library,
    e.g. an earlier revision's: benchmarks/baseline.py), one thread."""
    import ctypes

    from tmpjump.simulation.batch_native import parameter_matrix

    dp = ctypes.POINTER(ctypes.c_double)
    P = parameter_matrix(JumperBatch.from_jumpers(jumpers), lib)
    names = lib.tmp_result_names().decode().split(",")
    cols = [names.index("airtime"), names.index("clearance")]

    def run() -> np.ndarray:
        out = []
        for linear in (0, 1):
            R = np.zeros((len(P), len(names)))
            status = np.zeros(len(P), dtype=np.intc)
            lib.tmp_release_jump_batch(len(P), P.ctypes.data_as(dp), linear, options.rtol, options.atol,
                                       options.t_end, R.ctypes.data_as(dp), status.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
            R[status != 0] = np.nan
            out.append(R[:, cols])
        return np.hstack(out)

    return timed(run)


def errors(got: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """Largest relative difference of airtime (columns 0, 2) and clearance (1, 3)."""
    out = []
    for cols in ([0, 2], [1, 3]):
        a, b = got[:, cols], ref[:, cols]
        both = np.isfinite(a) & np.isfinite(b)
        out.append(float(np.max(np.abs(a - b)[both] / np.abs(b[both]))) if np.any(both) else math.nan)
    return out[0], out[1]


def _burn(n: int) -> int:
    total = 0
    for i in range(n):
        total += i * i
    return total


def machine_parallelism(n: int = 10_000_000) -> float:
    """Speed-up of two CPU-bound Python processes over one (what any 2-worker run can reach here)."""
    import multiprocessing

    t0 = time.perf_counter()
    _burn(n)
    one = time.perf_counter() - t0
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_burn, [1000, 1000])  # start both processes first
        t0 = time.perf_counter()
        pool.map(_burn, [n, n])
        two = time.perf_counter() - t0
    return 2 * one / two


def dask_seconds(jumpers, options: BatchOptions) -> dict:
    from distributed import LocalCluster

    chunk = math.ceil(len(jumpers) / 4)
    out = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, silence_logs=40) as cluster:
            evaluate(jumpers[:2], options, chunk_size=1, scheduler=cluster.scheduler_address)  # warm the workers
            t0 = time.perf_counter()
            evaluate(jumpers, options, chunk_size=chunk, scheduler=cluster.scheduler_address)
            out[workers] = time.perf_counter() - t0
    return {"chunk_size": chunk, "seconds": out, "speedup_1_to_2": out[1] / out[2]}


def scaling(seed: int, sizes=(10, 100, 1000, 10_000), numpy_limit: int = 1000) -> list[dict]:
    """designs/s of each engine against the batch size (the README's table)."""
    from tmpjump.simulation.batch_native import physics_library

    physics_library()  # compile outside the timed runs
    rows = []
    jumpers = study_jumpers(max(sizes), seed)
    c1, c2 = BatchOptions(engine="c"), BatchOptions(engine="c", threads=2)
    for n in sizes:
        few = jumpers[:n]
        row = {"designs": n}
        if n <= numpy_limit:
            row["numpy"] = n / batch_run(few, BatchOptions())[0]
        row["c_1_thread"] = n / batch_run(few, c1)[0]
        row["c_2_threads"] = n / batch_run(few, c2)[0]
        anchor = numba_run(few, c1)
        if not isinstance(anchor, str):
            row["numba"] = n / anchor[0]
        rows.append(row)
        print(json.dumps(row), file=sys.stderr)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--designs", type=int, default=1000, help="designs of the large batch (default 1000)")
    ap.add_argument("--reference", type=int, default=20, help="designs run through the reference loop (default 20)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--dask", action="store_true", help="also the 4 chunks on 1 and 2 dask worker processes")
    ap.add_argument("--scaling", action="store_true", help="print the scaling table (10 to 10,000 designs)")
    ap.add_argument("--cost-model", action="store_true",
                    help="fit the NumPy engine's seconds per call as fixed + per design, and stop")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--baseline", metavar="REV", default=None,
                    help="also the C library of git revision REV on the large batch (benchmarks/baseline.py)")
    ap.add_argument("--skip-numpy", action="store_true", help="leave out the NumPy engine rows (quick C runs)")
    ap.add_argument("--rtol", type=float, default=None,
                    help="relative tolerance of every engine and anchor (default: BatchOptions()'s, 1e-9)")
    args = ap.parse_args()
    if args.cost_model:
        model = cost_model(args.seed)
        for n, sec in zip(model["sizes"], model["seconds"]):
            print(f"{n} designs: {sec:.3f} s ({n / sec:.0f} designs/s)")
        print(f"NumPy engine, one call: {model['fixed_s']:.2f} s fixed + {model['per_design_s'] * 1e3:.2f} ms per design")
        return
    if args.scaling:
        rows = scaling(args.seed)
        print("| designs | NumPy | C, 1 thread | C, 2 threads | numba |\n|---|---|---|---|---|")
        for r in rows:
            cells = [f"{r[k]:.0f}" if k in r else "-" for k in ("numpy", "c_1_thread", "c_2_threads", "numba")]
            print(f"| {r['designs']} | " + " | ".join(cells) + " |")
        print(f"\n(designs/s, TMP + linear jump per design; two CPU-bound processes on this machine: "
              f"{machine_parallelism():.2f}x one)")
        return
    from tmpjump.simulation.batch_native import physics_library

    physics_library()  # compile outside the timed runs
    options = BatchOptions() if args.rtol is None else BatchOptions(rtol=args.rtol)
    jumpers = study_jumpers(args.designs, args.seed)
    few = jumpers[:args.reference]
    ref_all = high_accuracy(jumpers)
    ref_few = ref_all[:len(few)]

    rows = []

    def add(name, n, run):
        seconds, got = run
        err_a, err_c = errors(got, ref_all[:n])
        rows.append({"engine": name, "designs": n, "seconds": seconds, "designs_per_s": n / seconds,
                     "max_rel_airtime": err_a, "max_rel_clearance": err_c})

    add("reference release_jump loop (LSODA)", len(few), reference_loop(few))
    if not args.skip_numpy:
        add("NumPy engine, same designs", len(few), batch_run(few, options))
        add("NumPy engine, large batch, 1 chunk", len(jumpers), batch_run(jumpers, options))
        add("NumPy engine, large batch, 4 chunks", len(jumpers), batch_run(jumpers, options, chunks=4))
        add("NumPy engine, large batch, 4 chunks in this process (distributed.evaluate)", len(jumpers),
            serial_chunks_run(jumpers, options, chunks=4))
    add("C engine, 1 thread", len(jumpers), batch_run(jumpers, replace(options, engine="c")))
    add("C engine, 2 threads", len(jumpers), batch_run(jumpers, replace(options, engine="c", threads=2)))
    if args.baseline:
        import tempfile

        from baseline import baseline_library

        with tempfile.TemporaryDirectory(prefix="bench-baseline-") as work:
            old_lib = baseline_library(args.baseline, Path(work))
            add(f"C library of {args.baseline}, 1 thread", len(jumpers), library_run(old_lib, jumpers, options))
            add("C library of this checkout, 1 thread", len(jumpers),
                library_run(physics_library(), jumpers, options))
    anchor = numba_run(jumpers, options)
    if not isinstance(anchor, str):
        add("numba anchor (same DOP853 + kink stops)", len(jumpers), anchor)
    rate = {r["engine"]: r["designs_per_s"] for r in rows}
    c1 = rate["C engine, 1 thread"]
    numpy1 = rate.get("NumPy engine, large batch, 1 chunk", math.nan)
    result = {
        "rows": rows, "options": {"rtol": options.rtol, "atol": options.atol},
        "accuracy_reference": "C engine at rtol 1e-13, atol 1e-16",
        "numpy_over_reference": numpy1 / rate["reference release_jump loop (LSODA)"],
        "numpy_4_chunks_over_1_chunk": rate.get("NumPy engine, large batch, 4 chunks", math.nan) / numpy1,
        "c_over_numpy": c1 / numpy1,
        "numpy_4_serial_chunks_over_1_chunk": (rate.get("NumPy engine, large batch, 4 chunks in this process (distributed.evaluate)", math.nan)
                                               / numpy1),
        "c_over_baseline": (rate["C library of this checkout, 1 thread"] / rate[f"C library of {args.baseline}, 1 thread"]
                            if args.baseline else None),
        "c_2_threads_over_1": rate["C engine, 2 threads"] / c1,
        "c_over_numba": c1 / rate["numba anchor (same DOP853 + kink stops)"] if not isinstance(anchor, str) else None,
        "numba": anchor if isinstance(anchor, str) else "measured",
        "machine_parallelism": machine_parallelism(),
    }
    if args.dask:
        result["dask"] = dask_seconds(jumpers, options)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"rtol {options.rtol:g}, atol {options.atol:g}; errors against {result['accuracy_reference']}\n")
    print("| engine | designs | seconds | designs/s | max rel. airtime error | max rel. clearance error |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['engine']} | {r['designs']} | {r['seconds']:.3g} | {r['designs_per_s']:.4g} | "
              f"{r['max_rel_airtime']:.2g} | {r['max_rel_clearance']:.2g} |")
    print()
    if not args.skip_numpy:
        print(f"NumPy engine / reference loop: {result['numpy_over_reference']:.0f}x; "
              f"NumPy in 4 chunks / 1 chunk: {result['numpy_4_chunks_over_1_chunk']:.2f}x (4 calls), "
              f"{result['numpy_4_serial_chunks_over_1_chunk']:.2f}x (distributed.evaluate in this process); "
              f"C / NumPy: {result['c_over_numpy']:.1f}x")
    print(f"C in 2 threads / 1 thread: {result['c_2_threads_over_1']:.2f}x (two CPU-bound processes on this "
          f"machine: {result['machine_parallelism']:.2f}x one)")
    if result["c_over_baseline"] is not None:
        print(f"C library of this checkout / of {args.baseline}, same designs and tolerances: "
              f"{result['c_over_baseline']:.2f}x")
    if result["c_over_numba"] is not None:
        print(f"C / numba anchor, same tolerances: {result['c_over_numba']:.2f}x")
    else:
        print(f"numba anchor {result['numba']}")
    if "dask" in result:
        d = result["dask"]
        print(f"dask, {len(jumpers)} designs in chunks of {d['chunk_size']}: 1 worker {d['seconds'][1]:.2f} s, "
              f"2 workers {d['seconds'][2]:.2f} s, speed-up {d['speedup_1_to_2']:.2f}x")


if __name__ == "__main__":
    main()
