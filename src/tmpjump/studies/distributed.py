"""Running the batch engine over many designs: in chunks, in this process or on dask.distributed.

The designs are cut into chunks whose size depends only on the number of designs (never on
the number of workers), and each chunk is one call of
:func:`tmpjump.simulation.batch.evaluate_jumpers` on dask (in this process, consecutive chunks
share one call: :data:`SERIAL_BATCH_DESIGNS`). Because the batch engine's arithmetic is
element-wise, a design gives bit-identical results in any chunk and any process, so a run on a
cluster equals the serial run exactly.

* ``scheduler="tcp://host:8786"``: an existing dask cluster (``dask scheduler`` /
  ``dask worker``);
* ``workers=k``: a :class:`distributed.LocalCluster` of k worker processes (one thread each,
  over loopback), started for the run and closed after it;
* neither: a local cluster with one worker per core when there is more than one chunk, else
  the chunk runs in this process (starting workers would cost more than it saves).

A worker that dies during a run takes its running chunks with it; the scheduler runs them again
on the other workers, and since a chunk is a pure function of its designs the numbers are the
same. The run reports the lost worker (``notice``, :class:`RunReport`); its outputs are written
by the caller only once every chunk is in. With a :class:`~tmpjump.studies.checkpoint.Checkpoint`
each finished chunk is also kept on disk as it lands, and a rerun with ``resume`` computes only
the chunks it lacks.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence, TypeVar

from tmpjump.simulation.batch import BatchEvaluation, BatchOptions, evaluate_jumpers, resolve_options
from tmpjump.model.jumper import Jumper
from tmpjump.errors import InvalidParameterError, TMPJumpError
from tmpjump.studies.checkpoint import Checkpoint, fingerprint

if TYPE_CHECKING:  # dask is imported only when a sweep runs on it
    import distributed

DEFAULT_CHUNK_SIZE = 1000
"""Designs per chunk. The NumPy batch engine's cost per call is about a fixed 0.75 s plus 0.75 ms
per design (TMP + linear jump; one core of the 2-core development machine, measured with
``benchmarks/bench_batch.py --cost-model``): its
lock-step loop runs as many iterations as the slowest design needs, each at a cost that hardly
depends on the number of designs. Chunks of a thousand keep that fixed part near half of a dask
task and the dask overhead (milliseconds per task) negligible, and still give a 10,000-design
sweep ten tasks to spread over the workers. In this process chunks are not run one by one (see
:data:`SERIAL_BATCH_DESIGNS`)."""

SERIAL_BATCH_DESIGNS = 8000
"""In this process, without a checkpoint, consecutive chunks run as one batch of up to this many
designs (at least one chunk): by the cost model above, eight chunks of a thousand cost about 5 s
more one by one than together (12 s instead of 7 s). The numbers are the same bit for bit,
since a design's jump does not depend on the other designs of its batch. With a checkpoint every
chunk runs and is kept on its own, as it lands."""

CONNECT_TIMEOUT = "10s"
"""How long to wait for a dask scheduler given by address."""

POLL_SECONDS = 0.5
"""How often a run on dask looks for lost workers while it waits for chunks, s."""

WORKERLESS_TIMEOUT = 60.0
"""A run on a cluster that has had no worker for this long stops with an error, s."""

T = TypeVar("T")


def chunked(items: Sequence[T], chunk_size: int) -> list[list[T]]:
    """``items`` cut into consecutive chunks of ``chunk_size`` (the last one shorter)."""
    if not (isinstance(chunk_size, int) and chunk_size >= 1):
        raise InvalidParameterError("chunk_size", chunk_size, "an integer >= 1")
    return [list(items[i:i + chunk_size]) for i in range(0, len(items), chunk_size)]


def evaluate_chunk(jumpers: list[Jumper], options: BatchOptions, linear: bool = True,
                   progress: Callable[[int], None] | None = None) -> BatchEvaluation:
    """One chunk on the batch engine (the task a dask worker runs)."""
    return evaluate_jumpers(jumpers, options, linear=linear, progress=progress)


def default_workers() -> int:
    """Worker processes of the local default: one per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover (not Linux)
        return max(1, os.cpu_count() or 1)


@contextmanager
def _interrupt_ignored_while_starting() -> Iterator[None]:
    """Ignore Ctrl-C while a local cluster starts, so that its worker processes ignore it for good.

    A Ctrl-C at the terminal signals every process of the foreground group, dask's workers too,
    and each would print its own KeyboardInterrupt traceback. A process inherits an ignored signal
    (a blocked one would not do: multiprocessing's spawn resets the signal mask), so workers
    started while SIGINT is ignored never see one; the interrupt reaches only this process, which
    closes the cluster and with it the workers. Ignoring also keeps a LocalCluster from being
    interrupted half-way (it could not be closed, and dask's exit hook would print a traceback).
    The cost: a Ctrl-C in the seconds the cluster takes to start is lost (holding it is not
    possible: a blocked, ignored SIGINT goes to one of NumPy's BLAS threads and is dropped).
    Only in the main thread, where Python handles signals.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)


WORKER_CONFIG: dict[str, Any] = {"distributed.worker.profile.enabled": False}
"""The dask configuration of the workers tmpjump starts. A worker's statistical profiler samples
the running task's stack every 10 ms, in a thread of its own: on a C-engine sweep with two workers
on two cores it cost 30 % of the run's wall time (16,000 designs: 3.47 s with it, 2.66 s without;
benchmarks/README.md). Workers started by hand can be given the same with the environment variable
``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``."""
WORKER_ENVIRONMENT: dict[str, str] = {"DASK_" + key.upper().replace(".", "__"): str(value)
                                      for key, value in WORKER_CONFIG.items()}
""":data:`WORKER_CONFIG` as the environment of a ``dask worker`` process (dask's naming: ``DASK_``,
the keys upper case, ``__`` between levels)."""


@contextmanager
def local_client(workers: int) -> Iterator["distributed.Client"]:
    """A dask client on a fresh LocalCluster of ``workers`` processes (one thread each, loopback)."""
    from distributed import Client, LocalCluster

    if not (isinstance(workers, int) and workers >= 1):
        raise InvalidParameterError("workers", workers, "an integer >= 1")
    import dask

    # Without the workers' statistical profiler (WORKER_CONFIG): the nannies hand this config to the
    # worker processes they start.
    with _interrupt_ignored_while_starting(), dask.config.set(WORKER_CONFIG):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


@contextmanager
def remote_client(address: str) -> Iterator["distributed.Client"]:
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


@dataclass
class RunReport:
    """What happened during a run, for the progress bar and the final report.

    Attributes
    ----------
    where : str
        ``"this process"``, ``"local cluster of k workers"`` or ``"scheduler ADDRESS"``.
    chunks : int
        Chunks of the run.
    from_checkpoint : int
        Chunks taken from a checkpoint instead of computed.
    computed : int
        Chunks computed in this run.
    workers_lost : list of str
        Addresses of dask workers that left the cluster unexpectedly during the run.
    rescheduled : list of int
        Chunks that were running on a lost worker and were computed again elsewhere.
    checkpoint_rejected : dict of int or None to str
        Records of the checkpoint that could not be used (by the chunk they claim, None where they
        claim none), with the reason; those chunks were computed again.
    """

    where: str = ""
    chunks: int = 0
    from_checkpoint: int = 0
    computed: int = 0
    workers_lost: list[str] = field(default_factory=list)
    rescheduled: list[int] = field(default_factory=list)
    checkpoint_rejected: dict[int | None, str] = field(default_factory=dict)

    def summary(self) -> str:
        """One line for the final report."""
        text = f"{self.chunks} chunk{'s' * (self.chunks != 1)} {self.where}"
        if self.from_checkpoint:
            text += f", {self.from_checkpoint} of them from the checkpoint"
        if self.checkpoint_rejected:
            n = len(self.checkpoint_rejected)
            text += f", {n} record{'s' * (n > 1)} of the checkpoint not used (computed again)"
        if self.workers_lost:
            n = len(self.workers_lost)
            text += (f"; {n} dask worker{'s' * (n > 1)} lost during the run ({', '.join(self.workers_lost)}), "
                     f"{len(self.rescheduled)} chunk{'s' * (len(self.rescheduled) != 1)} recomputed elsewhere")
        return text

    def to_dict(self) -> dict:
        return {"where": self.where, "chunks": self.chunks, "from_checkpoint": self.from_checkpoint,
                "computed": self.computed, "workers_lost": list(self.workers_lost),
                "rescheduled_chunks": sorted(self.rescheduled),
                "checkpoint_rejected": [{"chunk": i, "reason": r} for i, r in self.checkpoint_rejected.items()]}


class _LostWorkers:
    """The scheduler's unexpected worker removals (its "all" event topic) during a run.

    Removals arrive live through a topic subscription (the handler runs on the client's event-loop
    thread; :meth:`take` hands them to the caller's thread). An event can arrive after the last
    chunk, so :meth:`take` with ``final=True`` also reads the scheduler's event log since the run
    started; each worker is reported once.
    """

    def __init__(self, client, keys: dict[str, int]) -> None:
        self._client = client
        self._keys = keys
        self._lock = threading.Lock()
        self._events: list[tuple[str, list[int]]] = []
        self._seen: set[str] = set()
        try:  # the scheduler's clock, against which its event log is stamped
            self._start = float(client.run_on_scheduler(time.time))
        except Exception:  # a scheduler that refuses to run functions: this machine's clock
            self._start = time.time()
        client.subscribe_topic("all", self._handle)

    def _event(self, message) -> tuple[str, list[int]] | None:
        if not isinstance(message, dict) or message.get("action") != "remove-worker" or message.get("expected"):
            return None
        chunks = sorted(self._keys[k] for k in message.get("processing-tasks", ()) if k in self._keys)
        return str(message.get("worker", "?")), chunks

    def _handle(self, event) -> None:
        found = self._event(event[1] if isinstance(event, tuple) else event)
        if found is not None:
            with self._lock:
                self._events.append(found)

    def take(self, final: bool = False) -> list[tuple[str, list[int]]]:
        """The removals not reported yet (``final``: also those only in the scheduler's log)."""
        if final:
            with suppress(Exception):
                for stamp, message in self._client.get_events("all"):
                    found = self._event(message)
                    if found is not None and stamp >= self._start:
                        with self._lock:
                            self._events.append(found)
        with self._lock:
            events, self._events = self._events, []
        out = [e for e in events if e[0] not in self._seen]
        self._seen.update(w for w, _ in out)
        return out

    def close(self) -> None:
        with suppress(Exception):  # the client may already be closing
            self._client.unsubscribe_topic("all")


def _report_lost(events: list[tuple[str, list[int]]], report: RunReport | None,
                 notice: Callable[[str], None] | None) -> None:
    for worker, chunk_ids in events:
        if report is not None:
            report.workers_lost.append(worker)
            report.rescheduled.extend(chunk_ids)
        if notice is not None:
            which = ", ".join(map(str, chunk_ids)) or "none"
            notice(f"dask worker {worker} lost; its running chunks ({which}) went to the other workers")


def evaluate_on_client(client, chunks: list[list[Jumper]], options: BatchOptions,
                       progress: Callable[[int], None] | None = None, linear: bool = True, *,
                       indices: Sequence[int] | None = None,
                       on_result: Callable[[int, BatchEvaluation], None] | None = None,
                       report: RunReport | None = None,
                       notice: Callable[[str], None] | None = None) -> list[BatchEvaluation]:
    """Every chunk as one dask task on ``client``; results in chunk order.

    A worker that dies takes its running tasks with it; the scheduler gives them to the other
    workers (a chunk is a pure function of its designs, so a rerun returns the same numbers).
    Each result is fetched once and its future released at once, so a worker lost later never
    forces a finished chunk to be recomputed. Lost workers are reported through ``notice`` and
    ``report``; a chunk whose workers keep dying fails the run with a clear error.

    Parameters
    ----------
    indices : sequence of int, optional
        The chunks' numbers in the whole run (for ``on_result`` and the report); default 0, 1, ...
    on_result : callable, optional
        Called as ``on_result(index, evaluation)`` as each chunk lands (the checkpoint).
    """
    from distributed import KilledWorker, wait
    from distributed import TimeoutError as WaitTimeout

    indices = list(range(len(chunks))) if indices is None else list(indices)
    futures = {client.submit(evaluate_chunk, chunk, options, linear, pure=False): k for k, chunk in enumerate(chunks)}
    lost = _LostWorkers(client, {f.key: indices[k] for f, k in futures.items()})
    results: list[BatchEvaluation | None] = [None] * len(chunks)
    workerless_since: float | None = None
    try:
        pending = set(futures)
        while pending:
            try:
                done, pending = wait(pending, timeout=POLL_SECONDS, return_when="FIRST_COMPLETED")
            except WaitTimeout:
                done = set()
            for future in done:
                k = futures[future]
                try:
                    results[k] = future.result()
                except KilledWorker as exc:
                    raise TMPJumpError(f"chunk {indices[k]} was running on {exc.allowed_failures + 1} dask workers "
                                       "that all died: the run stops (a design may crash or exhaust a worker's "
                                       "memory)") from None
                future.release()
                if on_result is not None:
                    on_result(indices[k], results[k])  # type: ignore[arg-type]
                if progress is not None:
                    progress(len(chunks[k]))
            _report_lost(lost.take(final=not pending), report, notice)
            # a chunk that just landed had a worker: ask the scheduler for its workers only after a
            # wait without results (a round trip that serialises every worker's metrics, per chunk else)
            if pending and not done and not client.scheduler_info(n_workers=-1).get("workers"):
                workerless_since = workerless_since or time.monotonic()
                if time.monotonic() - workerless_since > WORKERLESS_TIMEOUT:
                    raise TMPJumpError(f"the dask cluster has had no workers for {WORKERLESS_TIMEOUT:g} s: "
                                       f"{len(pending)} chunks cannot run")
            else:
                workerless_since = None
    finally:
        lost.close()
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
    checkpoint: Checkpoint | None = None,
    report: RunReport | None = None,
    notice: Callable[[str], None] | None = None,
) -> BatchEvaluation:
    """TMP and equivalent-linear release jumps of ``jumpers``, chunked, serial or on dask.

    Parameters
    ----------
    jumpers : sequence of Jumper
        Validated jumpers.
    options : BatchOptions
        Batch integrator settings. ``engine="auto"`` is decided in this process
        (:func:`tmpjump.simulation.batch.resolve_options`): a worker runs the C engine from its own
        installation (the prebuilt library of its platform) when this process does.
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
    checkpoint : Checkpoint, optional
        Record each finished chunk there, and take the chunks it already holds (``resume``).
    report : RunReport, optional
        Filled with where the run went, chunks resumed, workers lost.
    notice : callable, optional
        Called with a line of text when something happens that the user should know (a lost worker).

    Returns
    -------
    BatchEvaluation
        In the order of ``jumpers``; identical, bit for bit, whichever way it ran.
    """
    if len(jumpers) == 0:
        raise InvalidParameterError("designs", "none", "at least one design")
    if scheduler is not None and workers is not None:
        raise InvalidParameterError("workers", workers, "either a scheduler address or a worker count, not both")
    report = report if report is not None else RunReport()
    options = resolve_options(options)  # "auto" decided here: every chunk on every worker runs one engine
    chunks = chunked(list(jumpers), chunk_size)
    report.chunks = len(chunks)
    done: dict[int, BatchEvaluation] = {}
    if checkpoint is not None:
        done = checkpoint.start(fingerprint(jumpers, options, chunk_size, linear), chunks, linear)
        report.checkpoint_rejected = dict(checkpoint.last_resume.rejected)
        for line in checkpoint.last_resume.notes():
            if notice is not None:
                notice(line)
    report.from_checkpoint = len(done)
    if progress is not None and done:
        progress(sum(len(chunks[i]) for i in done))
    todo = [i for i in range(len(chunks)) if i not in done]
    report.computed = len(todo)

    def landed(i: int, ev: BatchEvaluation) -> None:
        done[i] = ev
        if checkpoint is not None:
            checkpoint.add(i, ev)

    use_dask = scheduler is not None or workers is not None or (not serial and len(todo) > 1)
    if serial or not use_dask:
        report.where = "in this process"
        groups = [[i] for i in todo] if checkpoint is not None else serial_batches(todo, [len(c) for c in chunks])
        for group in groups:  # in this process the bar moves as designs land
            ev = evaluate_chunk([j for i in group for j in chunks[i]], options, linear, progress)
            start = 0
            for i in group:
                size = len(chunks[i])
                landed(i, ev if len(group) == 1 else ev.part(start, start + size))
                start += size
    elif todo:
        kw: dict[str, Any] = dict(indices=todo, on_result=landed, report=report, notice=notice)
        if scheduler is not None:
            report.where = f"on the dask scheduler {scheduler}"
            with remote_client(scheduler) as client:
                evaluate_on_client(client, [chunks[i] for i in todo], options, progress, linear, **kw)
        else:
            count = workers if workers is not None else min(default_workers(), len(todo))
            report.where = f"on a local dask cluster of {count} worker{'s' * (count > 1)}"
            with local_client(count) as client:
                evaluate_on_client(client, [chunks[i] for i in todo], options, progress, linear, **kw)
    return BatchEvaluation.concatenate([done[i] for i in range(len(chunks))])


def serial_batches(todo: Sequence[int], sizes: Sequence[int], limit: int = SERIAL_BATCH_DESIGNS) -> list[list[int]]:
    """The chunks ``todo`` (in order) grouped into batches of at most ``limit`` designs (at least one chunk each).

    ``sizes[i]`` is the number of designs of chunk i. Only the sizes decide (never the workers).
    """
    groups: list[list[int]] = []
    total = 0
    for i in todo:
        if groups and total + sizes[i] <= limit:
            groups[-1].append(i)
            total += sizes[i]
        else:
            groups.append([i])
            total = sizes[i]
    return groups
