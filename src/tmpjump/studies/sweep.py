"""Parametric studies (the paper's Section 4, and beyond): designs from parameter values, run in batches.

A study is a list of *points*, each a few parameter values in user units (alpha in deg, lengths
in mm, masses in g, N an integer), applied to a *base* experiment (a preset with design
flags). Points come from one parameter's values, a full grid over several, or a random sample
inside bounds. Each point becomes a validated :class:`~tmpjump.model.jumper.Jumper` (or a row with the
reason it is invalid) and all jumpers go through the batch engine together
(:func:`tmpjump.studies.distributed.evaluate`), serially or on dask.

:func:`one_at_a_time_rows` is the paper's one-at-a-time study in the row format of
:mod:`tmpjump.paper.trends`, on the batch engine.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from tmpjump.simulation.batch import METRIC_KEYS, BatchOptions
from tmpjump.model.design import TMPDesign
from tmpjump.model.jumper import Jumper, compression_from
from tmpjump.studies.checkpoint import Checkpoint
from tmpjump.studies.distributed import DEFAULT_CHUNK_SIZE, RunReport, evaluate
from tmpjump.errors import InvalidParameterError
from tmpjump.paper.published import PARAMETRIC_RANGES
from tmpjump.model.presets import preset_design, preset_jumper
from tmpjump.paper.readings import Reading
from tmpjump.paper.trends import StudyRow as TrendRow
from tmpjump.units import DEG, GRAM, MM


@dataclass(frozen=True)
class Parameter:
    """A parameter a study can vary: its MODEL.md name, user unit and conversion to SI."""

    name: str
    unit: str
    to_si: float
    kind: str  # "design", "experiment" or "release"
    integer: bool = False

    @property
    def column(self) -> str:
        """Column name in user units, e.g. ``alpha_deg``."""
        return f"{self.name}_{self.unit}" if self.unit in ("deg", "mm", "g") else self.name


PARAMETERS: dict[str, Parameter] = {p.name: p for p in (
    Parameter("N", "", 1.0, "design", integer=True),
    Parameter("alpha", "deg", DEG, "design"),
    Parameter("c", "mm", MM, "design"),
    Parameter("d", "mm", MM, "design"),
    Parameter("l", "mm", MM, "design"),
    Parameter("m", "mm", MM, "design"),
    Parameter("kM_hat", "N/rad", 1.0, "design"),
    Parameter("kS_hat", "N/rad", 1.0, "design"),
    Parameter("theta_M0", "deg", DEG, "design"),
    Parameter("theta_1", "deg", DEG, "design"),
    Parameter("theta_2", "deg", DEG, "design"),
    Parameter("main_fold_coefficient", "", 1.0, "design"),
    Parameter("eta", "", 1.0, "experiment"),
    Parameter("m1", "g", GRAM, "experiment"),
    Parameter("m2", "g", GRAM, "experiment"),
    Parameter("folding_ratio", "", 1.0, "release"),
    Parameter("compression", "mm", MM, "release"),
)}
"""Sweepable parameters by MODEL.md name (``compression`` is the release compression u_max)."""

MAX_STUDY_POINTS = 1_000_000
"""Most designs in one study (about 80 minutes on the batch engine on one core; more is a
mistyped step rather than a plan)."""

ALIASES: dict[str, str] = {p.column: p.name for p in PARAMETERS.values() if p.column != p.name}
ALIASES["u_max"] = "compression"


def parameter(name: str) -> Parameter:
    """The parameter called ``name`` (MODEL.md name, or with its unit: ``alpha_deg``, ``d_mm``)."""
    key = ALIASES.get(name, name)
    if key not in PARAMETERS:
        raise InvalidParameterError("--param", name, "one of " + ", ".join(PARAMETERS)
                                    + " (units: angles deg, lengths mm, masses g)")
    return PARAMETERS[key]


# -- values ------------------------------------------------------------------------------------
def _number(text: str, name: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InvalidParameterError(f"--values for {name}", repr(text), "numbers, as START:STOP:STEP, "
                                    "LO:HI (bounds of --samples) or V1,V2,...") from None
    if not math.isfinite(value):
        raise InvalidParameterError(f"--values for {name}", text, "finite numbers")
    return value


def parse_values(name: str, spec: str) -> tuple[float, ...]:
    """Values of a parameter from ``START:STOP:STEP`` (STOP included when on the grid) or ``V1,V2,...``.

    Raises
    ------
    InvalidParameterError
        For a malformed, empty or reversed range, or a non-integer value of N.
    """
    p = parameter(name)
    spec = spec.strip()
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise InvalidParameterError(f"--values for {p.name}", spec, "START:STOP:STEP (a grid needs a step; "
                                        "LO:HI bounds are for --samples)")
        start, stop, step = (_number(s, p.name) for s in parts)
        if step <= 0:
            raise InvalidParameterError(f"--values for {p.name}", spec, "a step > 0")
        if stop < start:
            raise InvalidParameterError(f"--values for {p.name}", spec,
                                        f"STOP >= START (a reversed range: did you mean {stop:g}:{start:g}:{step:g}?)")
        steps = (stop - start) / step * (1 + 1e-12) + 1e-9
        if not steps < MAX_STUDY_POINTS:  # before any list is made (30:70:1e-9 is 4e10 points)
            raise InvalidParameterError(f"--values for {p.name}", spec,
                                        f"at most {MAX_STUDY_POINTS:,} values (this range has {steps + 1:.3g})")
        count = int(math.floor(steps)) + 1
        values = tuple(_grid_value(start + i * step) for i in range(count))
    else:
        values = tuple(_number(s, p.name) for s in spec.split(",") if s.strip())
    if not values:
        raise InvalidParameterError(f"--values for {p.name}", repr(spec), "at least one value")
    if p.integer and any(v != round(v) for v in values):
        raise InvalidParameterError(f"--values for {p.name}", spec, f"whole numbers ({p.name} is an integer)")
    return values


def parse_bounds(name: str, spec: str) -> tuple[float, float]:
    """Sampling bounds ``LO:HI`` of a parameter (LO < HI)."""
    p = parameter(name)
    parts = spec.strip().split(":")
    if len(parts) != 2:
        raise InvalidParameterError(f"--values for {p.name}", spec, "LO:HI bounds for --samples")
    lo, hi = (_number(s, p.name) for s in parts)
    if not lo < hi:
        raise InvalidParameterError(f"--values for {p.name}", spec, "LO < HI (an empty or reversed range)")
    return lo, hi


def _grid_value(x: float) -> float:
    """A grid value rounded to 12 decimals (30.000000000000004 -> 30.0); huge values as they are
    (rounding 1e308 to 12 decimals overflows)."""
    return float(np.round(x, 12)) if abs(x) < 1e15 else float(x)


def check_grid_size(axes: Sequence[tuple[str, Sequence[float]]]) -> None:
    """Raise InvalidParameterError if the grid of ``axes`` has more than MAX_STUDY_POINTS designs."""
    size = math.prod(len(vals) for _, vals in axes)
    if size > MAX_STUDY_POINTS:
        raise InvalidParameterError("grid", f"{size:,} designs (" + " x ".join(str(len(v)) for _, v in axes) + ")",
                                    f"at most {MAX_STUDY_POINTS:,} designs")


def grid(axes: Sequence[tuple[str, Sequence[float]]]) -> list[dict[str, float]]:
    """Every combination of the axes' values (the last axis varies fastest)."""
    names = [parameter(n).name for n, _ in axes]
    if len(set(names)) != len(names):
        raise InvalidParameterError("--param", ", ".join(names), "each parameter at most once")
    check_grid_size(axes)
    return [dict(zip(names, combo)) for combo in itertools.product(*(vals for _, vals in axes))]


def random_points(bounds: dict[str, tuple[float, float]], samples: int, seed: int) -> list[dict[str, float]]:
    """``samples`` points drawn uniformly inside the bounds (integers uniformly for N)."""
    if not (isinstance(samples, int) and 1 <= samples <= MAX_STUDY_POINTS):
        raise InvalidParameterError("--samples", samples, f"an integer from 1 to {MAX_STUDY_POINTS:,}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidParameterError("--seed", seed, "an integer >= 0")
    rng = np.random.default_rng(seed)
    columns = {}
    for name, (lo, hi) in bounds.items():
        p = parameter(name)
        if p.integer:
            lo_i, hi_i = math.ceil(lo), math.floor(hi)
            if lo_i > hi_i:
                raise InvalidParameterError(f"--values for {p.name}", f"{lo:g}:{hi:g}", "bounds holding a whole number")
            columns[p.name] = rng.integers(lo_i, hi_i + 1, size=samples).astype(float)
        else:
            columns[p.name] = rng.uniform(lo, hi, size=samples)
    return [{k: float(v[i]) for k, v in columns.items()} for i in range(samples)]


def study_bounds() -> dict[str, tuple[float, float]]:
    """The parametric study's bounds (Table 2) by parameter name, user units."""
    return {parameter(k).name: v for k, v in PARAMETRIC_RANGES.items()}


# -- the base experiment and the jumper of a point ------------------------------------------------
@dataclass(frozen=True)
class StudyBase:
    """The experiment every point modifies: a design, masses, eta and how far it is compressed.

    ``release`` is ``("folding_ratio", R_F)`` (the compression follows each design, as in the
    paper's study) or ``("compression", mm)`` (the same compression for all).
    """

    design: TMPDesign
    eta: float
    m1: float
    m2: float
    release: tuple[str, float]
    g: float = 9.81
    liftoff: str = "contact-force"

    @classmethod
    def from_jumper(cls, jumper: Jumper, release: tuple[str, float]) -> "StudyBase":
        return cls(jumper.design, jumper.eta, jumper.m1, jumper.m2, release, jumper.g, jumper.liftoff)

    def jumper(self, point: dict[str, float]) -> Jumper:
        """The validated jumper of a point (values in user units).

        Raises
        ------
        InvalidParameterError
            If the point's design or experiment is invalid.
        """
        experiment = {"eta": self.eta, "m1": self.m1, "m2": self.m2}
        release = self.release
        for name, value in point.items():
            p = parameter(name)
            if p.kind == "experiment":
                experiment[p.name] = value * p.to_si
            elif p.kind == "release":
                release = (p.name, value)
        design = self.design_for(point)
        kind, value = release
        u_max = compression_from(design, **({"folding_ratio": value} if kind == "folding_ratio"
                                            else {"compression_mm": value}))
        return Jumper(design=design, u_max=u_max, g=self.g, liftoff=self.liftoff, **experiment)  # type: ignore

    def design_for(self, point: dict[str, float]) -> TMPDesign:
        """The base design with the point's design parameters (user units) applied (validated)."""
        changes = {}
        for name, value in point.items():
            p = parameter(name)
            if p.kind == "design":
                changes[p.name] = int(value) if p.integer and value == round(value) else value * p.to_si
        return self.design.replace(**changes) if changes else self.design

    def check_values(self, name: str, values: Sequence[float]) -> None:
        """Reject values outside the parameter's own allowed range (one clear error).

        A value valid for the parameter that makes a particular design fail (say, a compression
        beyond the fold range of a short bellow) is not an input error: its row says why.
        """
        p = parameter(name)
        own = {"compression": "u_max"}.get(p.name, p.name)
        for value in values:
            try:
                self.jumper({p.name: value})
            except InvalidParameterError as exc:
                if exc.name in (own, p.name, f"--values for {p.name}"):
                    raise InvalidParameterError(f"--values for {p.name}", f"{value:g}", exc.allowed) from exc


# -- running ------------------------------------------------------------------------------------
@dataclass
class PointResult:
    """One point of a study: its values (user units), its jumper, its results (SI), or why it failed."""

    index: int
    point: dict[str, float]
    jumper: Jumper | None
    metrics: dict[str, float] = field(default_factory=dict)
    error: str = ""

    @property
    def ok(self) -> bool:
        return not self.error

    def as_dict(self) -> dict[str, Any]:
        """JSON form: the point, the design in MODEL.md names (SI), the metrics, the error."""
        return {
            "index": self.index,
            "point": {parameter(k).column: v for k, v in self.point.items()},
            "design": self.jumper.to_dict() if self.jumper is not None else None,
            "folding_ratio": self.jumper.folding_ratio if self.jumper is not None else None,
            "metrics": dict(self.metrics),
            "error": self.error or None,
        }


def run_study(
    base: StudyBase,
    points: Sequence[dict[str, float]],
    options: BatchOptions = BatchOptions(),
    *,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    progress: Callable[[int], None] | None = None,
    checkpoint: Checkpoint | None = None,
    report: RunReport | None = None,
    notice: Callable[[str], None] | None = None,
) -> list[PointResult]:
    """Every point on the batch engine; invalid points and failed jumps are rows with their reason.

    ``checkpoint``, ``report`` and ``notice`` are those of :func:`tmpjump.studies.distributed.evaluate`.
    """
    if not points:
        raise InvalidParameterError("study", "no points", "at least one design")
    rows = []
    valid: list[Jumper] = []
    where: list[int] = []
    for i, point in enumerate(points):
        try:
            jumper = base.jumper(point)
        except InvalidParameterError as exc:
            rows.append(PointResult(i, dict(point), None, {k: math.nan for k in METRIC_KEYS}, f"invalid design: {exc}"))
            continue
        rows.append(PointResult(i, dict(point), jumper))
        valid.append(jumper)
        where.append(i)
    if valid:
        ev = evaluate(valid, options, chunk_size=chunk_size, scheduler=scheduler, workers=workers,
                      serial=serial, progress=progress, checkpoint=checkpoint, report=report, notice=notice)
        for k, i in enumerate(where):
            rows[i].metrics = ev.metrics(k)
            rows[i].error = ev.error[k] or _non_finite(rows[i].metrics)
    return rows


def _non_finite(metrics: dict[str, float]) -> str:
    """The reason a row whose jump "succeeded" still failed: a NaN or infinite result (else "")."""
    bad = [f"{k} = {v!r}" for k, v in metrics.items() if not math.isfinite(v)]
    return ("non-finite results: " + ", ".join(bad[:3]) + " (a parameter far outside a physical design)") if bad else ""


def one_at_a_time_rows(
    parameter_name: str,
    values: Sequence[float],
    reading: Reading,
    *,
    folding_ratio: float = 0.75,
    options: BatchOptions = BatchOptions(),
    **run: Any,
) -> list[TrendRow]:
    """The paper's one-at-a-time study on the batch engine, as rows of :mod:`tmpjump.paper.trends`.

    Parameters
    ----------
    parameter_name : str
        ``"N"``, ``"d_mm"``, ``"alpha_deg"`` (the keys of ``trends.STUDY_VALUES``) or any name
        :func:`parameter` knows.
    values : sequence of float
        The values, user units.
    reading : Reading
        Model options applied to the ``parametric-base`` design.
    folding_ratio : float
        Release folding ratio of every design (the paper: 0.75).
    options : BatchOptions
        Batch integrator settings.
    **run
        ``serial``, ``workers``, ``scheduler``, ``chunk_size`` of :func:`run_study`.

    Returns
    -------
    list of tmpjump.paper.trends.StudyRow
        Rows of :class:`tmpjump.paper.trends.StudyRow`: NaN and ``error`` where a design failed.
    """
    p = parameter(parameter_name)
    design = preset_design("parametric-base").replace(**reading.overrides)
    base = StudyBase.from_jumper(preset_jumper("parametric-base", design=design), ("folding_ratio", folding_ratio))
    rows = run_study(base, [{p.name: float(v)} for v in values], options, **run)
    out = []
    for r in rows:
        m = r.metrics
        out.append(TrendRow(parameter_name, float(r.point[p.name]), m["airtime_s"], m["clearance_m"],
                                   m["airtime_linear_s"], m["clearance_linear_m"], m["R_n"], m["F_max_N"],
                                   r.error))
    return out

