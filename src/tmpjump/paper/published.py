"""What the paper reports, as data to compare against (MODEL.md, "What the paper reports").

Numbers only, with their source in the paper; nothing here is computed.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class JumpMeasurement:
    """Airtime (s) and clearance (m) with their spread (one standard deviation, or 0 if none)."""

    airtime: float
    clearance: float
    airtime_sd: float = 0.0
    clearance_sd: float = 0.0


JUMP_ANALYTICAL: dict[str, JumpMeasurement] = {
    "nonlinear": JumpMeasurement(0.495, 0.3148),
    "linear": JumpMeasurement(0.484, 0.2937),
}
"""Jumping table (Table 3), the paper's analytical column."""

JUMP_EXPERIMENTAL: dict[str, JumpMeasurement] = {
    "nonlinear": JumpMeasurement(0.461, 0.2597, 0.014, 0.0143),
    "linear": JumpMeasurement(0.423, 0.2306, 0.011, 0.0140),
}
"""Jumping table (Table 3), mean and spread of ten trials."""

NONLINEARITY_RATIO: dict[str, float] = {"nonlinear": 1.12, "linear": 1.02}
"""R_n of the prototypes, Table 1 (measured on the release curves; the text also quotes 1.13)."""

EFFICIENCY_RATIO: dict[str, float] = {"nonlinear": 0.89, "linear": 0.85}
"""eta of the prototypes, Table 1."""

BASELINE_FOLD_LENGTHS_MM: tuple[float, float] = (90.0, 46.6)
"""Main- and sub-fold length of the Section 2 baseline as printed (46.67 mm to two decimals)."""

RELEASE_COMPRESSION_M = 0.110
"""Compression of the jumping tests, m."""


@dataclass(frozen=True)
class LinearTMPOptimum:
    """A row of the appendix table of optimised close-to-linear designs (mm, deg, error in N)."""

    method: str
    N: int
    alpha_deg: float
    c_mm: float
    d_mm: float
    l_mm: float
    m_mm: float
    error_N: float


LINEAR_TMP_OPTIMA: tuple[LinearTMPOptimum, ...] = (
    LinearTMPOptimum("Powell", 8, 70.0, 34.0, 21.6, 31.7, 39.1, 205.1),
    LinearTMPOptimum("Simplex", 8, 70.0, 39.6, 21.1, 20.0, 40.0, 206.5),
)
"""Appendix, Table 4."""

PARAMETRIC_TRENDS: dict[str, str] = {
    "airtime_vs_N": "rises",
    "clearance_vs_N": "rises",
    "airtime_vs_d": "rises",
    "clearance_vs_d": "rises",
    "airtime_vs_alpha": "falls",
    "clearance_vs_alpha": "falls",
    "ratio_vs_alpha": "rises",
    "ratio_vs_N": "flat",
    "ratio_vs_d": "flat",
    "R_n_all": "> 1",
}
"""Section 4 trends (Fig. 8, Fig. 9): ratios are airtime and clearance over the equivalent linear spring's."""

PARAMETRIC_RANGES: dict[str, tuple[float, float]] = {
    "N": (6, 10), "alpha_deg": (30.0, 70.0), "c_mm": (20.0, 40.0), "d_mm": (20.0, 40.0),
    "l_mm": (20.0, 40.0), "m_mm": (20.0, 40.0),
}
"""Bounds of the parametric study (Table 2)."""
