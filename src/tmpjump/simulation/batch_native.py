"""The native C release jump (``fmu_src/c``, the physics library) as a second batch engine.

The same physics and hybrid integrator as the native FMUs, called for a whole batch through
``tmp_release_jump_batch``. The library is the one :func:`tmpjump.native.physics_library.find_physics_library`
finds, once per process: the copy prebuilt for this platform and shipped with the package (no
compiler needed), else a zig build in the user's cache, else a build from source with ``$CC``;
:func:`native_engine` says which, or why none loads. With ``threads > 1`` blocks of rows run on a
pool of threads: the library keeps no state and ctypes releases the GIL during each call, and
every block writes only its own rows of the result arrays. ``BatchOptions(engine="auto")`` (the
default) runs it wherever it loads; ``benchmarks/bench_batch.py`` measures it next to the NumPy
engine on the same designs.
"""

from __future__ import annotations

import ctypes
from concurrent.futures import ThreadPoolExecutor, as_completed
from functools import lru_cache
from typing import Callable

import numpy as np

from tmpjump.errors import TMPJumpError
from tmpjump.model.design import DESIGN_FIELDS
from tmpjump.native.physics_library import PhysicsLibrary, find_physics_library
from tmpjump.model.design_batch import JumperBatch
from tmpjump.model.jumper import PARAMETER_ORDER
from tmpjump.simulation.batch_results import BatchJumps

# Codes of the C library's enumerations (fmu_src/c/README.md).
_CREASE_LAW_CODES = {"secant": 0.0, "tangent": 1.0}
_LIFTOFF_CODES = {"contact-force": 0.0, "spring-only": 1.0}
_DP = ctypes.POINTER(ctypes.c_double)
BLOCK_ROWS = 250
"""Jumpers per call of the library: small enough that the threads share a batch evenly and the progress
bar moves, large enough that the call's cost (a few microseconds) is nothing beside the jumps'
(about a quarter of a millisecond each)."""


@lru_cache(maxsize=1)
def native_engine() -> PhysicsLibrary | str:
    """This process's physics library (found once), or the reason why none loads (a one-line text)."""
    try:
        return find_physics_library()
    except TMPJumpError as exc:
        return " ".join(str(exc).split())


def physics_library() -> ctypes.CDLL:
    """The loaded physics library of :func:`native_engine`.

    Raises
    ------
    TMPJumpError
        If no physics library loads on this machine (the message says why).
    """
    found = native_engine()
    if isinstance(found, str):
        raise TMPJumpError(found)
    return found.lib


def result_names(lib: ctypes.CDLL) -> list[str]:
    """The library's result vector, in order (``tmp_result_names()``)."""
    return lib.tmp_result_names().decode().split(",")


def parameter_matrix(jumpers: JumperBatch, lib: ctypes.CDLL) -> np.ndarray:
    """The n x 19 parameter matrix of the C library, SI, columns in the one parameter order
    (:data:`tmpjump.model.jumper.PARAMETER_ORDER`, from which the library's enum is generated)."""
    n = len(jumpers)
    codes = {"crease_law": np.full(n, _CREASE_LAW_CODES[jumpers.design.crease_law]),
             "liftoff": np.full(n, _LIFTOFF_CODES[jumpers.liftoff])}
    columns = {name: codes[name] if name in codes else getattr(jumpers.design if name in DESIGN_FIELDS else jumpers, name)
               for name in PARAMETER_ORDER}
    names = lib.tmp_param_names().decode().split(",")
    if names != list(PARAMETER_ORDER):  # a library compiled from other sources
        raise RuntimeError(f"the physics library's parameters {names} are not {list(PARAMETER_ORDER)}")
    return np.ascontiguousarray(np.column_stack([np.broadcast_to(columns[k], (n,)) for k in names]), dtype=float)


def _run_rows(lib: ctypes.CDLL, P: np.ndarray, R: np.ndarray, status: np.ndarray, rows: slice, linear: bool,
              rtol: float, atol: float, t_end: float) -> None:
    """tmp_release_jump_batch on the rows ``rows`` (views into the caller's contiguous arrays)."""
    p, r, s = P[rows], R[rows], status[rows]
    if p.shape[0]:
        lib.tmp_release_jump_batch(p.shape[0], p.ctypes.data_as(_DP), int(linear), rtol, atol, t_end,
                                   r.ctypes.data_as(_DP), s.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))


def release_jumps_native(jumpers: JumperBatch, *, linear: bool = False, rtol: float, atol: float,
                         t_end: float, threads: int = 1, progress: Callable[[int], None] | None = None) -> BatchJumps:
    """The release jump of every jumper with the C engine; same result type as :func:`batch.release_jumps`.

    The rows run in blocks of :data:`BLOCK_ROWS`, on ``threads`` threads (1: in the calling thread),
    each block as it comes free: a thread that drew cheap designs takes the next block instead of
    waiting for one that drew long jumps. ``progress`` is called in the calling thread with the
    number of jumpers of each finished block.
    """
    lib = physics_library()
    P = parameter_matrix(jumpers, lib)
    n = P.shape[0]
    names = result_names(lib)
    R = np.zeros((n, len(names)))
    status = np.zeros(n, dtype=np.intc)
    blocks = [slice(a, min(a + BLOCK_ROWS, n)) for a in range(0, n, BLOCK_ROWS)]
    if threads == 1 or len(blocks) == 1:
        for block in blocks:
            _run_rows(lib, P, R, status, block, linear, rtol, atol, t_end)
            if progress is not None:
                progress(block.stop - block.start)
    else:
        with ThreadPoolExecutor(max_workers=min(threads, len(blocks))) as pool:
            futures = {pool.submit(_run_rows, lib, P, R, status, b, linear, rtol, atol, t_end): b for b in blocks}
            for future in as_completed(futures):
                future.result()
                if progress is not None:
                    progress(futures[future].stop - futures[future].start)
    out = BatchJumps.empty(n)
    ok = status == 0
    for name in ("airtime", "clearance", "t_liftoff", "t_landing"):
        getattr(out, name)[ok] = R[ok, names.index(name)]
    out.steps[:] = np.nan_to_num(R[:, names.index("steps")], nan=0.0).astype(np.intp)
    for i in np.flatnonzero(~ok):
        out.error[i] = _failure_message(lib, P[i], linear, rtol, atol, t_end, int(status[i]))
    return out


def _failure_message(lib: ctypes.CDLL, row: np.ndarray, linear: bool, rtol: float, atol: float, t_end: float,
                     status: int) -> str:
    """Why one jumper failed: the single-jumper call's message (time and limit), else the status text."""
    single = np.ascontiguousarray(row, dtype=float)
    res = np.zeros(len(result_names(lib)))
    message = ctypes.create_string_buffer(512)
    lib.tmp_release_jump(single.ctypes.data_as(_DP), int(linear), rtol, atol, t_end, res.ctypes.data_as(_DP),
                         message, len(message))
    text = message.value.decode(errors="replace").strip()
    return text or lib.tmp_status_text(status).decode(errors="replace")
