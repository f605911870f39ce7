"""Exceptions raised by tmpjump.

Every error a user can cause is a :class:`TMPJumpError`, a subclass of
:class:`ValueError`, so callers that already guard against ``ValueError``
keep working, and the CLI can turn any of them into one readable line.
"""

from __future__ import annotations


class TMPJumpError(ValueError):
    """Base class of every error caused by the values a user passed in."""


class InvalidParameterError(TMPJumpError):
    """A design, jumper or solver parameter is outside its allowed range.

    Parameters
    ----------
    name : str
        The parameter's name, as in MODEL.md (``"alpha"``, ``"u_max"``, ...).
    value : object
        The rejected value, in the units the caller used.
    allowed : str
        The allowed range in words, e.g. ``"0 deg < alpha < 90 deg"``.
    """

    def __init__(self, name: str, value: object, allowed: str) -> None:
        self.name = name
        self.value = value
        self.allowed = allowed
        shown = value if isinstance(value, str) else repr(value)
        super().__init__(f"invalid {name} = {shown}: allowed {allowed}")


class FoldLimitError(TMPJumpError):
    """The bellow reached a fold limit (theta_M -> 90 deg or 0 deg) where the model ends.

    Parameters
    ----------
    time : float
        Simulation time at which the limit was reached, s.
    limit : str
        ``"full stretch (theta_M = 90 deg)"`` or ``"fully folded (theta_M = 0 deg)"``.
    u : float
        Compression at the limit, m.
    """

    def __init__(self, time: float, limit: str, u: float) -> None:
        self.time = time
        self.limit = limit
        self.u = u
        super().__init__(
            f"fold limit reached at t = {time:.6g} s: {limit} at compression u = {u * 1e3:.6g} mm; "
            "the rigid-folding model ends there"
        )


class OutOfRangeError(TMPJumpError):
    """A compression lies outside the bellow's reachable range."""


class OutputPathError(TMPJumpError):
    """An output file or folder cannot be written: an unsupported format, a folder where a file is
    wanted (or the reverse), or a place where no file can be created (permissions, a read-only or
    full file system)."""


class NonFiniteResultError(TMPJumpError):
    """A result came out NaN or infinite: the inputs are outside what the model can evaluate.

    Parameters
    ----------
    what : str
        The computation, e.g. ``"the force curve"``.
    name : str
        The first non-finite quantity, with its unit, e.g. ``"F [N]"``.
    value : float
        Its value.
    where : str
        Where it occurs, e.g. ``"at u = 110 mm"`` (may be empty).
    """

    def __init__(self, what: str, name: str, value: float, where: str = "") -> None:
        self.what, self.name, self.value = what, name, value
        super().__init__(f"{what} is not finite for these inputs: {name} = {value!r}"
                         + (f" {where}" if where else "")
                         + "; a parameter is far outside a physical TMP design")
