"""Scaling of ``tmpjump sweep`` with the default engine: a real dask scheduler with 1 and 2 workers
against in-process runs with 1 and 2 threads, on the same random designs, in one run.

Every configuration runs the user's command, ``tmpjump sweep --samples N --seed S`` (through
:func:`tmpjump.cli.main` in this process, without a progress bar), with only its execution flags
changed: ``--serial`` (one thread), ``--serial --threads 2``, ``--scheduler ADDRESS`` of a
:class:`tmpjump.studies.loopback_cluster.LoopbackCluster` (``dask scheduler`` and ``dask worker``
processes, one thread each, no nanny, 127.0.0.1) with 1 and then 2 workers. Each row gives the
whole command's time and the part of it spent in the batch evaluation
(:func:`tmpjump.studies.distributed.evaluate`: chunks, engine, dask), the CPU time of the whole
command summed over this process, the scheduler and the workers, and on dask where the workers'
time went (the scheduler's task stream: computing, deserialising the chunks, idle). Every run's CSV
must equal the in-process run's byte for byte.

Beside them, the machine's own two-process ratio: the in-process evaluation of all designs in one
fresh process, then of half of them in each of two processes started together (each warmed up
first, then released at once); the ratio is the one's time over the slower of the two. On a
shared, loaded machine read the ratios of one run, and the load printed with them.

    python benchmarks/bench_cluster.py [--designs 16000] [--seed 16] [--chunk-size 1000] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tmpjump.cli import main as tmpjump_main
from tmpjump.simulation.batch import BatchOptions, engine_report
from tmpjump.studies import distributed as dist
from tmpjump.studies import sweep as sweep_module
from tmpjump.studies.distributed import DEFAULT_CHUNK_SIZE, default_workers
from tmpjump.studies.loopback_cluster import LoopbackCluster


class EvaluationClock:
    """Wraps the sweep's call of :func:`tmpjump.studies.distributed.evaluate` to time it."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._real = sweep_module.evaluate

    def __enter__(self) -> "EvaluationClock":
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return self._real(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - start

        sweep_module.evaluate = timed
        return self

    def __exit__(self, *exc: object) -> None:
        sweep_module.evaluate = self._real


def run_sweep(args: argparse.Namespace, execution: list[str], csv: Path) -> tuple[float, float]:
    """``tmpjump sweep`` with these execution flags; returns (whole command, evaluation) seconds."""
    argv = ["sweep", "--samples", str(args.designs), "--seed", str(args.seed), "--chunk-size",
            str(args.chunk_size), "--no-progress", "--csv", str(csv), *execution]
    with EvaluationClock() as clock, contextlib.redirect_stdout(io.StringIO()):
        start = time.perf_counter()
        status = tmpjump_main(argv)
        total = time.perf_counter() - start
    if status != 0:
        raise SystemExit(f"tmpjump {' '.join(argv)} failed with status {status}")
    return total, clock.seconds


def cpu_seconds(pids: dict[str, int]) -> dict[str, float]:
    """CPU time (user + system) used so far by this process (``"this process"``) and by the processes
    ``pids`` (name -> pid), s (Linux /proc).

    On a machine shared with other work, wall times depend on the share of the cores the run gets;
    CPU times do not: they show what the dask layer costs on top of the engine's own work.
    """
    usage = resource.getrusage(resource.RUSAGE_SELF)
    out = {"this process": usage.ru_utime + usage.ru_stime}
    tick = os.sysconf("SC_CLK_TCK")
    for name, pid in pids.items():
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        out[name] = (int(fields[11]) + int(fields[12])) / tick  # utime, stime: fields 14 and 15 of stat(5)
    return out


def cpu_used(before: dict[str, float], after: dict[str, float]) -> dict[str, float]:
    return {name: after[name] - before[name] for name in after}


def task_stream_summary(stream: list[dict], workers: int, wall: float) -> dict:
    """Where the workers' time went during ``wall`` seconds: computing, deserialising, idle (s, summed)."""
    spent = {"compute": 0.0, "deserialize": 0.0, "transfer": 0.0}
    for task in stream:
        for part in task.get("startstops", ()):
            action = part.get("action")
            if action in spent:
                spent[action] += part["stop"] - part["start"]
    spent["idle"] = max(0.0, workers * wall - sum(spent.values()))
    spent["tasks"] = len(stream)
    return spent


# -- the machine's two-process ratio ----------------------------------------------------------------
CHILD = """
import sys, time
from tmpjump.model.presets import preset_jumper
from tmpjump.simulation.batch import BatchOptions
from tmpjump.studies.distributed import evaluate
from tmpjump.studies.sweep import StudyBase, random_points, study_bounds
n, seed, start, stop, chunk = map(int, sys.argv[1:6])
base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
jumpers = [base.jumper(p) for p in random_points(study_bounds(), n, seed)][start:stop]
evaluate(jumpers[:chunk], BatchOptions(), chunk_size=chunk, serial=True)  # warm: the library, the caches
print("ready", flush=True)
sys.stdin.readline()
t = time.perf_counter()
evaluate(jumpers, BatchOptions(), chunk_size=chunk, serial=True)
print(time.perf_counter() - t, flush=True)
"""


def processes_at_once(args: argparse.Namespace, parts: list[tuple[int, int]]) -> list[float]:
    """Each (start, stop) slice of the designs evaluated in its own process, all released together."""
    children = [subprocess.Popen([sys.executable, "-c", CHILD, str(args.designs), str(args.seed), str(a), str(b),
                                  str(args.chunk_size)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
                for a, b in parts]
    for child in children:
        assert child.stdout.readline().strip() == "ready"
    for child in children:
        child.stdin.write("go\n")
        child.stdin.flush()
    seconds = [float(child.stdout.readline()) for child in children]
    for child in children:
        child.wait()
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=16_000)
    parser.add_argument("--seed", type=int, default=16)
    parser.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    from distributed import get_task_stream

    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="bench-cluster-") as work_dir:
        work = Path(work_dir)
        reference = work / "serial.csv"
        run_sweep(argparse.Namespace(**{**vars(args), "designs": args.chunk_size}), ["--serial"],
                  work / "warm.csv")  # the library loaded, the modules imported
        for how, flags in (("in-process, 1 thread (--serial)", ["--serial"]),
                           ("in-process, 2 threads (--serial --threads 2)", ["--serial", "--threads", "2"])):
            csv = reference if not rows else work / "threads.csv"
            cpu = cpu_seconds({})
            total, evaluation = run_sweep(args, flags, csv)
            cpu = cpu_used(cpu, cpu_seconds({}))
            assert csv.read_bytes() == reference.read_bytes(), f"{how}: other results than the serial run"
            rows.append({"how": how, "seconds": total, "evaluation_s": evaluation, "cpu_s": cpu})
        for workers in (1, 2):
            with LoopbackCluster(work / f"dask{workers}", workers) as cluster, cluster.client() as client:
                # warm every worker (imports, its library) with one chunk each
                dist.evaluate_on_client(client, _warm_chunks(args, workers), BatchOptions())
                csv = work / f"dask{workers}.csv"
                pids = {"scheduler": cluster.scheduler.pid,
                        **{f"worker {k + 1}": w.pid for k, w in enumerate(cluster.workers)}}
                with get_task_stream(client=client) as stream:
                    cpu = cpu_seconds(pids)
                    total, evaluation = run_sweep(args, ["--scheduler", cluster.address], csv)
                    cpu = cpu_used(cpu, cpu_seconds(pids))
                assert csv.read_bytes() == reference.read_bytes(), f"{workers} workers: other results than serial"
                rows.append({"how": f"real dask scheduler, {workers} worker{'s' * (workers > 1)} (--scheduler)",
                             "seconds": total, "evaluation_s": evaluation, "cpu_s": cpu,
                             "workers_time_s": task_stream_summary(stream.data, workers, evaluation)})
    half = args.designs // 2
    one = processes_at_once(args, [(0, args.designs)])[0]
    two = processes_at_once(args, [(0, half), (half, args.designs)])
    base = rows[0]["evaluation_s"]
    for r in rows:
        r["designs_per_s"] = args.designs / r["evaluation_s"]
        r["speedup_vs_1_thread"] = base / r["evaluation_s"]
    load = os.getloadavg()
    out = {"designs": args.designs, "seed": args.seed, "chunk_size": args.chunk_size, "engine": engine_report(),
           "usable_cores": default_workers(), "load_average_1_5_15": load,
           "uptime": subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip(),
           "two_process_ratio": one / max(two), "one_process_s": one, "two_processes_s": two, "runs": rows}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{args.designs} designs (seed {args.seed}), chunks of {args.chunk_size}; {out['engine']}")
    print(f"{out['usable_cores']} usable cores; at the end: {out['uptime']}")
    print("| how | whole sweep, s | evaluation, s | designs/s | vs 1 thread | CPU s: this process / scheduler / "
          "workers | workers' wall time: compute / deserialise / idle, s |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        w = r.get("workers_time_s")
        spent = f"{w['compute']:.1f} / {w['deserialize']:.2f} / {w['idle']:.1f} ({w['tasks']} tasks)" if w else ""
        print(f"| {r['how']} | {r['seconds']:.1f} | {r['evaluation_s']:.1f} | {r['designs_per_s']:.0f} | "
              f"{r['speedup_vs_1_thread']:.2f} | {cpu_text(r['cpu_s'])} | {spent} |")
    print(f"machine's two-process ratio: {out['two_process_ratio']:.2f} (all designs in one process {one:.1f} s; "
          f"half in each of two at once {two[0]:.1f} s and {two[1]:.1f} s)")


def cpu_text(cpu: dict[str, float]) -> str:
    workers = [f"{v:.1f}" for k, v in cpu.items() if k.startswith("worker")]
    parts = [f"{cpu['this process']:.1f}"] + ([f"{cpu['scheduler']:.1f}", " + ".join(workers)] if workers else [])
    return " / ".join(parts)


def _warm_chunks(args: argparse.Namespace, workers: int) -> list[list]:
    """One small chunk per worker of the sweep's first designs."""
    from tmpjump.model.presets import preset_jumper
    from tmpjump.studies.sweep import StudyBase, random_points, study_bounds

    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    jumpers = [base.jumper(p) for p in random_points(study_bounds(), 20 * workers, args.seed)]
    return [jumpers[20 * k:20 * (k + 1)] for k in range(workers)]


if __name__ == "__main__":
    main()
