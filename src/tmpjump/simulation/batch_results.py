"""Results of the batch release jumps: per-jump arrays (:class:`BatchJumps`) and, per design, the TMP
and the equivalent linear jump with the design's metrics (:class:`BatchEvaluation`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

JUMP_ARRAYS: tuple[str, ...] = ("airtime", "clearance", "t_liftoff", "t_landing", "steps")
"""The per-lane arrays of :class:`BatchJumps` (besides its ``error`` list)."""
DESIGN_ARRAYS: tuple[str, ...] = ("F_max", "stored_energy", "R_n", "k_eq", "C", "H0", "u_max")
"""The per-design arrays of :class:`BatchEvaluation` (besides its two jumps and ``error``)."""


@dataclass
class BatchJumps:
    """Release-jump results of n lanes (SI; NaN where a lane failed, with ``error`` set).

    Attributes
    ----------
    airtime, clearance, t_liftoff, t_landing : ndarray
        As :class:`~tmpjump.simulation.solver.JumpResult`, s and m.
    error : list of str
        Empty for a lane that landed, else why it failed.
    steps : ndarray of int
        Accepted plus rejected steps of each lane.
    """

    airtime: FloatArray
    clearance: FloatArray
    t_liftoff: FloatArray
    t_landing: FloatArray
    error: list[str]
    steps: IntArray

    @classmethod
    def empty(cls, n: int) -> "BatchJumps":
        nan = np.full(n, np.nan)
        return cls(nan.copy(), nan.copy(), nan.copy(), nan.copy(), [""] * n, np.zeros(n, dtype=np.intp))

    @property
    def ok(self) -> NDArray[np.bool_]:
        """True where the lane landed."""
        return np.array([not e for e in self.error])


@dataclass
class BatchEvaluation:
    """The release jump of n jumpers with their TMP bellows and with the equivalent linear springs.

    Arrays are SI and have one entry per jumper; ``error`` is empty where both jumps worked.
    """

    F_max: FloatArray
    stored_energy: FloatArray
    R_n: FloatArray
    k_eq: FloatArray
    C: FloatArray
    H0: FloatArray
    u_max: FloatArray
    tmp: BatchJumps
    linear: BatchJumps
    error: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.F_max.size)

    @property
    def airtime_ratio(self) -> FloatArray:
        """TMP airtime over the equivalent linear spring's."""
        return self.tmp.airtime / self.linear.airtime

    @property
    def clearance_ratio(self) -> FloatArray:
        """TMP clearance over the equivalent linear spring's."""
        return self.tmp.clearance / self.linear.clearance

    def metrics(self, i: int) -> dict[str, float]:
        """The results of jumper ``i`` (keys with units, like ``JumpResult.metrics``)."""
        return {
            "F_max_N": float(self.F_max[i]),
            "stored_energy_J": float(self.stored_energy[i]),
            "R_n": float(self.R_n[i]),
            "airtime_s": float(self.tmp.airtime[i]),
            "clearance_m": float(self.tmp.clearance[i]),
            "t_liftoff_s": float(self.tmp.t_liftoff[i]),
            "t_landing_s": float(self.tmp.t_landing[i]),
            "airtime_linear_s": float(self.linear.airtime[i]),
            "clearance_linear_m": float(self.linear.clearance[i]),
            "airtime_ratio": float(self.airtime_ratio[i]),
            "clearance_ratio": float(self.clearance_ratio[i]),
            "k_eq_N_per_m": float(self.k_eq[i]),
            "C_Ns_per_m": float(self.C[i]),
            "H0_m": float(self.H0[i]),
            "u_max_m": float(self.u_max[i]),
        }

    def part(self, start: int, stop: int) -> "BatchEvaluation":
        """The evaluation of the jumpers ``start .. stop-1`` (copies)."""
        s = slice(start, stop)

        def jumps(run: BatchJumps) -> BatchJumps:
            return BatchJumps(**{k: getattr(run, k)[s].copy() for k in JUMP_ARRAYS}, error=run.error[s])

        arrays = {k: getattr(self, k)[s].copy() for k in DESIGN_ARRAYS}
        return BatchEvaluation(**arrays, tmp=jumps(self.tmp), linear=jumps(self.linear), error=self.error[s])

    @staticmethod
    def concatenate(parts: Sequence["BatchEvaluation"]) -> "BatchEvaluation":
        """One evaluation of the jumpers of ``parts``, in order."""
        cat = np.concatenate

        def jumps(which: str) -> BatchJumps:
            runs = [getattr(p, which) for p in parts]
            return BatchJumps(**{k: cat([getattr(r, k) for r in runs]) for k in JUMP_ARRAYS},
                              error=[e for r in runs for e in r.error])

        arrays = {k: cat([getattr(p, k) for p in parts]) for k in DESIGN_ARRAYS}
        return BatchEvaluation(**arrays, tmp=jumps("tmp"), linear=jumps("linear"),
                               error=[e for p in parts for e in p.error])


METRIC_KEYS: tuple[str, ...] = (
    "F_max_N", "stored_energy_J", "R_n", "airtime_s", "clearance_m", "t_liftoff_s", "t_landing_s",
    "airtime_linear_s", "clearance_linear_m", "airtime_ratio", "clearance_ratio", "k_eq_N_per_m",
    "C_Ns_per_m", "H0_m", "u_max_m")
"""The keys of :meth:`BatchEvaluation.metrics`, in order."""
