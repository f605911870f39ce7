"""Designs per second through a real dask scheduler with 1 and 2 workers, next to the in-process engine.

The cluster is :class:`tmpjump.studies.loopback_cluster.LoopbackCluster`: ``dask scheduler`` and
``dask worker`` processes (one thread each, no nanny) on 127.0.0.1. Each configuration is warmed up
with one chunk (imports, the C library's compilation on each worker), then timed on the same random
designs of the study's bounds; every run's results are checked to equal the in-process run's exactly.
The machine's own parallelism (usable cores, load average) is printed beside the numbers: on a shared,
loaded machine, read the ratios of one run, not the absolute rates.

    python benchmarks/bench_cluster.py [--designs 400] [--chunk-size 50] [--engine numpy|c] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np

from tmpjump.model.presets import preset_jumper
from tmpjump.simulation.batch import BatchEvaluation, BatchOptions
from tmpjump.studies.distributed import chunked, default_workers, evaluate, evaluate_on_client, local_client
from tmpjump.studies.loopback_cluster import LoopbackCluster
from tmpjump.studies.sweep import StudyBase, random_points, study_bounds


def same(a, b) -> bool:
    return all(np.array_equal(getattr(a.tmp, k), getattr(b.tmp, k), equal_nan=True) and
               np.array_equal(getattr(a.linear, k), getattr(b.linear, k), equal_nan=True)
               for k in ("airtime", "clearance")) and a.error == b.error


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=400)
    parser.add_argument("--chunk-size", type=int, default=50)
    parser.add_argument("--engine", choices=("numpy", "c"), default="numpy")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    options = BatchOptions(engine=args.engine)
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    jumpers = [base.jumper(p) for p in random_points(study_bounds(), args.designs, seed=16)]
    warm = jumpers[:min(len(jumpers), args.chunk_size)]
    rows = []

    evaluate(warm, options, chunk_size=args.chunk_size, serial=True)
    t = time.perf_counter()
    reference = evaluate(jumpers, options, chunk_size=args.chunk_size, serial=True)
    serial_s = time.perf_counter() - t
    rows.append(("in-process engine (serial, this process)", serial_s))

    cores = default_workers()
    if args.engine == "c" and cores > 1:  # the C engine's own threads: the machine's parallelism in-process
        threaded = BatchOptions(engine="c", threads=cores)
        t = time.perf_counter()
        got = evaluate(jumpers, threaded, chunk_size=args.chunk_size, serial=True)
        elapsed = time.perf_counter() - t
        assert same(got, reference), "the threaded C engine differs from the in-process run"
        rows.append((f"in-process C engine, {cores} threads", elapsed))

    with local_client(cores) as client:  # the default without --scheduler: a LocalCluster, one worker per core
        chunks = chunked(jumpers, args.chunk_size)
        evaluate_on_client(client, chunks[:cores], options)  # warm every worker
        t = time.perf_counter()
        got = BatchEvaluation.concatenate(evaluate_on_client(client, chunks, options))
        elapsed = time.perf_counter() - t
        assert same(got, reference), "a local-cluster run differs from the in-process run"
        rows.append((f"local dask cluster (the default), {cores} workers, started beforehand", elapsed))

    for workers in (1, 2):
        with tempfile.TemporaryDirectory(prefix="bench-cluster-") as work, LoopbackCluster(work, workers) as cluster:
            # warm every worker: one chunk per worker
            evaluate(jumpers[:args.chunk_size * workers], options, chunk_size=args.chunk_size,
                     scheduler=cluster.address)
            t = time.perf_counter()
            got = evaluate(jumpers, options, chunk_size=args.chunk_size, scheduler=cluster.address)
            elapsed = time.perf_counter() - t
            assert same(got, reference), "a cluster run differs from the in-process run"
            rows.append((f"real dask scheduler, {workers} worker{'s' * (workers > 1)}", elapsed))

    load = os.getloadavg()
    out = {"designs": args.designs, "chunk_size": args.chunk_size, "engine": args.engine,
           "usable_cores": cores, "load_average_1_5_15": load,
           "runs": [{"how": how, "seconds": s, "designs_per_s": args.designs / s, "vs_in_process": serial_s / s}
                    for how, s in rows]}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{args.designs} designs, chunks of {args.chunk_size}, engine {args.engine}; "
          f"{out['usable_cores']} usable cores, load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} "
          "(a shared machine: compare the ratios of one run)")
    print("| how | s | designs/s | vs in-process |\n|---|---|---|---|")
    for r in out["runs"]:
        print(f"| {r['how']} | {r['seconds']:.2f} | {r['designs_per_s']:.1f} | {r['vs_in_process']:.2f} |")


if __name__ == "__main__":
    main()
