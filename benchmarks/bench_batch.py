"""Throughput of the batch engine against the reference solver, side by side (designs per second).

Workload: random designs inside the parametric study's bounds (N, alpha, c, d, l, m), the
parametric-base creases, masses and eta, released at R_F = 0.75, each jumped with its TMP
bellow and with its equivalent linear spring (what ``tmpjump sweep`` does per design).

* reference: ``tmpjump.simulation.solver.release_jump`` (TMP + linear) once per design, in a loop;
* batch (NumPy): ``tmpjump.simulation.batch.evaluate_jumpers`` on the same designs, and on a large batch;
* C (if ``libtmpphysics.so`` builds): the same large batch with ``BatchOptions(engine="c")``;
* dask: the large batch in 4 chunks on a LocalCluster of 1 and of 2 worker processes
  (cluster start-up excluded).

Accuracy is the largest relative difference of airtime and clearance from the reference on the
designs run both ways. Run: ``python benchmarks/bench_batch.py [--designs 1000] [--reference 20]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from tmpjump.simulation.batch import BatchOptions, evaluate_jumpers
from tmpjump.studies.distributed import evaluate
from tmpjump.errors import TMPJumpError
from tmpjump.model.presets import preset_jumper
from tmpjump.simulation.solver import release_jump
from tmpjump.studies.sweep import StudyBase, random_points, study_bounds


def study_jumpers(n: int, seed: int) -> list:
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    return [base.jumper(p) for p in random_points(study_bounds(), n, seed)]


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


def batch_run(jumpers, options: BatchOptions) -> tuple[float, np.ndarray]:
    t0 = time.perf_counter()
    ev = evaluate_jumpers(jumpers, options)
    dt = time.perf_counter() - t0
    return dt, np.column_stack([ev.tmp.airtime, ev.tmp.clearance, ev.linear.airtime, ev.linear.clearance])


def c_engine(jumpers, options: BatchOptions) -> tuple[float, np.ndarray] | str:
    """The C engine (BatchOptions(engine="c")) on the same designs, or why it is not available."""
    from dataclasses import replace

    try:
        from tmpjump.simulation.batch_native import physics_library

        physics_library()  # compile outside the timed run
    except Exception as exc:  # noqa: BLE001 (report any build problem as "not available")
        return f"not available: {exc}"
    return batch_run(jumpers, replace(options, engine="c"))


def worst(a: np.ndarray, b: np.ndarray, columns) -> float:
    both = np.isfinite(a[:, columns]) & np.isfinite(b[:, columns])
    rel = np.abs(a[:, columns] - b[:, columns]) / np.abs(b[:, columns])
    return float(np.max(rel[both])) if np.any(both) else math.nan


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


def dask_speedup(jumpers, options: BatchOptions) -> dict:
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
    t0 = time.perf_counter()
    evaluate(jumpers, options, chunk_size=chunk, serial=True)
    serial = time.perf_counter() - t0
    return {"chunk_size": chunk, "seconds": out, "serial_seconds": serial, "speedup_1_to_2": out[1] / out[2],
            "machine_parallelism": machine_parallelism()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--designs", type=int, default=1000, help="designs of the large batch (default 1000)")
    ap.add_argument("--reference", type=int, default=20, help="designs run through the reference loop (default 20)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    options = BatchOptions()
    jumpers = study_jumpers(args.designs, args.seed)
    few = jumpers[:args.reference]

    t_ref, ref = reference_loop(few)
    t_few, got_few = batch_run(few, options)
    t_big, got_big = batch_run(jumpers, options)
    rows = [("reference release_jump loop", len(few), t_ref, len(few) / t_ref, "-", "-"),
            ("batch engine (NumPy), same designs", len(few), t_few, len(few) / t_few,
             worst(got_few, ref, [0, 2]), worst(got_few, ref, [1, 3])),
            ("batch engine (NumPy), large batch", len(jumpers), t_big, len(jumpers) / t_big,
             worst(got_big[:len(few)], ref, [0, 2]), worst(got_big[:len(few)], ref, [1, 3]))]
    c = c_engine(jumpers, options)
    c_note = c if isinstance(c, str) else ""
    if not isinstance(c, str):
        t_c, got_c = c
        rows.append(("batch engine (C library), large batch", len(jumpers), t_c, len(jumpers) / t_c,
                     worst(got_c[:len(few)], ref, [0, 2]), worst(got_c[:len(few)], ref, [1, 3])))
    result = {"rows": [dict(zip(("engine", "designs", "seconds", "designs_per_s", "max_rel_airtime",
                                 "max_rel_clearance"), r)) for r in rows],
              "speedup_large_batch_vs_reference": (len(jumpers) / t_big) / (len(few) / t_ref),
              "speedup_same_designs_vs_reference": (len(few) / t_few) / (len(few) / t_ref),
              "c_engine": c_note or "measured", "options": {"rtol": options.rtol, "atol": options.atol}}
    if not args.no_dask:
        result["dask"] = dask_speedup(jumpers, options)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print("| engine | designs | seconds | designs/s | max rel. airtime | max rel. clearance |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        cells = [f"{x:.4g}" if isinstance(x, float) else str(x) for x in r]
        print("| " + " | ".join(cells) + " |")
    print(f"\nbatch (large) / reference throughput: {result['speedup_large_batch_vs_reference']:.0f}x; "
          f"same {len(few)} designs: {result['speedup_same_designs_vs_reference']:.0f}x")
    if c_note:
        print(f"C engine {c_note}")
    if "dask" in result:
        d = result["dask"]
        print(f"dask, {len(jumpers)} designs in chunks of {d['chunk_size']}: in this process {d['serial_seconds']:.2f} s, "
              f"1 worker {d['seconds'][1]:.2f} s, 2 workers {d['seconds'][2]:.2f} s, speed-up {d['speedup_1_to_2']:.2f}x "
              f"(two CPU-bound processes on this machine: {d['machine_parallelism']:.2f}x one)")


if __name__ == "__main__":
    main()
