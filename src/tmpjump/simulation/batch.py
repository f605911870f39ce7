"""The batch release jumps: one entry point for both engines, and the designs-in, metrics-out evaluation.

:func:`release_jumps` dispatches a :class:`~tmpjump.model.design_batch.JumperBatch` to the engine
that :class:`BatchOptions` names (the NumPy engine of :mod:`tmpjump.simulation.batch_numpy` or the
C library through :mod:`tmpjump.simulation.batch_native`); :func:`evaluate_jumpers` runs the TMP
and the equivalent linear jump of a list of jumpers and collects their metrics
(:mod:`tmpjump.simulation.batch_results`). The default engine, ``"auto"``, is the C library where it
loads and the NumPy engine elsewhere (:func:`resolve_engine`): the two agree to the accuracy that
:class:`BatchOptions` states, so the choice changes no number beyond it.
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Callable, Sequence

import numpy as np

from tmpjump.errors import InvalidParameterError
from tmpjump.model.design_batch import JumperBatch, group_by_options
from tmpjump.model.jumper import Jumper
from tmpjump.simulation.batch_native import native_engine, release_jumps_native
from tmpjump.simulation.batch_numpy import release_jumps_numpy
from tmpjump.simulation.batch_options import ENGINES, BatchOptions
from tmpjump.simulation.batch_results import METRIC_KEYS, BatchEvaluation, BatchJumps

__all__ = ["ENGINES", "METRIC_KEYS", "BatchEvaluation", "BatchJumps", "BatchOptions", "engine_report",
           "evaluate_jumpers", "release_jumps", "resolve_engine", "resolve_options"]

_log = logging.getLogger("tmpjump")
_noted: list[str] = []


def resolve_engine(engine: str) -> str:
    """The engine that runs for ``engine``: ``"auto"`` is ``"c"`` where the C library loads, else ``"numpy"``.

    The first fallback of a process is noted in one line (a warning of the ``tmpjump`` logger, which
    Python prints on stderr unless logging is configured otherwise). ``"numpy"`` and ``"c"`` stay
    as they are (a ``"c"`` whose library does not load fails when it runs, with the reason).
    """
    if engine != "auto":
        return engine
    found = native_engine()
    if not isinstance(found, str):
        return "c"
    if not _noted:
        _noted.append(found)
        _log.warning("note: the C batch engine is not available here, the NumPy engine runs (same results "
                     "within the batch tolerance; about 2-9x slower): %s", found)
    return "numpy"


def resolve_options(options: BatchOptions) -> BatchOptions:
    """``options`` with ``engine="auto"`` replaced by the engine that runs here (:func:`resolve_engine`).

    A run on dask resolves once, in the process that submits it, so that every chunk on every
    worker runs the same engine (and a cluster run equals the serial run bit for bit).
    """
    engine = resolve_engine(options.engine)
    return options if engine == options.engine else dataclasses.replace(options, engine=engine)


def engine_report() -> str:
    """One line: the engine ``--engine auto`` runs in this process, and which C library loaded (or why none)."""
    found = native_engine()
    if isinstance(found, str):
        return f"batch engine (auto): numpy; the C engine is not available: {found}"
    return f"batch engine (auto): c; {found.describe()}"


def release_jumps(jumpers: JumperBatch, *, linear: bool = False, options: BatchOptions = BatchOptions(),
                  progress: Callable[[int], None] | None = None) -> BatchJumps:
    """The release jump of every jumper of a batch (vectorised :func:`tmpjump.simulation.solver.release_jump`).

    Parameters
    ----------
    jumpers : JumperBatch
        n jumpers with one crease law and one lift-off criterion.
    linear : bool
        Jump with the equivalent linear springs (F = k_eq u, same masses and C) instead.
    options : BatchOptions
        Tolerances and limits.
    progress : callable, optional
        Called with the number of jumpers that just ended (landed or failed).

    Returns
    -------
    BatchJumps
        Airtime, clearance, lift-off and landing times per jumper; the reason where one failed.
    """
    if resolve_engine(options.engine) == "c":
        return release_jumps_native(jumpers, linear=linear, rtol=options.rtol, atol=options.atol,
                                    t_end=options.t_end, threads=options.threads, progress=progress)
    return release_jumps_numpy(jumpers, linear=linear, options=options, progress=progress)


def evaluate_jumpers(jumpers: Sequence[Jumper], options: BatchOptions = BatchOptions(),
                     *, linear: bool = True, progress: Callable[[int], None] | None = None) -> BatchEvaluation:
    """TMP and equivalent-linear release jumps of validated jumpers, in one batch per option set.

    Parameters
    ----------
    jumpers : sequence of Jumper
        Any mix of crease laws and lift-off criteria (split internally).
    options : BatchOptions
        Integrator settings.
    linear : bool
        Also jump with the equivalent linear springs (else their columns stay NaN).
    progress : callable, optional
        Called with the (fractional) number of designs done as their jumps end.

    Examples
    --------
    >>> from tmpjump import preset_jumper
    >>> from tmpjump.simulation.batch import evaluate_jumpers
    >>> ev = evaluate_jumpers([preset_jumper("nonlinear"), preset_jumper("linear")])
    >>> [round(float(a), 4) for a in ev.tmp.airtime], [round(float(a), 4) for a in ev.linear.airtime]
    ([0.5768, 0.9414], [0.5151, 0.9512])
    """
    n = len(jumpers)
    share = 0.5 if linear else 1.0  # a design is done when its TMP and its linear jump are
    tick = None if progress is None else (lambda k: progress(share * k))
    if n == 0:
        raise InvalidParameterError("jumpers", "an empty list", "at least one jumper")
    nan = np.full(n, np.nan)
    out = BatchEvaluation(nan.copy(), nan.copy(), nan.copy(), nan.copy(), nan.copy(), nan.copy(), nan.copy(),
                          BatchJumps.empty(n), BatchJumps.empty(n), [""] * n)
    for idx in group_by_options(jumpers).values():
        batch = JumperBatch.from_jumpers([jumpers[i] for i in idx])
        for name in ("F_max", "stored_energy", "R_n", "k_eq", "C", "H0", "u_max"):
            getattr(out, name)[idx] = getattr(batch, name)
        runs = [(out.tmp, release_jumps(batch, options=options, progress=tick))]
        if linear:
            runs.append((out.linear, release_jumps(batch, linear=True, options=options, progress=tick)))
        for target, got in runs:
            for name in ("airtime", "clearance", "t_liftoff", "t_landing", "steps"):
                getattr(target, name)[idx] = getattr(got, name)
            for k, i in enumerate(idx):
                target.error[i] = got.error[k]
    for i in range(n):
        reasons = [f"{label}: {e}" for label, e in (("TMP jump", out.tmp.error[i]),
                                                    ("equivalent linear jump", out.linear.error[i])) if e]
        out.error[i] = "; ".join(reasons)
    return out
