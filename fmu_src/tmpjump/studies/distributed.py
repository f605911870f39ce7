"""Running the batch engine over many designs: in chunks, in this process or on dask.distributed.

The designs are cut into chunks whose size depends only on the number of designs (never on
the number of workers), and each chunk is one call of
:func:`tmpjump.simulation.batch.evaluate_jumpers`. Because the batch engine's arithmetic is element-wise,
the same chunk gives bit-identical results in any process, so a run on a cluster equals the
serial run exactly.

* ``scheduler="tcp://host:8786"``: an existing dask cluster (``dask scheduler`` /
  ``dask worker``);
* ``workers=k``: a :class:`distributed.LocalCluster` of k worker processes (one thread each,
  over loopback), started for the run and closed after it;
* neither: a local cluster with one worker per core when there is more than one chunk, else
  the chunk runs in this process (starting workers would cost more than it saves).
"""

from __future__ import annotations

import math
import os
from contextlib import contextmanager
from typing import Callable, Iterator, Sequence, TypeVar

from tmpjump.simulation.batch import BatchEvaluation, BatchOptions, evaluate_jumpers
from tmpjump.model.jumper import Jumper
from tmpjump.errors import InvalidParameterError, TMPJumpError

DEFAULT_CHUNK_SIZE = 1000
"""Designs per chunk. The batch engine's cost per chunk is about a fixed 1.5 s plus 2 ms per
design (2 cores, measured in benchmarks/bench_batch.py), so chunks of about a thousand keep the
fixed part below half and the dask overhead (milliseconds per task) negligible."""

CONNECT_TIMEOUT = "10s"
"""How long to wait for a dask scheduler given by address."""

T = TypeVar("T")


def chunked(items: Sequence[T], chunk_size: int) -> list[list[T]]:
    """``items`` cut into consecutive chunks of ``chunk_size`` (the last one shorter)."""
    if not (isinstance(chunk_size, int) and chunk_size >= 1):
        raise InvalidParameterError("chunk_size", chunk_size, "an integer >= 1")
    return [list(items[i:i + chunk_size]) for i in range(0, len(items), chunk_size)]


def evaluate_chunk(jumpers: list[Jumper], options: BatchOptions, linear: bool = True,
                   progress: Callable[[float], None] | None = None) -> BatchEvaluation:
    """One chunk on the batch engine (the task a dask worker runs)."""
    return evaluate_jumpers(jumpers, options, linear=linear, progress=progress)


def default_workers() -> int:
    """Worker processes of the local default: one per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover (not Linux)
        return max(1, os.cpu_count() or 1)


@contextmanager
def local_client(workers: int) -> Iterator["distributed.Client"]:  # noqa: F821
    """A dask client on a fresh LocalCluster of ``workers`` processes (one thread each, loopback)."""
    from distributed import Client, LocalCluster

    if not (isinstance(workers, int) and workers >= 1):
        raise InvalidParameterError("workers", workers, "an integer >= 1")
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, silence_logs=40)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


@contextmanager
def remote_client(address: str) -> Iterator["distributed.Client"]:  # noqa: F821
    """A dask client connected to the scheduler at ``address``."""
    from distributed import Client

    try:
        client = Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        raise TMPJumpError(f"cannot connect to the dask scheduler at {address!r}: {exc}") from exc
    try:
        yield client
    finally:
        client.close()


def evaluate_on_client(client, chunks: list[list[Jumper]], options: BatchOptions,
                       progress: Callable[[int], None] | None = None, linear: bool = True) -> list[BatchEvaluation]:
    """Every chunk as one dask task on ``client``; results in chunk order."""
    from distributed import as_completed

    futures = [client.submit(evaluate_chunk, chunk, options, linear, pure=False) for chunk in chunks]
    order = {f.key: i for i, f in enumerate(futures)}
    results: list[BatchEvaluation | None] = [None] * len(chunks)
    for future in as_completed(futures):
        results[order[future.key]] = future.result()
        if progress is not None:
            progress(len(chunks[order[future.key]]))
    return results  # type: ignore[return-value]


def evaluate(
    jumpers: Sequence[Jumper],
    options: BatchOptions = BatchOptions(),
    *,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    progress: Callable[[int], None] | None = None,
    linear: bool = True,
) -> BatchEvaluation:
    """TMP and equivalent-linear release jumps of ``jumpers``, chunked, serial or on dask.

    Parameters
    ----------
    jumpers : sequence of Jumper
        Validated jumpers.
    options : BatchOptions
        Batch integrator settings.
    chunk_size : int
        Designs per task.
    scheduler : str, optional
        Address of an existing dask scheduler.
    workers : int, optional
        Start a LocalCluster of this many worker processes.
    serial : bool
        Run every chunk in this process (no dask).
    progress : callable, optional
        Called with the number of designs done: per chunk on dask, as their jumps end in this process.
    linear : bool
        Also jump with the equivalent linear springs (else their columns stay NaN).

    Returns
    -------
    BatchEvaluation
        In the order of ``jumpers``; identical, bit for bit, whichever way it ran.
    """
    if len(jumpers) == 0:
        raise InvalidParameterError("designs", "none", "at least one design")
    if scheduler is not None and workers is not None:
        raise InvalidParameterError("workers", workers, "either a scheduler address or a worker count, not both")
    chunks = chunked(list(jumpers), chunk_size)
    use_dask = scheduler is not None or workers is not None or (not serial and len(chunks) > 1)
    if serial or not use_dask:
        parts = []
        for chunk in chunks:  # in this process the bar moves as designs land
            parts.append(evaluate_chunk(chunk, options, linear, progress))
        return BatchEvaluation.concatenate(parts)
    if scheduler is not None:
        with remote_client(scheduler) as client:
            return BatchEvaluation.concatenate(evaluate_on_client(client, chunks, options, progress, linear))
    count = workers if workers is not None else min(default_workers(), len(chunks))
    with local_client(count) as client:
        return BatchEvaluation.concatenate(evaluate_on_client(client, chunks, options, progress, linear))


def chunk_count(n: int, chunk_size: int = DEFAULT_CHUNK_SIZE) -> int:
    """Number of chunks for n designs."""
    return math.ceil(n / chunk_size)
