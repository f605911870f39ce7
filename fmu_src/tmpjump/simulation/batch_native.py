"""The native C release jump (``fmu_src/c``, ``libtmpphysics.so``) as a second batch engine.

The same physics and hybrid integrator as the native FMUs, called for a whole batch through
``tmp_release_jump_batch`` (ctypes releases the GIL). It needs gcc and the source checkout: the
library is compiled once per process on first use. Choose it with ``BatchOptions(engine="c")``;
``benchmarks/bench_batch.py`` measures it next to the NumPy engine on the same designs.
"""

from __future__ import annotations

import ctypes
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

from tmpjump.model.design_batch import JumperBatch

# Codes of the C library's enumerations (fmu_src/c/README.md).
_CREASE_LAW_CODES = {"secant": 0.0, "tangent": 1.0}
_LIFTOFF_CODES = {"contact-force": 0.0, "spring-only": 1.0}


@lru_cache(maxsize=1)
def physics_library() -> ctypes.CDLL:
    """``libtmpphysics.so``, compiled into a temporary directory the first time a process asks."""
    from tmpjump.fmi.native_fmus import build_physics_library, load_physics_library

    return load_physics_library(build_physics_library(Path(tempfile.mkdtemp(prefix="tmpjump-lib-"))))


def parameter_matrix(jumpers: JumperBatch, lib: ctypes.CDLL) -> np.ndarray:
    """The n x 19 parameter matrix of the C library, columns in ``tmp_param_names()`` order, SI."""
    n = len(jumpers)
    columns = {
        **{name: getattr(jumpers.design, name) for name in (
            "N", "alpha", "c", "d", "l", "m", "kM_hat", "kS_hat", "theta_M0", "theta_1", "theta_2",
            "main_fold_coefficient")},
        "crease_law": np.full(n, _CREASE_LAW_CODES[jumpers.design.crease_law]),
        "liftoff": np.full(n, _LIFTOFF_CODES[jumpers.liftoff]),
        **{name: getattr(jumpers, name) for name in ("eta", "m1", "m2", "u_max", "g")},
    }
    names = lib.tmp_param_names().decode().split(",")
    return np.ascontiguousarray(np.column_stack([np.broadcast_to(columns[k], (n,)) for k in names]), dtype=float)


def release_jumps_native(jumpers: JumperBatch, *, linear: bool = False, rtol: float, atol: float,
                         t_end: float):
    """The release jump of every jumper with the C engine; same result type as :func:`batch.release_jumps`."""
    from tmpjump.simulation.batch import BatchJumps

    lib = physics_library()
    P = parameter_matrix(jumpers, lib)
    n = P.shape[0]
    results = lib.tmp_result_names().decode().split(",")
    R = np.zeros((n, len(results)))
    status = np.zeros(n, dtype=np.int32)
    dp = ctypes.POINTER(ctypes.c_double)
    lib.tmp_release_jump_batch(n, P.ctypes.data_as(dp), int(linear), rtol, atol, t_end, R.ctypes.data_as(dp),
                               status.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
    out = BatchJumps.empty(n)
    ok = status == 0
    for name in ("airtime", "clearance", "t_liftoff", "t_landing"):
        getattr(out, name)[ok] = R[ok, results.index(name)]
    out.steps[:] = np.nan_to_num(R[:, results.index("steps")], nan=0.0).astype(np.intp)
    for i in np.flatnonzero(~ok):
        out.error[i] = _failure_message(lib, P[i], linear, rtol, atol, t_end, int(status[i]))
    return out


def _failure_message(lib: ctypes.CDLL, row: np.ndarray, linear: bool, rtol: float, atol: float, t_end: float,
                     status: int) -> str:
    """Why one jumper failed: the single-jumper call's message (time and limit), else the status text."""
    dp = ctypes.POINTER(ctypes.c_double)
    single = np.ascontiguousarray(row, dtype=float)
    res = np.zeros(12)
    message = ctypes.create_string_buffer(512)
    lib.tmp_release_jump(single.ctypes.data_as(dp), int(linear), rtol, atol, t_end, res.ctypes.data_as(dp),
                         message, len(message))
    text = message.value.decode(errors="replace").strip()
    return text or lib.tmp_status_text(status).decode(errors="replace")
