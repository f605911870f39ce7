"""Equivalent viscous damping from the efficiency ratio eta (MODEL.md, "Damping from eta", eqs. 12-13)."""

from __future__ import annotations

import math

from tmpjump.model import elementwise as ew
from tmpjump.model.parameters import Value


def damping_ratio(eta: Value) -> Value:
    """Equivalent damping ratio zeta = 0.25 (1 - eta) / pi (dimensionless)."""
    return 0.25 * (1.0 - eta) / math.pi


def natural_frequency(k_eq: Value, m1: Value, m2: Value) -> Value:
    """Equivalent natural frequency omega_n = sqrt(k_eq (m1 + m2) / (m1 m2)), rad/s."""
    return ew.sqrt(k_eq * (m1 + m2) / (m1 * m2))


def damping_coefficient(eta: Value, k_eq: Value, m1: Value, m2: Value) -> Value:
    """Damping coefficient C = 2 (m1 + m2) zeta omega_n, N s/m (as printed, eq. 13)."""
    return 2.0 * (m1 + m2) * damping_ratio(eta) * natural_frequency(k_eq, m1, m2)
