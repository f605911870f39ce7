"""The last check before a command prints: every number it reports is finite.

A design inside each parameter's own limits can still be far outside a physical TMP bellow
(a 1e308 N/rad crease), where the force comes out infinite and R_n NaN. A command must then
fail with one line, not exit 0 with ``F = inf`` (:class:`~tmpjump.errors.NonFiniteResultError`).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from tmpjump.errors import NonFiniteResultError


def require_finite(what: str, values: Mapping[str, Any], where: Any = None) -> None:
    """Raise NonFiniteResultError naming the first non-finite entry of ``values``.

    Parameters
    ----------
    what : str
        The computation, e.g. ``"the force curve"``.
    values : mapping
        Name (with unit) -> a number, an array of numbers, or a nested mapping; None is skipped.
    where : callable, optional
        ``where(name, index)`` -> text locating an array entry, e.g. ``"at u = 27.5 mm"``.
    """
    for name, value in values.items():
        if value is None:
            continue
        if isinstance(value, Mapping):
            require_finite(what, {f"{name}.{k}": v for k, v in value.items()}, where)
            continue
        array = np.asarray(value, dtype=float)
        bad = np.flatnonzero(~np.isfinite(array))
        if bad.size:
            i = int(bad[0])
            text = where(name, i) if (where is not None and array.ndim > 0) else ""
            raise NonFiniteResultError(what, name, float(array.reshape(-1)[i]), text)
