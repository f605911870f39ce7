"""Flags shared by the study commands (sweep, optimize, calibrate): batch tolerances, execution, outputs."""

from __future__ import annotations

import argparse
import os
import sys
from contextlib import contextmanager
from typing import Iterator

from tmpjump.simulation.batch import ENGINES, BatchOptions, resolve_options
from tmpjump.studies.distributed import DEFAULT_CHUNK_SIZE
from tmpjump.studies.sweep import MAX_STUDY_POINTS
from tmpjump.errors import InvalidParameterError
from tmpjump.model.presets import preset_experiment


def add_batch_arguments(parser: argparse.ArgumentParser) -> None:
    """``--rtol`` / ``--atol`` of the batch engine."""
    group = parser.add_argument_group("batch engine")
    defaults = BatchOptions()
    group.add_argument("--rtol", type=float, default=defaults.rtol,
                       help=f"relative tolerance of the batch integrator (default {defaults.rtol:g})")
    group.add_argument("--atol", type=float, default=defaults.atol,
                       help=f"absolute tolerance, m and m/s (default {defaults.atol:g})")
    group.add_argument("--engine", choices=ENGINES, default=defaults.engine,
                       help="auto (default): the native C release jump where its library loads (prebuilt "
                            "in the package for the FMUs' platforms; 'tmpjump --version' says which), else "
                            "numpy with a note; numpy: the vectorised NumPy integrator; c: the C engine or "
                            "an error")
    group.add_argument("--threads", type=int, default=None,
                       help=f"C engine: threads per batch, 1 to {MAX_THREADS} (default {defaults.threads})")


MAX_THREADS = 256
"""Largest --threads (a batch is split into this many row blocks at most)."""


def batch_options(args: argparse.Namespace) -> BatchOptions:
    """The batch options of the flags (validated; ``auto`` replaced by the engine that runs, for the
    record; ``--threads`` only where the C engine runs)."""
    threads = BatchOptions().threads
    if args.threads is not None:
        threads = check_count("--threads", args.threads, 1, MAX_THREADS)
    options = resolve_options(BatchOptions(rtol=args.rtol, atol=args.atol, engine=args.engine, threads=threads))
    if args.threads is not None and options.engine != "c":
        raise InvalidParameterError("--threads", args.threads, "only with the C engine (--engine c, or auto where "
                                    "its library loads): the NumPy engine runs in one thread")
    return options


def add_execution_arguments(parser: argparse.ArgumentParser) -> None:
    """Where the batches run: ``--scheduler``, ``--workers``, ``--serial``, ``--chunk-size``."""
    group = parser.add_argument_group("execution (dask.distributed)")
    where = group.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="run on an existing dask cluster (e.g. tcp://10.0.0.5:8786)")
    where.add_argument("--workers", type=int, default=None,
                       help="start a local cluster of this many worker processes (default: one per core "
                            "when the study has more than one chunk)")
    where.add_argument("--serial", action="store_true", help="run every chunk in this process, no dask")
    group.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE,
                       help=f"designs per dask task (default {DEFAULT_CHUNK_SIZE})")
    group.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def check_count(flag: str, value: int, low: int, high: int, what: str = "") -> int:
    """``value`` if ``low <= value <= high``, else InvalidParameterError naming the flag and the range."""
    if not low <= value <= high:
        raise InvalidParameterError(flag, value, f"an integer, at least {low:,} and at most {high:,}"
                                    + (f" ({what})" if what else ""))
    return value


MAX_SEED = 2**32 - 1
"""Largest random seed (scipy's differential_evolution seeds a 32-bit generator; one range for all)."""


def check_seed(flag: str, value: int, high: int | None = None) -> int:
    """A random seed: an integer >= 0 (numpy refuses negative seeds), at most ``high`` if given."""
    if value < 0 or (high is not None and value > high):
        raise InvalidParameterError(flag, value, "an integer >= 0" + (f" and <= {high}" if high is not None else ""))
    return value


WORKERS_PER_CORE = 4
"""Local dask worker processes per core at most (each is a Python process of ~100 MB)."""


def max_local_workers() -> int:
    """The largest --workers for a local cluster on this machine."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def execution(args: argparse.Namespace) -> dict:
    """Keyword arguments of :func:`tmpjump.studies.distributed.evaluate` from the flags."""
    most = max_local_workers()
    if args.workers is not None and not 1 <= args.workers <= most:
        raise InvalidParameterError("--workers", args.workers, f"1 to {most} local worker processes "
                                    f"({WORKERS_PER_CORE} per core here; a larger cluster: --scheduler)")
    if not 1 <= args.chunk_size <= MAX_STUDY_POINTS:
        raise InvalidParameterError("--chunk-size", args.chunk_size, f"an integer from 1 to {MAX_STUDY_POINTS:,}")
    return {"scheduler": args.scheduler, "workers": args.workers, "serial": args.serial,
            "chunk_size": args.chunk_size}


class Progress:
    """A progress bar's ``update`` (call it with designs done) and ``notice`` (a line of news).

    A notice is printed on stderr as a ``warning:`` line (also without a terminal) and counted in
    the bar's postfix, e.g. "1 worker lost".
    """

    def __init__(self, bar) -> None:
        self._bar = bar
        self.notices: list[str] = []

    def __call__(self, n: float) -> None:
        self._bar.update(n)

    def notice(self, text: str) -> None:
        from tqdm import tqdm

        self.notices.append(text)
        lost = sum("lost" in t for t in self.notices)
        if lost:
            self._bar.set_postfix_str(f"{lost} worker{'s' * (lost > 1)} lost")
        tqdm.write(f"warning: {text}", file=sys.stderr)


@contextmanager
def progress_bar(total: int, enabled: bool, what: str = "design") -> Iterator[Progress]:
    """A tqdm bar on stderr (shown on a terminal only); yields its :class:`Progress`."""
    from tqdm import tqdm

    bar = tqdm(total=total, unit=what, disable=None if enabled else True, leave=False, dynamic_ncols=True)
    try:
        yield Progress(bar)
    finally:
        bar.close()


def release_from_args(args: argparse.Namespace) -> tuple[str, float]:
    """How far each design is compressed: ``("folding_ratio", R_F)`` or ``("compression", mm)``.

    The flags ``--folding-ratio`` / ``--compression-mm``, else the preset's choice, else R_F = 0.75.
    """
    if getattr(args, "compression_mm", None) is not None:
        return ("compression", float(args.compression_mm))
    if getattr(args, "folding_ratio", None) is not None:
        return ("folding_ratio", float(args.folding_ratio))
    exp = preset_experiment(args.preset)
    if "compression_mm" in exp:
        return ("compression", float(exp["compression_mm"]))
    return ("folding_ratio", float(exp.get("folding_ratio", 0.75)))
