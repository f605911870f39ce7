"""The native C release jump (``fmu_src/c``, ``libtmpphysics.so``) as a second batch engine.

The same physics and hybrid integrator as the native FMUs, called for a whole batch through
``tmp_release_jump_batch``. It needs gcc and the source checkout: the library is compiled once per
process on first use, in a temporary folder that is removed as soon as the library is loaded.
With ``threads > 1`` the batch is split into contiguous row blocks, one per thread: the library
keeps no state and ctypes releases the GIL during each call, and every thread writes only its
own rows of the result arrays. Choose the engine with ``BatchOptions(engine="c")``;
``benchmarks/bench_batch.py`` measures it next to the NumPy engine on the same designs.
"""

from __future__ import annotations

import ctypes
import tempfile
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from pathlib import Path

import numpy as np

from tmpjump.native.physics_library import build_physics_library, load_physics_library
from tmpjump.model.design import DESIGN_FIELDS
from tmpjump.model.design_batch import JumperBatch
from tmpjump.model.jumper import PARAMETER_ORDER
from tmpjump.simulation.batch_results import BatchJumps

# Codes of the C library's enumerations (fmu_src/c/README.md).
_CREASE_LAW_CODES = {"secant": 0.0, "tangent": 1.0}
_LIFTOFF_CODES = {"contact-force": 0.0, "spring-only": 1.0}
_DP = ctypes.POINTER(ctypes.c_double)


@lru_cache(maxsize=1)
def physics_library() -> ctypes.CDLL:
    """``libtmpphysics.so``, compiled the first time a process asks (the build folder is removed once
    the library is loaded: a loaded shared library does not need its file)."""
    with tempfile.TemporaryDirectory(prefix="tmpjump-lib-", ignore_cleanup_errors=True) as work:
        return load_physics_library(build_physics_library(Path(work)))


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
                         t_end: float, threads: int = 1) -> BatchJumps:
    """The release jump of every jumper with the C engine; same result type as :func:`batch.release_jumps`.

    ``threads`` contiguous blocks of rows run in parallel threads (1: in the calling thread).
    """
    lib = physics_library()
    P = parameter_matrix(jumpers, lib)
    n = P.shape[0]
    names = result_names(lib)
    R = np.zeros((n, len(names)))
    status = np.zeros(n, dtype=np.intc)
    bounds = np.linspace(0, n, max(1, min(threads, n)) + 1).astype(int)
    blocks = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
    if len(blocks) == 1:
        _run_rows(lib, P, R, status, blocks[0], linear, rtol, atol, t_end)
    else:
        with ThreadPoolExecutor(max_workers=len(blocks)) as pool:
            for future in [pool.submit(_run_rows, lib, P, R, status, b, linear, rtol, atol, t_end) for b in blocks]:
                future.result()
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
