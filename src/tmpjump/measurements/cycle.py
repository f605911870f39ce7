"""Load-unload cycles of a universal tester: branches, energies, eta and R_n (the paper's Sec. 2.2).

The paper characterises a bellow by compressing it to ``u_max`` and releasing it, five cycles
averaged (its Figure 2b), with

* the efficiency ratio ``eta = E_release / E_compress`` (eq. 19), and
* the nonlinearity ratio ``R_n = E / (F(u_max) u_max / 2)``: the energy over that of the
  equivalent linear spring with the same force at ``u_max``; the paper's R_n is the one *on
  release* (``E = E_release``), this module also gives it on compression.

What is done to the measured rows (time order, SI; see :mod:`tmpjump.measurements.cycle_file`):

1. **Cycles and branches.** With a ``cycle`` column each cycle's rows are split at the largest
   displacement: loading before it, release after it. Without one, the turning points of the
   displacement are found with a noise tolerance ``delta`` (a reversal smaller than ``delta``
   is noise, a larger one is a turning point) and each rise with the fall after it is a cycle.
   A last cycle that ends before its release returns to its start is left out (with a note).
   **The turn**: the samples at the largest displacement within the displacement noise (a
   dwell relaxing the specimen, a damper's force reversing with the velocity) belong to the
   turn, not to a branch: loading ends on arrival there, release starts on leaving; the turn's
   length and force drop are reported.
2. **Offsets.** Displacements are measured from the mean start of loading; with
   ``preload="tare"`` (default) the mean force at the start of loading is taken as a load-cell
   offset and subtracted from every force (``"keep"`` keeps forces as measured).
3. **Branches** are sorted by displacement (points a tester wrote out of order, or that jitter
   back and forth within the noise) and repeated displacements are merged (their mean force).
4. **Energies** are trapezoid sums on the measured points. Integration error bound: if the true
   force is monotone between neighbouring samples, the integral over each interval lies between
   its left and right Riemann sums, whose mean the trapezoid is, so
   ``|E - E_trapezoid| <= sum |du_i| |dF_i| / 2`` (stated per energy, and propagated to eta and
   R_n). The contribution of the force noise (standard deviation sigma, estimated from the
   second differences of the force) is stated separately: ``sigma sqrt(sum w_i^2)`` with the
   trapezoid weights ``w_i``.
5. **Averages**: metrics are computed per cycle, then their mean and sample standard deviation;
   the averaged curves are the cycles' branches interpolated on one displacement grid, with
   their standard deviation at each point.

**Sign convention.** Compression is the end of the displacement range where ``|F|`` is largest
(the loading branch rises in ``|F|``), and its force is the sign of the force change towards it.
A file that writes compression as negative displacement, force, or both is flipped with a note;
when the ends cannot be told apart (a load-cell offset as large as half the force range) the
file is refused with the ``--sign`` values to pass. A ``--sign`` given that the data contradict
is refused too.

What cannot be a cycle is refused with :class:`CycleError` (one line): no release branch,
displacement reversing beyond the noise tolerance (cycles of different amplitude), force
decreasing on a branch beyond the noise, negative work, or more energy released than stored.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tmpjump.errors import TMPJumpError
from tmpjump.measurements.cycle_file import CycleData, ReadingOptions, read_cycle_file
from tmpjump.units import MM

FloatArray = NDArray[np.float64]

PRELOAD_MODES = ("tare", "keep")
SIGN_MODES = ("auto", "as-is", "flip", "flip-u", "flip-F")
"""Sign conventions: detected, as written, both flipped, displacement or force flipped."""
SIGN_MARGIN = 0.5
"""The compressed end's ``|F|`` must exceed the rest end's by this fraction of the force range
for the sign convention to count as detected (a rest force up to a quarter of the range the
other way still leaves it detected)."""
TURN_NOISE_SIGMAS = 4.0
"""Samples within this many displacement-noise sigmas of a cycle's largest displacement belong
to its turn."""

DEFAULT_NOISE_FRACTION = 0.02
"""Default displacement noise tolerance, as a fraction of the file's displacement range."""
RETURN_FRACTION = 0.10
"""A release branch must come back to within this fraction of its cycle's range of the start."""
AMPLITUDE_SPREAD = 0.05
"""Complete cycles must reach the same u_max to within this fraction of their median."""
FORCE_DROP_FRACTION = 0.05
"""A branch's force may fall with growing displacement by this fraction of F_max (plus six
noise sigmas) before it counts as non-monotonic (buckling, slipping, a broken specimen)."""
GRID_POINTS = 201
"""Points of the averaged curves."""


class CycleError(TMPJumpError):
    """Measured data that cannot be a load-unload cycle."""


# -- one branch ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Branch:
    """One branch of a cycle, sorted by displacement with repeated displacements merged.

    Attributes
    ----------
    u : ndarray
        Displacement, m, strictly increasing.
    F : ndarray
        Force, N.
    """

    u: FloatArray
    F: FloatArray

    @classmethod
    def from_points(cls, u: FloatArray, F: FloatArray) -> "Branch":
        """Sort by displacement; merge points at the same displacement into their mean force."""
        order = np.argsort(u, kind="stable")
        u, F = u[order], F[order]
        unique, start, counts = np.unique(u, return_index=True, return_counts=True)
        sums = np.add.reduceat(F, start)
        return cls(unique, sums / counts)

    @property
    def energy(self) -> float:
        """Trapezoid integral of F du over the branch, J."""
        return float(np.sum(0.5 * (self.F[1:] + self.F[:-1]) * np.diff(self.u)))

    @property
    def integration_bound(self) -> float:
        """Bound of the trapezoid error if F is monotone between samples, J (module notes)."""
        return float(0.5 * np.sum(np.abs(np.diff(self.u)) * np.abs(np.diff(self.F))))

    def noise_energy_sd(self, sigma: float) -> float:
        """Standard deviation of the trapezoid sum from independent force noise ``sigma`` (N), J."""
        h = np.diff(self.u)
        w = np.zeros(self.u.size)
        w[:-1] += h / 2
        w[1:] += h / 2
        return float(sigma * math.sqrt(np.sum(w * w)))

    def largest_drop(self) -> tuple[float, float]:
        """The largest fall of F below its running maximum as u grows: (drop N, at u m)."""
        drop = np.maximum.accumulate(self.F) - self.F
        i = int(np.argmax(drop))
        return float(drop[i]), float(self.u[i])


def force_noise_sd(F: FloatArray) -> float:
    """Force noise, N: a robust sigma from the second differences of consecutive samples.

    For white noise the second difference has variance ``6 sigma^2``; the median absolute
    deviation makes the estimate insensitive to the few large differences at turning points.
    """
    if F.size < 5:
        return 0.0
    d2 = np.diff(F, 2)
    mad = np.median(np.abs(d2 - np.median(d2)))
    return float(mad / 0.6744897501960817 / math.sqrt(6.0))


# -- one cycle ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Cycle:
    """One load-unload cycle after offsets, and its metrics (SI).

    ``F_max`` is the force at the turning point ``u_max`` (mean of repeated points there), the
    force of the paper's equivalent linear spring.
    """

    label: int
    loading: Branch
    release: Branch
    noise_sd: float
    turn: dict[str, float] = field(default_factory=dict)

    @property
    def u_max(self) -> float:
        return float(self.loading.u[-1])

    @property
    def F_max(self) -> float:
        return float(self.loading.F[-1])

    @property
    def linear_energy(self) -> float:
        """Energy of the equivalent linear spring, F_max u_max / 2, J."""
        return 0.5 * self.F_max * self.u_max

    @property
    def E_compress(self) -> float:
        return self.loading.energy

    @property
    def E_release(self) -> float:
        return self.release.energy

    @property
    def eta(self) -> float:
        return self.E_release / self.E_compress

    @property
    def R_n_compress(self) -> float:
        return self.E_compress / self.linear_energy

    @property
    def R_n_release(self) -> float:
        return self.E_release / self.linear_energy

    def bounds(self) -> dict[str, float]:
        """Integration error bounds of the energies (J) and of eta and R_n (dimensionless)."""
        bc = self.loading.integration_bound
        br = self.release.integration_bound + self.turn.get("release_top_bound_J", 0.0)
        ec, er, lin = self.E_compress, self.E_release, self.linear_energy
        eta_lo = (er - br) / (ec + bc)
        eta_hi = (er + br) / (ec - bc) if ec > bc else math.inf
        return {"E_compress_J": bc, "E_release_J": br, "eta": max(self.eta - eta_lo, eta_hi - self.eta),
                "R_n_compress": bc / lin, "R_n_release": br / lin}

    def metrics(self) -> dict[str, float]:
        return {"E_compress_J": self.E_compress, "E_release_J": self.E_release, "eta": self.eta,
                "R_n_compress": self.R_n_compress, "R_n_release": self.R_n_release,
                "F_max_N": self.F_max, "u_max_m": self.u_max}

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, **self.metrics(), "integration_bound": self.bounds(),
                "noise_sd_J": {"E_compress_J": self.loading.noise_energy_sd(self.noise_sd),
                               "E_release_J": self.release.noise_energy_sd(self.noise_sd)},
                "points": {"loading": int(self.loading.u.size), "release": int(self.release.u.size)},
                "turn": dict(self.turn)}


METRICS = ("E_compress_J", "E_release_J", "eta", "R_n_compress", "R_n_release", "F_max_N", "u_max_m")
"""The per-cycle metrics, in report order."""


# -- splitting ----------------------------------------------------------------------------------------
def turning_points(u: FloatArray, delta: float) -> list[int]:
    """Indices of the displacement's turning points (start, extremes, end), ignoring reversals < delta.

    The first entry is where the first excursion larger than ``delta`` starts, the last is the
    final sample; consecutive entries alternate between minima and maxima.
    """
    n = u.size
    hi = lo = 0
    start = direction = 0
    for i in range(1, n):
        if u[i] > u[hi]:
            hi = i
        if u[i] < u[lo]:
            lo = i
        if u[hi] - u[lo] > delta:
            direction = 1 if lo < hi else -1
            start = min(lo, hi)
            break
    else:
        return [0, n - 1]
    points = [start]
    candidate = max(lo, hi)
    for i in range(candidate + 1, n):
        if direction > 0:
            if u[i] >= u[candidate]:
                candidate = i
            elif u[candidate] - u[i] > delta:
                points.append(candidate)
                direction, candidate = -1, i
        else:
            if u[i] <= u[candidate]:
                candidate = i
            elif u[i] - u[candidate] > delta:
                points.append(candidate)
                direction, candidate = 1, i
    points.append(n - 1)
    return points


def _segments(u: FloatArray, delta: float) -> list[tuple[int, int, int]]:
    """(start, end, direction) of each monotone segment (beyond the tolerance) of ``u``."""
    tp = turning_points(u, delta)
    out = []
    for a, b in zip(tp[:-1], tp[1:]):
        if b > a:
            out.append((a, b, 1 if u[b] > u[a] else -1))
    return out


@dataclass
class _Raw:
    """A cycle's rows before offsets: loading and release indices into the file's arrays."""

    label: int
    loading: NDArray[np.int64]
    release: NDArray[np.int64]


def _split(data: CycleData, delta: float, notes: list[str]) -> list[_Raw]:
    u = data.u
    raw: list[_Raw] = []
    if data.cycle is not None:
        labels = list(dict.fromkeys(data.cycle.tolist()))
        for label in labels:
            idx = np.flatnonzero(data.cycle == label)
            segs = _segments(u[idx], delta)
            rises = [s for s in segs if s[2] > 0]
            if len(segs) > 2 or (len(segs) == 2 and segs[0][2] < 0) or len(rises) != 1:
                reversal = segs[1][0] if len(segs) > 1 else 0
                raise CycleError(f"cycle {label}: the displacement reverses at u = {u[idx][reversal] / MM:.4g} mm "
                                 f"by more than the noise tolerance ({delta / MM:.3g} mm): one load-unload cycle "
                                 "per cycle number expected")
            a, b, _ = rises[0]
            fall = next((s for s in segs if s[2] < 0), None)
            raw.append(_Raw(label, idx[a:b + 1], idx[b:fall[1] + 1] if fall else idx[b:b + 1]))
        return raw
    segs = _segments(u, delta)
    k = 0
    if segs and segs[0][2] < 0:
        notes.append("the data begin with a release without its loading: left out")
        k = 1
    label = 1
    while k < len(segs):
        a, b, _ = segs[k]
        if k + 1 < len(segs):
            raw.append(_Raw(label, np.arange(a, b + 1), np.arange(b, segs[k + 1][1] + 1)))
        else:
            raw.append(_Raw(label, np.arange(a, b + 1), np.arange(b, b + 1)))
        label += 1
        k += 2
    return raw


def _complete(raw: list[_Raw], u: FloatArray, source: str, notes: list[str]) -> list[_Raw]:
    """Cycles whose release returns to their start; a last incomplete one is left out with a note."""
    if not raw:
        raise CycleError(f"{source}: no loading branch (the displacement never rises beyond the noise tolerance)")
    done = []
    for i, r in enumerate(raw):
        start, top = u[r.loading[0]], u[r.loading[-1]]
        end = u[r.release].min()
        if r.release.size >= 2 and end - start <= RETURN_FRACTION * (top - start):
            done.append(r)
            continue
        last = i == len(raw) - 1
        if last and done:
            what = "no release branch" if r.release.size < 2 else f"a release that stops at u = {end / MM:.4g} mm"
            notes.append(f"cycle {r.label}: {what} (the file ends inside it): left out")
        elif last:
            raise CycleError(f"{source}: no release branch (the displacement rises to {top / MM:.4g} mm and never "
                             "comes back): a cycle compresses and releases")
        else:
            raise CycleError(f"{source}: the displacement reverses at u = {top / MM:.4g} mm and compresses again "
                             f"from {end / MM:.4g} mm without returning to the start ({start / MM:.4g} mm): a "
                             "reversal beyond the noise tolerance inside a branch, not a cycle")
    top = np.array([u[r.loading[-1]] - u[r.loading[0]] for r in done])
    median = float(np.median(top))
    odd = np.flatnonzero(np.abs(top - median) > AMPLITUDE_SPREAD * median)
    if odd.size:
        r = done[int(odd[0])]
        raise CycleError(f"{source}: cycle {r.label} reaches u = {top[odd[0]] / MM:.4g} mm, the others about "
                         f"{median / MM:.4g} mm: the displacement reverses beyond the noise tolerance inside a "
                         "branch, or the file holds tests to different maximum compressions")
    return done


# -- the turn ----------------------------------------------------------------------------------------
def displacement_noise_sd(u: FloatArray) -> float:
    """Displacement noise, m: the robust sigma of :func:`force_noise_sd` applied to ``u``.

    On a ramp sampled at a constant step the second differences vanish but for the noise (and
    the few turning points, which the median ignores). Consecutive repeats of a value (a file
    that writes every row twice, a dwell read without noise) are taken once: they are not noise.
    """
    keep = np.r_[True, np.diff(u) != 0]
    return force_noise_sd(u[keep])


def turn_tolerance(u: FloatArray) -> float:
    """Samples this close to a cycle's largest displacement belong to its turn, m.

    ``TURN_NOISE_SIGMAS`` displacement-noise sigmas, but at most half the median sampling step,
    so that the end of a loading ramp is never taken for the turn.
    """
    steps = np.abs(np.diff(u))
    steps = steps[steps > 0]
    half_step = 0.5 * float(np.median(steps)) if steps.size else 0.0
    return min(TURN_NOISE_SIGMAS * displacement_noise_sd(u), half_step)


@dataclass
class _Turn:
    """Where a cycle's turn starts and ends (indices into the file's arrays), and its samples."""

    arrival: int
    departure: int
    samples: int


def _trim_turn(r: _Raw, u: FloatArray, tol: float) -> tuple[_Raw, _Turn]:
    """The cycle without the samples of its turn: loading ends on arrival, release starts on leaving."""
    top = float(max(u[r.loading].max(), u[r.release].max()))
    k = r.loading.size - 1
    while k > 0 and u[r.loading[k - 1]] >= top - tol:
        k -= 1
    j = 0
    while j < r.release.size - 2 and u[r.release[j + 1]] >= top - tol:
        j += 1
    samples = (r.loading.size - k) + j
    return _Raw(r.label, r.loading[:k + 1], r.release[j:]), _Turn(int(r.loading[k]), int(r.release[j]), samples)


def _release_top(release: Branch) -> tuple[Branch, float]:
    """The release branch of a one-sample turn with its force at u_max estimated, and the bound, J.

    Its top sample is the loading's last one: the release force there is not measured (the step
    of a damper reversing with the velocity happens between two samples). It lies between the
    release's next force and the loading's (the curve is monotone and the release below the
    loading), so the release's two next samples are extrapolated to u_max, within those two.
    The last interval's integral then lies within ``du |F_top - F_next|`` of the trapezoid: that
    bound replaces the interval's term in the branch's integration bound.
    """
    if release.u.size < 3:
        return release, 0.0
    u, F = release.u, release.F
    slope = (F[-2] - F[-3]) / (u[-2] - u[-3])
    estimate = float(np.clip(F[-2] + slope * (u[-1] - u[-2]), min(F[-2], F[-1]), max(F[-2], F[-1])))
    du = float(u[-1] - u[-2])
    extra = du * abs(F[-1] - F[-2]) - 0.5 * du * abs(estimate - F[-2])
    return Branch(u, np.r_[F[:-1], estimate]), extra


def _turn_report(turn: _Turn, data: CycleData) -> dict[str, float]:
    out = {"samples": float(turn.samples), "force_drop_N": float(data.F[turn.arrival] - data.F[turn.departure])}
    if data.t is not None:
        out["duration_s"] = float(data.t[turn.departure] - data.t[turn.arrival])
    return out


def _turn_note(cycles: list[Cycle], tol: float, timed: bool) -> str | None:
    """One note on the turns of the cycles, if they hold more than the turning sample."""
    turns = [c.turn for c in cycles if c.turn.get("samples", 1) > 1]
    if not turns:
        return None
    drop = float(np.mean([t["force_drop_N"] for t in turns]))
    F_max = float(np.mean([c.F_max for c in cycles]))
    length = f"{np.mean([t['samples'] for t in turns]):.3g} samples"
    if timed:
        length += f" over {np.mean([t['duration_s'] for t in turns]):.4g} s"
    within = f"within {tol / MM:.3g} mm of" if tol > 0 else "at"
    return (f"turn at u_max: {len(turns)} of {len(cycles)} cycles hold {length} {within} "
            f"their largest displacement, the force falling by {drop:.4g} N ({100 * drop / F_max:.3g} % of F_max) "
            "there (a dwell relaxing the specimen, or a damper reversing with the velocity): loading ends on "
            "arrival, release starts on leaving")


# -- sign convention and degenerate data -----------------------------------------------------------------
def check_not_degenerate(data: CycleData) -> None:
    """Refuse data without a force-displacement curve: a constant displacement or force (all zero included).

    Raises
    ------
    CycleError
        If every displacement or every force is the same.
    """
    if data.u.size == 0:
        raise CycleError(f"{data.source}: no data rows")
    if np.all(data.F == 0):
        raise CycleError(f"{data.source}: every force is 0 N: no force-displacement curve (a wrong column? pick "
                         "it with --F-column)")
    for values, what, unit, flag in ((data.u, "displacement", "m", "--u-column"), (data.F, "force", "N", "--F-column")):
        if np.ptp(values) == 0:
            raise CycleError(f"{data.source}: the {what} never changes (every row {float(values[0]):g} {unit}): no "
                             f"force-displacement curve (a wrong column? pick it with {flag})")


def detect_sign(data: CycleData, delta: float) -> tuple[bool, bool] | None:
    """(flip u, flip F) that make compression positive displacement and force; None if undecided.

    The compressed end is the end of the displacement range (samples within ``delta`` of it)
    where the median ``|F|`` is larger, by at least ``SIGN_MARGIN`` of the force change between
    the ends; its force is the sign of that change.
    """
    u, F = data.u, data.F
    lo = float(np.median(F[u <= u.min() + delta]))
    hi = float(np.median(F[u >= u.max() - delta]))
    change = abs(hi - lo)
    if change == 0 or abs(abs(hi) - abs(lo)) < SIGN_MARGIN * change:
        return None
    compressed_high = abs(hi) > abs(lo)
    rest, compressed = (lo, hi) if compressed_high else (hi, lo)
    return (not compressed_high, compressed < rest)


_FLIPS = {"as-is": (False, False), "flip": (True, True), "flip-u": (True, False), "flip-F": (False, True)}


def _mode_of(flips: tuple[bool, bool]) -> str:
    return next(mode for mode, f in _FLIPS.items() if f == flips)


def apply_sign(data: CycleData, sign: str, delta: float, notes: list[str]) -> CycleData:
    """``data`` with compression positive in displacement and force (module notes: sign convention).

    Raises
    ------
    CycleError
        For an unknown ``sign``, a convention ``"auto"`` cannot decide, or a given one the data
        contradict.
    """
    if sign not in SIGN_MODES:
        raise CycleError(f"unknown sign convention {sign!r}: allowed {', '.join(SIGN_MODES)}")
    detected = detect_sign(data, delta)
    u_lo, u_hi = float(data.u.min()) / MM, float(data.u.max()) / MM
    if sign == "auto":
        if detected is None:
            raise CycleError(f"{data.source}: cannot tell the sign convention: |F| is about as large at u = "
                             f"{u_lo:.4g} mm as at u = {u_hi:.4g} mm (a load-cell offset near half the force "
                             "range?): pass --sign as-is (compression is positive u and F), flip (both "
                             "negative), flip-u or flip-F")
        flips = detected
    else:
        flips = _FLIPS[sign]
        # the flips still needed after the given ones
        if detected is not None and (detected[0] != flips[0] or detected[1] != flips[1]):
            raise CycleError(f"{data.source}: --sign {sign} contradicts the data (|F| grows towards u = "
                             f"{u_lo if detected[0] else u_hi:.4g} mm, the force "
                             f"{'falling' if detected[1] else 'rising'}): pass --sign {_mode_of(detected)} "
                             "(or auto)")
    if detected is None and (segments := _segments(-data.u if flips[0] else data.u, delta)) and segments[0][2] < 0:
        # |F| cannot tell the ends apart: the given convention must at least make the test begin
        # with a compression (from rest), or the tare would hide a loop read backwards
        raise CycleError(f"{data.source}: with --sign {sign} the test begins with a release (from the compressed "
                         "end) and |F| does not tell which end is compressed (a load-cell offset near half the "
                         "force range): pass the --sign that makes compression come first, or remove the offset")
    if flips == (False, False):
        return data
    if sign == "auto":
        what = {(True, True): "negative displacement and force", (True, False): "negative displacement",
                (False, True): "negative force"}[flips]
        notes.append(f"sign convention: this file writes compression as {what} (|F| grows towards u = "
                     f"{u_lo if flips[0] else u_hi:.4g} mm): flipped, as --sign {_mode_of(flips)} does")
    return CycleData(-data.u if flips[0] else data.u, -data.F if flips[1] else data.F, data.cycle, data.units,
                     data.source, data.t, data.notes)


# -- the analysis -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CycleAnalysis:
    """The cycles of one test, their metrics with spreads, and the averaged curves (SI).

    Attributes
    ----------
    cycles : list of Cycle
        The complete cycles, offsets removed.
    notes : list of str
        What was left out or assumed.
    offset_u : float
        Displacement at the start of loading (mean over cycles), subtracted, m.
    preload : float
        Force at the start of loading (mean over cycles), N; subtracted if ``preload_mode`` is
        ``"tare"``.
    preload_mode : str
        ``"tare"`` or ``"keep"``.
    noise_tolerance : float
        Displacement reversals smaller than this were noise, m.
    units : dict
        The file's units.
    source : str
        Where the data came from.
    """

    cycles: list[Cycle]
    notes: list[str]
    offset_u: float
    preload: float
    preload_mode: str
    noise_tolerance: float
    units: dict[str, str]
    source: str
    grid: FloatArray = field(repr=False)
    loading_mean: FloatArray = field(repr=False)
    loading_sd: FloatArray = field(repr=False)
    release_mean: FloatArray = field(repr=False)
    release_sd: FloatArray = field(repr=False)

    def values(self, metric: str) -> FloatArray:
        """One metric over the cycles."""
        return np.array([c.metrics()[metric] for c in self.cycles])

    def mean(self, metric: str) -> float:
        return float(np.mean(self.values(metric)))

    def sd(self, metric: str) -> float:
        """Sample standard deviation over cycles (NaN for one cycle)."""
        v = self.values(metric)
        return float(np.std(v, ddof=1)) if v.size > 1 else math.nan

    @property
    def eta(self) -> float:
        """The mean efficiency ratio over the cycles."""
        return self.mean("eta")

    @property
    def u_max(self) -> float:
        return self.mean("u_max_m")

    def summary(self) -> dict[str, dict[str, float]]:
        """Per metric: mean, sd over cycles and the mean integration error bound."""
        out = {}
        for m in METRICS:
            entry = {"mean": self.mean(m), "sd": self.sd(m)}
            if m in self.cycles[0].bounds():
                entry["integration_bound"] = float(np.mean([c.bounds()[m] for c in self.cycles]))
            out[m] = entry
        return out

    def averaged_points(self, branch: str = "mean") -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """An averaged curve (u m, F N, sd N or None for one cycle) without its NaN ends.

        ``branch``: ``"loading"``, ``"release"`` or ``"mean"`` (their mean: the elastic force of a
        bellow whose hysteresis is a damping symmetric in loading and release, as in the model).
        """
        if branch == "loading":
            F, sd = self.loading_mean, self.loading_sd
        elif branch == "release":
            F, sd = self.release_mean, self.release_sd
        elif branch == "mean":
            F = 0.5 * (self.loading_mean + self.release_mean)
            sd = 0.5 * np.sqrt(self.loading_sd ** 2 + self.release_sd ** 2)
        else:
            raise CycleError(f"unknown branch {branch!r}: allowed loading, release, mean")
        ok = np.isfinite(F) & (self.grid > 0)
        spread = sd[ok] if len(self.cycles) > 1 else None
        return self.grid[ok], F[ok], spread

    def to_dict(self) -> dict[str, Any]:
        """JSON form (SI, keys with units)."""
        return {
            "source": self.source, "units": self.units, "cycles_used": len(self.cycles), "notes": list(self.notes),
            "offsets": {"displacement_m": self.offset_u, "preload_N": self.preload, "preload": self.preload_mode},
            "noise_tolerance_m": self.noise_tolerance,
            "force_noise_sd_N": float(np.mean([c.noise_sd for c in self.cycles])),
            "summary": self.summary(),
            "integration_bound": "|E - trapezoid| <= sum |du| |dF| / 2 if F is monotone between samples",
            "cycles": [c.to_dict() for c in self.cycles],
            "averaged": {"u_m": self.grid, "loading_F_N": self.loading_mean, "loading_sd_N": self.loading_sd,
                         "release_F_N": self.release_mean, "release_sd_N": self.release_sd},
        }


def _check_cycle(c: Cycle, source: str) -> None:
    if c.E_compress <= 0 or c.E_release <= 0:
        raise CycleError(f"{source}: cycle {c.label} has negative work (E_compress = {c.E_compress:.4g} J, "
                         f"E_release = {c.E_release:.4g} J): compression must be positive displacement and "
                         "force (pass --sign auto, flip, flip-u or flip-F for a tester that writes compression as negative)")
    allowance = (c.bounds()["E_compress_J"] + c.bounds()["E_release_J"]
                 + 4 * math.hypot(c.loading.noise_energy_sd(c.noise_sd), c.release.noise_energy_sd(c.noise_sd)))
    if c.E_release - c.E_compress > allowance:
        raise CycleError(f"{source}: cycle {c.label} releases more energy than it stored (eta = {c.eta:.4g}): "
                         "not a passive specimen's cycle (loading and release swapped, or time order lost?)")
    for name, b in (("loading", c.loading), ("release", c.release)):
        drop, at = b.largest_drop()
        if drop > FORCE_DROP_FRACTION * abs(c.F_max) + 6 * c.noise_sd:
            raise CycleError(f"{source}: cycle {c.label}, {name} branch: the force falls by {drop:.4g} N as the "
                             f"compression grows to {at / MM:.4g} mm, beyond the noise ({c.noise_sd:.2g} N): "
                             "not a spring's monotonic curve (buckling or slipping?)")


def analyse_cycles(data: CycleData, *, preload: str = "tare", noise_tolerance: float | None = None,
                   sign: str = "auto") -> CycleAnalysis:
    """The cycles of ``data`` with their metrics, spreads and averaged curves.

    Parameters
    ----------
    data : CycleData
        Rows in time order, SI.
    preload : {"tare", "keep"}
        ``"tare"``: the mean force at the start of loading is a load-cell offset, subtracted.
    noise_tolerance : float, optional
        Displacement reversals smaller than this are noise, m (default 2 % of the range).
    sign : str
        One of ``SIGN_MODES`` (module notes: sign convention).

    Raises
    ------
    CycleError
        For data that cannot be a load-unload cycle (module notes).
    """
    if preload not in PRELOAD_MODES:
        raise CycleError(f"unknown preload handling {preload!r}: allowed {', '.join(PRELOAD_MODES)}")
    check_not_degenerate(data)
    if data.u.size < 5:
        raise CycleError(f"{data.source} has {data.u.size} data rows: a load-unload cycle needs many more")
    span = float(np.ptp(data.u))
    delta = DEFAULT_NOISE_FRACTION * span if noise_tolerance is None else float(noise_tolerance)
    if not (math.isfinite(delta) and 0 < delta < span):
        raise CycleError(f"invalid noise tolerance {delta / MM:g} mm: allowed 0 < tolerance < the displacement "
                         f"range {span / MM:.4g} mm")
    notes: list[str] = list(data.notes)
    data = apply_sign(data, sign, delta, notes)
    raw = _complete(_split(data, delta, notes), data.u, data.source, notes)
    turn_tol = turn_tolerance(data.u)
    trimmed = [_trim_turn(r, data.u, turn_tol) for r in raw]
    raw = [r for r, _ in trimmed]
    offset = float(np.mean([data.u[r.loading].min() for r in raw]))
    # The preload: the force at the start of each loading (repeated points there averaged), and its
    # mean over the cycles (which also averages its noise).
    starts = []
    for r in raw:
        first = data.u[r.loading].min()
        starts.append(float(np.mean(data.F[r.loading][data.u[r.loading] == first])))
    preload_N = float(np.mean(starts))
    shift = preload_N if preload == "tare" else 0.0
    cycles = []
    for r, (_, turn) in zip(raw, trimmed):
        rows = np.concatenate([r.loading, r.release])
        sigma = force_noise_sd(data.F[rows])
        report = _turn_report(turn, data)
        release = Branch.from_points(data.u[r.release] - offset, data.F[r.release] - shift)
        if turn.samples == 1:
            release, report["release_top_bound_J"] = _release_top(release)
        c = Cycle(r.label, Branch.from_points(data.u[r.loading] - offset, data.F[r.loading] - shift),
                  release, sigma, report)
        _check_cycle(c, data.source)
        cycles.append(c)
    note = _turn_note(cycles, turn_tol, data.t is not None)
    if note:
        notes.append(note)
    grid = np.linspace(0.0, min(c.u_max for c in cycles), GRID_POINTS)

    def on_grid(b: Branch) -> FloatArray:
        return np.interp(grid, b.u, b.F, left=np.nan, right=np.nan)

    def release_curve(c: Cycle) -> Branch:
        # The release branch's sample at u_max is its turn's last one (the loading's last sample
        # for a turn of one sample, a dwell's relaxed force, a damper's step): a force of the turn,
        # not of the release curve, so the averaged release curve ends below it. (The energy keeps
        # it, within the stated integration bound.)
        return Branch(c.release.u[:-1], c.release.F[:-1])

    loads = np.array([on_grid(c.loading) for c in cycles])
    releases = np.array([on_grid(release_curve(c)) for c in cycles])
    # A cycle starting a hair above the mean start has NaN at the first grid point; grid points no
    # cycle covers stay NaN (NumPy warns about those empty slices: expected here).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        if len(cycles) > 1:
            load_sd, release_sd = np.nanstd(loads, axis=0, ddof=1), np.nanstd(releases, axis=0, ddof=1)
        else:
            load_sd = release_sd = np.full(grid.size, np.nan)
        return CycleAnalysis(cycles, notes, offset, preload_N, preload, delta, data.units, data.source, grid,
                             np.nanmean(loads, axis=0), load_sd, np.nanmean(releases, axis=0), release_sd)


def analyse_cycle_file(path: str | Path, *, u_unit: str | None = None, F_unit: str | None = None,
                       flip_sign: bool = False, preload: str = "tare", noise_tolerance: float | None = None,
                       sign: str = "auto", reading: ReadingOptions | None = None) -> CycleAnalysis:
    """:func:`analyse_cycles` of a cycle file (see :func:`tmpjump.measurements.cycle_file.read_cycle_file`).

    ``flip_sign``: the tester writes compression as negative displacement and force (``sign="flip"``).
    ``reading``: column choice, units and decimal separator for the reader.
    """
    data = read_cycle_file(path, u_unit=u_unit, F_unit=F_unit, options=reading)
    if flip_sign:
        if sign not in ("auto", "flip"):
            raise CycleError(f"--flip-sign and --sign {sign} disagree: give one")
        sign = "flip"
    return analyse_cycles(data, preload=preload, noise_tolerance=noise_tolerance, sign=sign)


def is_cycle(data: CycleData) -> bool:
    """True if the displacement rises and falls again beyond the default noise tolerance (a cycle,
    not a single loading curve)."""
    span = float(np.ptp(data.u))
    return span > 0 and any(s[2] < 0 for s in _segments(data.u, DEFAULT_NOISE_FRACTION * span))
