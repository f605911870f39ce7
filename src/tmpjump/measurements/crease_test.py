"""The appendix's crease-stiffness test: torsional stiffness of a crease sample from a load test.

A load ``F_perp`` applied perpendicular to the stiff facet at the lever arm ``d_perp`` from the
crease line folds the crease from its rest angle ``theta_0`` to ``theta_l`` (paper, eq. 20)::

    k_theta = F_perp d_perp / (theta_0 - theta_l)      [N m / rad]
    k_hat   = k_theta / length                         [N / rad, per unit crease length]

``k_hat`` is what the model's ``kM_hat`` / ``kS_hat`` are. The appendix takes four loads per
sample (the stiffness grows as the fold closes, the reason for the model's sec^2 stiffening);
every function here is vectorised over the measurements.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tmpjump.errors import InvalidParameterError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CreaseTest:
    """Measurements of one crease sample (SI: N, m, rad), one entry per load."""

    F_perp: FloatArray
    d_perp: FloatArray
    theta_0: FloatArray
    theta_l: FloatArray
    length: float

    def __post_init__(self) -> None:
        for name, unit, scale in (("F_perp", "N", 1.0), ("d_perp", "mm", 1e3)):
            v = getattr(self, name)
            bad = np.flatnonzero(~(np.isfinite(v) & (v > 0)))
            if bad.size:
                raise InvalidParameterError(name, f"{v[bad[0]] * scale:g} {unit}", f"finite values > 0 {unit}")
        for name in ("theta_0", "theta_l"):
            v = getattr(self, name)
            bad = np.flatnonzero(~(np.isfinite(v) & (v > 0) & (v <= np.pi)))
            if bad.size:
                raise InvalidParameterError(name, f"{np.degrees(v[bad[0]]):g} deg", "0 deg < angle <= 180 deg")
        if not np.all(self.theta_l < self.theta_0):
            first = int(np.flatnonzero(self.theta_l >= self.theta_0)[0])
            raise InvalidParameterError("theta_l", f"{np.degrees(self.theta_l[first]):g} deg",
                                        f"an angle below the rest angle theta_0 = {np.degrees(self.theta_0[first]):g} "
                                        "deg (the load folds the crease)")
        if not (np.isfinite(self.length) and self.length > 0):
            raise InvalidParameterError("length", self.length, "a crease length > 0 m")

    @classmethod
    def from_user_units(cls, F_perp_N: ArrayLike, d_perp_mm: ArrayLike, theta_0_deg: ArrayLike,
                        theta_l_deg: ArrayLike, length_mm: float) -> "CreaseTest":
        """From N, mm and degrees; scalars broadcast against the lists."""
        try:
            F, d, t0, tl = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float))
                                                 for x in (F_perp_N, d_perp_mm, theta_0_deg, theta_l_deg)))
        except ValueError:
            raise InvalidParameterError("measurements", "lists of different lengths",
                                        "one value, or one per load, for every quantity") from None
        return cls(F.copy(), d * 1e-3, np.radians(t0), np.radians(tl), float(length_mm) * 1e-3)

    @property
    def k_theta(self) -> FloatArray:
        """Torsional stiffness of the sample per load, N m/rad (eq. 20)."""
        return self.F_perp * self.d_perp / (self.theta_0 - self.theta_l)

    @property
    def k_hat(self) -> FloatArray:
        """Torsional stiffness per unit crease length per load, N/rad."""
        return self.k_theta / self.length

    @property
    def mean_angle(self) -> FloatArray:
        """Midpoint of each load's fold, rad (where the secant stiffness applies)."""
        return 0.5 * (self.theta_0 + self.theta_l)

    def to_dict(self) -> dict[str, Any]:
        """JSON form: inputs and results per load (SI, keys with units)."""
        return {"length_m": self.length,
                "loads": [{"F_perp_N": float(F), "d_perp_m": float(d), "theta_0_rad": float(t0),
                           "theta_l_rad": float(tl), "k_theta_Nm_per_rad": float(k), "k_hat_N_per_rad": float(kh)}
                          for F, d, t0, tl, k, kh in zip(self.F_perp, self.d_perp, self.theta_0, self.theta_l,
                                                         self.k_theta, self.k_hat)]}

