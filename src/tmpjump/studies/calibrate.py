"""Calibration: least-squares fits of model options and parameters to published or measured data.

Targets are either **jump metrics** (airtime and clearance of one or more jumpers: the paper's
analytical or experimental jumping table, or a user's CSV) or **force-displacement points** of
one design (a user's CSV). Parameters:

* model options shared by every target: ``theta_M0``, ``theta_1``, ``theta_2`` (deg) and
  ``main_fold_coefficient`` (A_M);
* design parameters ``kM_hat``, ``kS_hat`` (N/rad) and ``eta``: fitted *per design* (the two
  prototypes carry different creases and efficiencies), named ``kS_hat[nonlinear]`` and so on
  when the targets hold several designs.

Residuals: ``(model - data) / sd`` where a spread is known (the experimental table, a CSV with
sd columns), else relative ``(model - data) / data`` for jump metrics and N for forces. Fit:
:func:`scipy.optimize.least_squares` (trust region, with bounds) with a forward-difference
Jacobian whose perturbed models all run in *one* batch of the batch engine. Standard errors
come from that Jacobian at the optimum: ``sqrt(diag(s2 (J^T J)^-1))`` with ``s2 = 1`` for
sd-weighted residuals and the residual variance ``|r|^2 / (m - n)`` otherwise (undefined, NaN,
when there are no more data than parameters).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from scipy.optimize import least_squares

from tmpjump.simulation.batch import BatchOptions
from tmpjump.model.design import TMPDesign
from tmpjump.model.jumper import Jumper
from tmpjump.studies.distributed import evaluate
from tmpjump.errors import InvalidParameterError, OutOfRangeError, TMPJumpError
from tmpjump.model.bellow_force import force
from tmpjump.paper.published import JUMP_ANALYTICAL, JUMP_EXPERIMENTAL, JumpMeasurement
from tmpjump.model.presets import preset_jumper
from tmpjump.file_io import csv_float, read_csv_table
from tmpjump.units import DEG, MM

if TYPE_CHECKING:  # the measured-cycle analysis is imported where a cycle file is read
    from tmpjump.measurements.cycle import CycleAnalysis


@dataclass(frozen=True)
class ParameterSpec:
    """A calibratable quantity: where it lives, its unit, its conversion to SI and its search bounds."""

    key: str
    unit: str
    to_si: float
    bounds: tuple[float, float]  # user units
    shared: bool


SPECS: dict[str, ParameterSpec] = {s.key: s for s in (
    ParameterSpec("theta_M0", "deg", DEG, (40.0, 85.0), True),
    ParameterSpec("theta_1", "deg", DEG, (10.0, 60.0), True),
    ParameterSpec("theta_2", "deg", DEG, (45.0, 89.0), True),
    ParameterSpec("main_fold_coefficient", "", 1.0, (0.5, 64.0), True),
    ParameterSpec("kM_hat", "N/rad", 1.0, (1e-4, 1.0), False),
    ParameterSpec("kS_hat", "N/rad", 1.0, (1e-4, 1.0), False),
    ParameterSpec("eta", "", 1.0, (0.2, 1.0), False),
)}
"""The parameters ``--fit`` accepts."""

FAILED_RESIDUAL = 1e3
"""Least residual of a datum whose model cannot be computed (invalid design, fold limit, no
lift-off); :func:`calibrate` raises it to 1000 times the largest residual at the start, so that
a failed point never looks better than a real misfit, however large (precisely measured data
weighted by a tiny spread has residuals far above 1e3)."""


@dataclass(frozen=True)
class JumpTarget:
    """Measured airtime (s) and clearance (m) of one jumper, with spreads (0: unknown)."""

    label: str
    jumper: Jumper
    airtime: float
    clearance: float
    airtime_sd: float = 0.0
    clearance_sd: float = 0.0


@dataclass(frozen=True)
class ForceTarget:
    """Measured force-displacement points of one design: u (m), F (N), optional spread (N)."""

    label: str
    design: TMPDesign
    u: np.ndarray
    F: np.ndarray
    sd: np.ndarray | None = None


Target = JumpTarget | ForceTarget


@dataclass(frozen=True)
class FitParameter:
    """One entry of the fitted vector: a spec, and the design it belongs to (None: all)."""

    spec: ParameterSpec
    design: str | None

    @property
    def name(self) -> str:
        return self.spec.key if self.design is None else f"{self.spec.key}[{self.design}]"


# -- targets --------------------------------------------------------------------------------------
def paper_targets(table: str, design_options: dict[str, Any] | None = None) -> list[JumpTarget]:
    """The jumping table's rows for both prototypes: ``"analytical"`` or ``"experimental"``.

    ``design_options``: model-option overrides (TMPDesign fields, SI) applied to both prototypes.
    """
    tables: dict[str, dict[str, JumpMeasurement]] = {"analytical": JUMP_ANALYTICAL, "experimental": JUMP_EXPERIMENTAL}
    if table not in tables:
        raise InvalidParameterError("--target", table, "analytical, experimental, or --csv FILE")
    out = []
    for preset, m in tables[table].items():
        base = preset_jumper(preset)
        jumper = base.replace(design=base.design.replace(**(design_options or {})))
        out.append(JumpTarget(preset, jumper, m.airtime, m.clearance, m.airtime_sd, m.clearance_sd))
    return out


FORCE_COLUMNS = ("u_mm", "F_N")
JUMP_COLUMNS = ("airtime_s", "clearance_m")


def csv_targets(path: str | Path, base: Jumper) -> list[Target]:
    """Targets from a user's CSV file.

    * force-displacement: columns ``u_mm, F_N`` (optional ``F_sd_N``): points of the base design;
    * jump metrics: columns ``airtime_s, clearance_m`` (optional ``airtime_sd_s, clearance_sd_m``,
      ``preset`` to name a preset's jumper per row, ``compression_mm`` for its release):
      one target per row, by default the base jumper.
    """
    header, rows = read_csv_table(path, (FORCE_COLUMNS, JUMP_COLUMNS))
    if all(c in header for c in FORCE_COLUMNS):
        u = np.array([csv_float(r, "u_mm", path) for r in rows]) * MM
        F = np.array([csv_float(r, "F_N", path) for r in rows])
        sd = np.array([csv_float(r, "F_sd_N", path) for r in rows]) if "F_sd_N" in header else None
        if sd is not None and np.any(sd <= 0):
            raise InvalidParameterError("F_sd_N", "a value <= 0", "spreads > 0 N")
        _check_reach(base.design, u)
        return [ForceTarget("csv", base.design, u, F, sd)]
    out: list[Target] = []
    for r in rows:
        jumper = base
        label = "csv"
        if r.get("preset"):
            label = r["preset"]
            own = preset_jumper(label)
            jumper = own.replace(design=own.design.replace(**_options_of(base.design)))
        if r.get("compression_mm"):
            jumper = jumper.replace(u_max=csv_float(r, "compression_mm", path) * MM)
        sds = [csv_float(r, c, path) if r.get(c) else 0.0 for c in ("airtime_sd_s", "clearance_sd_m")]
        if any(s < 0 for s in sds):
            raise InvalidParameterError("airtime_sd_s/clearance_sd_m", "a negative spread", "spreads >= 0")
        values = [csv_float(r, c, path) for c in JUMP_COLUMNS]
        if any(v <= 0 for v in values):
            raise InvalidParameterError("airtime_s/clearance_m", "a value <= 0", "measured values > 0")
        out.append(JumpTarget(label, jumper, values[0], values[1], *sds))
    return out


def _check_reach(design: TMPDesign, u: np.ndarray) -> None:
    lo, hi = design.full_stretch_compression, design.full_fold_compression
    bad = (u <= lo) | (u >= hi)
    if np.any(bad):
        raise InvalidParameterError("u_mm", f"{u[np.flatnonzero(bad)[0]] / MM:g}",
                                    f"{lo / MM:.6g} < u < {hi / MM:.6g} mm (the design's reachable range)")


def force_points_target(label: str, base: Jumper, u: np.ndarray, F: np.ndarray) -> ForceTarget:
    """Measured force points (u m, F N) of the base design, within its reachable range."""
    _check_reach(base.design, u)
    return ForceTarget(label, base.design, np.asarray(u, float), np.asarray(F, float))


def cycle_target(analysis: CycleAnalysis, base: Jumper, branch: str = "mean") -> ForceTarget:
    """The averaged curve of a measured load-unload test as force points of the base design.

    ``branch``: ``"mean"`` (default: the mean of compression and release, the elastic force when
    the hysteresis is a damping symmetric in loading and release, as in the model), ``"loading"``
    or ``"release"``. The residuals are weighted by the standard error of the averaged curve (the
    spread over the cycles divided by the square root of their number) when every point has one.
    """
    u, F, sd = analysis.averaged_points(branch)
    _check_reach(base.design, u)
    if sd is not None and not np.all(np.isfinite(sd) & (sd > 0)):
        sd = None  # identical cycles (or a point one cycle misses): no usable spread, unweighted
    error = None if sd is None else sd / np.sqrt(len(analysis.cycles))
    return ForceTarget(f"{analysis.source} ({branch})", base.design, u, F, error)


def _options_of(design: TMPDesign) -> dict[str, Any]:
    """The model options of a design (carried to the presets named in a CSV)."""
    return {k: getattr(design, k) for k in ("theta_M0", "theta_1", "theta_2", "main_fold_coefficient", "crease_law")}


def fit_parameters(names: Sequence[str], targets: Sequence[Target]) -> list[FitParameter]:
    """The fitted vector for ``names``: shared options once, design parameters once per design."""
    if not names:
        raise InvalidParameterError("--fit", "none", "at least one of " + ", ".join(SPECS))
    designs = list(dict.fromkeys(t.label for t in targets))
    out = []
    for name in names:
        if name not in SPECS:
            raise InvalidParameterError("--fit", name, "names among " + ", ".join(SPECS))
        spec = SPECS[name]
        if spec.key == "eta" and all(isinstance(t, ForceTarget) for t in targets):
            raise InvalidParameterError("--fit", name, "a parameter the force-displacement points depend on "
                                        "(eta only changes jumps)")
        if spec.shared or len(designs) == 1:
            out.append(FitParameter(spec, None))
        else:
            out += [FitParameter(spec, d) for d in designs]
    if len({p.name for p in out}) != len(out):
        raise InvalidParameterError("--fit", ",".join(names), "each parameter once")
    return out


# -- the model of a parameter vector --------------------------------------------------------------------
def _start_value(p: FitParameter, targets: Sequence[Target]) -> float:
    t = next(t for t in targets if p.design is None or t.label == p.design)
    if p.spec.key == "eta":
        return t.jumper.eta  # type: ignore[union-attr]
    design = t.jumper.design if isinstance(t, JumpTarget) else t.design
    return getattr(design, p.spec.key) / p.spec.to_si


def _changes(params: Sequence[FitParameter], values: Sequence[float], target: Target) -> tuple[dict[str, float], float | None]:
    """The design changes (SI) and eta that the fitted values (user units) give for one target."""
    design_changes: dict[str, float] = {}
    eta = None
    for p, v in zip(params, values):
        if p.design is not None and p.design != target.label:
            continue
        if p.spec.key == "eta":
            eta = float(v)
        else:
            design_changes[p.spec.key] = float(v) * p.spec.to_si
    return design_changes, eta


def _applied_design(params: Sequence[FitParameter], values: Sequence[float], target: ForceTarget) -> TMPDesign:
    """The force target's design with the fitted values applied; may raise InvalidParameterError."""
    design_changes, _ = _changes(params, values, target)
    return target.design.replace(**design_changes)


def _applied_jumper(params: Sequence[FitParameter], values: Sequence[float], target: JumpTarget) -> Jumper:
    """The jump target's jumper with the fitted values applied; may raise InvalidParameterError."""
    design_changes, eta = _changes(params, values, target)
    j = target.jumper
    return j.replace(design=j.design.replace(**design_changes), **({"eta": eta} if eta is not None else {}))


@dataclass
class Calibration:
    """Residuals and Jacobian of a set of targets in the fitted parameters."""

    targets: list[Target]
    params: list[FitParameter]
    options: BatchOptions = field(default_factory=BatchOptions)
    relative_step: float = 1e-5
    evaluations: int = 0
    failed_residual: float = FAILED_RESIDUAL
    _cache: dict = field(default_factory=dict, repr=False)  # parameter vector -> model values

    @property
    def data_count(self) -> int:
        return sum(2 if isinstance(t, JumpTarget) else t.u.size for t in self.targets)

    @property
    def weighted(self) -> bool:
        """True if every residual is divided by a known spread (absolute standard errors)."""
        return all((t.airtime_sd > 0 and t.clearance_sd > 0) if isinstance(t, JumpTarget) else t.sd is not None
                   for t in self.targets)

    def model(self, vectors: np.ndarray) -> np.ndarray:
        """Model values (rows: vectors; columns: data, in target order), NaN where not computable.

        Vectors seen before are not recomputed (the solver asks for the residuals and the
        Jacobian at the same point).
        """
        keys = [np.asarray(v, dtype=float).tobytes() for v in vectors]
        todo = [i for i, key in enumerate(keys) if key not in self._cache]
        if todo:
            fresh = self._compute(vectors[todo])
            for i, row in zip(todo, fresh):
                self._cache[keys[i]] = row
        return np.array([self._cache[key] for key in keys])

    def _compute(self, vectors: np.ndarray) -> np.ndarray:
        k = vectors.shape[0]
        out = np.full((k, self.data_count), np.nan)
        jumpers: list[Jumper] = []
        where: list[tuple[int, int]] = []
        for row, values in enumerate(vectors):
            col = 0
            for t in self.targets:
                if isinstance(t, ForceTarget):
                    try:
                        out[row, col:col + t.u.size] = force(_applied_design(self.params, values, t), t.u)
                    except (InvalidParameterError, OutOfRangeError):
                        pass  # stays NaN: the optimiser sees an infeasible point
                    col += t.u.size
                    continue
                try:
                    jumpers.append(_applied_jumper(self.params, values, t))
                    where.append((row, col))
                except InvalidParameterError:
                    pass
                col += 2
        self.evaluations += k
        if jumpers:
            ev = evaluate(jumpers, self.options, linear=False, serial=True)
            for n, (row, col) in enumerate(where):
                out[row, col] = ev.tmp.airtime[n]
                out[row, col + 1] = ev.tmp.clearance[n]
        return out

    def data(self) -> tuple[np.ndarray, np.ndarray]:
        """Data values and the divisor of each residual (the spread, or the datum for relative ones)."""
        values, scale = [], []
        for t in self.targets:
            if isinstance(t, ForceTarget):
                values += list(t.F)
                scale += list(t.sd) if t.sd is not None else [1.0] * t.u.size
            else:
                values += [t.airtime, t.clearance]
                scale += [t.airtime_sd if t.airtime_sd > 0 else t.airtime,
                          t.clearance_sd if t.clearance_sd > 0 else t.clearance]
        return np.array(values), np.array(scale)

    def residuals_of(self, model: np.ndarray) -> np.ndarray:
        data, scale = self.data()
        r = (model - data) / scale
        return np.where(np.isfinite(r), r, self.failed_residual)

    def residuals(self, values: np.ndarray) -> np.ndarray:
        return self.residuals_of(self.model(np.atleast_2d(values))[0])

    def steps(self, values: np.ndarray) -> np.ndarray:
        """Forward-difference steps, inward at an upper bound."""
        h = self.relative_step * np.maximum(np.abs(values), 1e-3)
        upper = np.array([p.spec.bounds[1] for p in self.params])
        return np.where(values + h > upper, -h, h)

    def jacobian(self, values: np.ndarray) -> np.ndarray:
        """d residual / d parameter (user units), all perturbed models in one batch."""
        h = self.steps(values)
        vectors = np.vstack([values, values + np.diag(h)])
        model = self.model(vectors)
        r = np.array([self.residuals_of(m) for m in model])
        return ((r[1:] - r[0]) / h[:, None]).T


@dataclass
class CalibrationResult:
    """Fitted values (user units) with standard errors, residuals and model values at the optimum."""

    params: list[FitParameter]
    start: np.ndarray
    values: np.ndarray
    standard_errors: np.ndarray
    residuals: np.ndarray
    model: np.ndarray
    data: np.ndarray
    cost: float
    dof: int
    weighted: bool
    evaluations: int
    message: str
    targets: list[Target]

    def fitted(self) -> dict[str, dict[str, float | str]]:
        """By parameter name: value, standard error and start (user units) and value in SI."""
        return {p.name: {"value": float(v), "standard_error": float(se), "start": float(s),
                         "unit": p.spec.unit, "value_si": float(v) * p.spec.to_si}
                for p, v, se, s in zip(self.params, self.values, self.standard_errors, self.start)}


def calibrate(targets: Sequence[Target], names: Sequence[str], *, options: BatchOptions = BatchOptions(),
              max_evaluations: int = 60) -> CalibrationResult:
    """Least-squares fit of the parameters ``names`` to the targets."""
    if not targets:
        raise InvalidParameterError("targets", "none", "at least one target")
    if not (isinstance(max_evaluations, int) and max_evaluations >= 1):
        raise InvalidParameterError("--max-evaluations", max_evaluations, "an integer >= 1")
    params = fit_parameters(names, targets)
    cal = Calibration(list(targets), params, options)
    start = np.array([_start_value(p, targets) for p in params])
    lower = np.array([p.spec.bounds[0] for p in params])
    upper = np.array([p.spec.bounds[1] for p in params])
    x0 = np.clip(start, lower, upper)
    start_model = cal.model(x0[None, :])[0]
    failed = np.flatnonzero(~np.isfinite(start_model))
    if failed.size:
        raise TMPJumpError(f"the model cannot be evaluated at the starting values for {failed.size} of "
                           f"{start_model.size} data (first: datum {failed[0] + 1}, a design fails); change the "
                           "design or the parameters to fit")
    data, scale = cal.data()
    cal.failed_residual = max(FAILED_RESIDUAL, 1e3 * float(np.max(np.abs((start_model - data) / scale))))
    result = least_squares(cal.residuals, x0, jac=cal.jacobian, bounds=(lower, upper), method="trf",
                           x_scale=np.maximum(np.abs(x0), 1e-3), max_nfev=max_evaluations)
    J = cal.jacobian(result.x)
    m, n = cal.data_count, len(params)
    dof = m - n
    r = result.fun
    s2 = 1.0 if cal.weighted else (float(r @ r) / dof if dof > 0 else math.nan)
    cov = np.linalg.pinv(J.T @ J)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None) * s2)
    model = cal.model(result.x[None, :])[0]
    data, _ = cal.data()
    return CalibrationResult(params, start, result.x, se, r, model, data, float(result.cost), dof, cal.weighted,
                             cal.evaluations, str(result.message), list(targets))


def reproduce_tables(result: CalibrationResult, options: BatchOptions = BatchOptions()) -> list[dict[str, Any]]:
    """Both prototypes with the fitted values, against both rows (analytical, experimental) of the table.

    When the fit was to the paper's prototypes, their own fitted values are used; after a fit to
    a CSV only the fitted *shared* model options are applied to the prototypes (a CSV design's
    creases and eta are not theirs). Each row's ``applied`` lists the fitted values applied to
    the prototype (empty: the row is the uncalibrated prototype).
    """
    fitted_on = {t.label: t for t in result.targets if isinstance(t, JumpTarget)}
    on_prototypes = set(fitted_on) <= set(JUMP_ANALYTICAL) and bool(fitted_on) and len(fitted_on) == len(result.targets)
    use = [(p, v) for p, v in zip(result.params, result.values) if on_prototypes or p.spec.shared]
    jumpers: list[Jumper | None] = []
    notes: list[str] = []
    for label, measured in JUMP_ANALYTICAL.items():
        base = fitted_on[label] if on_prototypes and label in fitted_on else \
            JumpTarget(label, preset_jumper(label), measured.airtime, measured.clearance)
        try:
            jumpers.append(_applied_jumper([p for p, _ in use], [v for _, v in use], base))
            notes.append("")
        except InvalidParameterError as exc:
            jumpers.append(None)
            notes.append(str(exc))
    ok = [j for j in jumpers if j is not None]
    ev = evaluate(ok, options, linear=False, serial=True) if ok else None
    rows, k = [], 0
    for label, j, note in zip(JUMP_ANALYTICAL, jumpers, notes):
        airtime = clearance = math.nan
        if j is not None and ev is not None:
            airtime, clearance = float(ev.tmp.airtime[k]), float(ev.tmp.clearance[k])
            note = note or ev.tmp.error[k]
            k += 1
        a, e = JUMP_ANALYTICAL[label], JUMP_EXPERIMENTAL[label]
        rows.append({"prototype": label, "applied": [p.name for p, _ in use], "airtime_s": airtime,
                     "clearance_m": clearance,
                     "analytical": {"airtime_s": a.airtime, "clearance_m": a.clearance,
                                    "airtime_rel": airtime / a.airtime - 1, "clearance_rel": clearance / a.clearance - 1},
                     "experimental": {"airtime_s": e.airtime, "clearance_m": e.clearance,
                                      "airtime_sd_s": e.airtime_sd, "clearance_sd_m": e.clearance_sd,
                                      "airtime_z": (airtime - e.airtime) / e.airtime_sd,
                                      "clearance_z": (clearance - e.clearance) / e.clearance_sd},
                     "note": note or None})
    return rows
