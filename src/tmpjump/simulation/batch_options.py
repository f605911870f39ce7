"""Settings of the batch release jumps, shared by both engines (:mod:`tmpjump.simulation.batch`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from tmpjump.errors import InvalidParameterError

ENGINES: tuple[str, ...] = ("auto", "numpy", "c")
"""The batch engines: ``"auto"`` (the C library where it loads, else NumPy:
:func:`tmpjump.simulation.batch.resolve_engine`), the vectorised NumPy integrator
(:mod:`tmpjump.simulation.batch_numpy`) or the C library (:mod:`tmpjump.simulation.batch_native`)."""


@dataclass(frozen=True)
class BatchOptions:
    """Settings of the batch integrator.

    Parameters
    ----------
    rtol, atol : float
        Relative and absolute tolerance of each jump's local error (atol in m and m/s), DOP853's
        error norm. With the defaults, the airtime and clearance of both engines agree with a
        rtol 1e-12 run to better than 3e-8 relative on random designs of the study's bounds
        (measured worst over 1,000 designs: C engine 3.5e-9 airtime, 6.3e-9 clearance; NumPy
        engine 4.1e-9 and 1.5e-8; tests/test_batch_accuracy.py, benchmarks/bench_batch.py).
    t_end : float
        A jump that has not landed by this time fails, s (the reference's default).
    max_steps : int
        A jump that needs more accepted and rejected steps than this fails (NumPy engine; the C
        engine has its own limits, fmu_src/c/tmp_ode.h).
    stop_at_kinks : bool
        End a step at each crossing of a kink of the crease law (NumPy engine; the C engine always does).
    engine : str
        ``"auto"`` (default): the C engine where its library loads (prebuilt in the package for the
        FMUs' platforms), else the NumPy engine, with a one-line note; ``"numpy"``: the vectorised
        NumPy integrator; ``"c"``: the native C release jump (2-9x faster, see
        benchmarks/bench_batch.py), an error where its library does not load. The two agree to the
        accuracy stated for rtol and atol above.
    threads : int
        C engine: blocks of the batch run on this many threads (the library is reentrant and ctypes
        releases the GIL; each block writes only its own rows), the numbers the same as on one.
    """

    rtol: float = 1e-9
    atol: float = 1e-12
    t_end: float = 10.0
    max_steps: int = 100_000
    stop_at_kinks: bool = True
    engine: str = "auto"
    threads: int = 1

    def __post_init__(self) -> None:
        for name in ("rtol", "atol"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 < value < 1):
                raise InvalidParameterError(name, value, f"0 < {name} < 1")
        if not (math.isfinite(self.t_end) and self.t_end > 0):
            raise InvalidParameterError("t_end", self.t_end, "a finite time > 0 s")
        if not (isinstance(self.max_steps, int) and self.max_steps > 0):
            raise InvalidParameterError("max_steps", self.max_steps, "a positive integer")
        if self.engine not in ENGINES:
            raise InvalidParameterError("engine", self.engine, "one of " + ", ".join(repr(e) for e in ENGINES))
        if not (isinstance(self.threads, int) and not isinstance(self.threads, bool) and self.threads >= 1):
            raise InvalidParameterError("threads", self.threads, "a whole number of threads >= 1")
