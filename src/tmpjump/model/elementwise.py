"""Elementary functions of design parameters, for one design or for a batch of designs.

The physics functions take a design whose parameters are Python floats (a
:class:`~tmpjump.model.design.TMPDesign`) or NumPy arrays, one entry per design (a
:class:`~tmpjump.model.design_batch.DesignBatch`). For a Python float these call :mod:`math`,
so the one-design path is bit-for-bit what it always was (and stays fast); for an array
they call the NumPy ufunc.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def sin(x: Any) -> Any:
    """sin(x): :func:`math.sin` for a number, :func:`numpy.sin` for an array."""
    return np.sin(x) if isinstance(x, np.ndarray) else math.sin(x)


def cos(x: Any) -> Any:
    """cos(x): :func:`math.cos` for a number, :func:`numpy.cos` for an array."""
    return np.cos(x) if isinstance(x, np.ndarray) else math.cos(x)


def tan(x: Any) -> Any:
    """tan(x): :func:`math.tan` for a number, :func:`numpy.tan` for an array."""
    return np.tan(x) if isinstance(x, np.ndarray) else math.tan(x)


def sqrt(x: Any) -> Any:
    """sqrt(x): :func:`math.sqrt` for a number, :func:`numpy.sqrt` for an array."""
    return np.sqrt(x) if isinstance(x, np.ndarray) else math.sqrt(x)


def as_float(x: Any) -> Any:
    """``float(x)`` for a scalar or 0-d array; an array of several values is returned as it is."""
    return float(x) if np.ndim(x) == 0 else np.asarray(x, dtype=float)
