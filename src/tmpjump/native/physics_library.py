"""The C physics, integrator and release jump (``fmu_src/c``) as a shared library for batch use.

The library's functions are declared in ``fmu_src/c/tmp_batch.h``; :func:`load_physics_library`
binds them with ctypes.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

from tmpjump.native.compile import c_source_dir, compile_shared, compiler
from tmpjump.native.parameter_header import write_parameters_header

PHYSICS_LIBRARY_SOURCES = ("tmp_physics.c", "tmp_ode.c", "tmp_simulate.c", "tmp_batch.c")
PHYSICS_LIBRARY_NAME = "libtmpphysics.so"


def build_physics_library(out_dir: Path) -> Path:
    """Compile the C physics, integrator and release jump into ``out_dir/lib/libtmpphysics.so``.

    The library's functions are declared in ``fmu_src/c/tmp_batch.h``; :func:`load_physics_library`
    binds them with ctypes.
    """
    src = c_source_dir()
    out = Path(out_dir) / "lib" / PHYSICS_LIBRARY_NAME
    compiler()  # a missing compiler: one line, and nothing written
    generated = write_parameters_header(Path(out_dir) / "include").parent  # the parameter vector's enum
    return compile_shared([src / f for f in PHYSICS_LIBRARY_SOURCES], out, [generated, src], "the physics library")


def load_physics_library(path: Path) -> ctypes.CDLL:
    """Load ``libtmpphysics.so`` with the argument and result types of tmp_batch.h set.

    The parameter vector's order is ``lib.tmp_param_names().decode().split(",")``, the result
    vector's ``lib.tmp_result_names()``. ctypes releases the GIL during each call, so threads
    run the library in parallel.
    """
    lib = ctypes.CDLL(str(path))
    dp = ctypes.POINTER(ctypes.c_double)
    ip = ctypes.POINTER(ctypes.c_int)
    for name in ("tmp_param_names", "tmp_result_names"):
        getattr(lib, name).restype = ctypes.c_char_p
        getattr(lib, name).argtypes = []
    lib.tmp_status_text.restype = ctypes.c_char_p
    lib.tmp_status_text.argtypes = [ctypes.c_int]
    lib.tmp_params_check.argtypes = [dp, ctypes.c_char_p, ctypes.c_size_t]
    lib.tmp_bellow_curve.argtypes = [dp, ctypes.c_size_t, dp, dp, dp, dp, dp, ip, ctypes.c_char_p, ctypes.c_size_t]
    lib.tmp_jumper_field.argtypes = [dp, ctypes.c_int, ctypes.c_double, dp, dp, dp, dp, dp, ctypes.c_char_p,
                                     ctypes.c_size_t]
    lib.tmp_release_jump.argtypes = [dp, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_double, dp,
                                     ctypes.c_char_p, ctypes.c_size_t]
    lib.tmp_release_jump_batch.argtypes = [ctypes.c_size_t, dp, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                                           ctypes.c_double, dp, ip]
    for name in ("tmp_params_check", "tmp_bellow_curve", "tmp_jumper_field", "tmp_release_jump",
                 "tmp_release_jump_batch"):
        getattr(lib, name).restype = ctypes.c_int
    return lib
