"""The paper's appendix search for a close-to-linear TMP (Appendix 2, Table 4), with scipy.optimize.

Problem, as the appendix states it:

* stiff PALEO creases on the main folds (kM_hat = 0.0946 N/rad), soft ones on the sub-folds
  (kS_hat = 0.0186 N/rad);
* design variables alpha, c, d, l, m inside the parametric study's bounds (30-70 deg, 20-40 mm),
  N inside 6-10;
* the final force F_TMP(u_max = 110 mm) constrained to the nonlinear prototype's;
* objective e = sum |F_TMP(u_i) - F_ideal(u_i)| over about 2000 points u_i of [0, u_max], with
  F_ideal the straight line from the origin to (u_max, F_target);
* Powell and Nelder-Mead (the "Simplex" of the appendix's modeFRONTIER).

Choices the appendix leaves open, made here (and printed with every result):

* **N** is an integer: it is held fixed (default 8, the appendix's result) or enumerated, one
  continuous search per value, the best kept.
* **The force constraint** is met exactly by *scaling* (default): F is affine in the main-fold
  length L = c + l + m (the main-fold term is proportional to kM0 = kM_hat L, the sub-fold term
  does not depend on L), so for each candidate the common factor on c, l, m that gives
  F(u_max) = F_target is solved in closed form from :func:`tmpjump.model.bellow_force.force_parts`. A scaled
  length outside the bounds makes the candidate infeasible (a penalty proportional to the
  violation). With ``constraint="penalty"`` the lengths are free and
  ``n_points * |F(u_max) - F_target|`` is added to e instead.
* **c, l and m are not identifiable separately**: F depends on them only through L, so any
  split with the same sum has the same error (why the appendix's two optima differ in c, l, m but
  not in error). The optimiser's split is reported as found.
* Both optimisers start from the centre of the bounds (the parametric base design) and work on
  variables scaled to [0, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy.optimize import minimize

from tmpjump.model.design import TMPDesign
from tmpjump.errors import InvalidParameterError, OutOfRangeError, TMPJumpError
from tmpjump.model.bellow_force import force, force_parts, nonlinearity_ratio
from tmpjump.paper.published import LINEAR_TMP_OPTIMA, PARAMETRIC_RANGES, RELEASE_COMPRESSION_M, LinearTMPOptimum
from tmpjump.model.presets import preset_design
from tmpjump.paper.readings import Reading

STIFF_CREASE = 0.0946
"""Stiff PALEO crease, N/rad per unit length (Table of the appendix)."""
SOFT_CREASE = 0.0186
"""Soft PALEO crease, N/rad per unit length."""

VARIABLES: tuple[str, ...] = ("alpha_deg", "c_mm", "d_mm", "l_mm", "m_mm")
"""The continuous design variables, user units, in this order."""

METHODS: tuple[str, ...] = ("Powell", "Nelder-Mead")
CONSTRAINTS: tuple[str, ...] = ("scale", "penalty")
INFEASIBLE = 1e6
"""Objective of a design outside the model's range (N), plus a distance that points back in."""


@dataclass(frozen=True)
class LinearTarget:
    """The ideal line: F_ideal(u) = F_target u / u_max, sampled at ``points`` compressions of [0, u_max]."""

    u_max: float
    F_target: float
    points: int = 2000

    @property
    def u(self) -> np.ndarray:
        return np.linspace(0.0, self.u_max, self.points)

    @property
    def F_ideal(self) -> np.ndarray:
        return self.F_target * self.u / self.u_max


def nonlinear_target(reading: Reading, *, u_max: float = RELEASE_COMPRESSION_M, points: int = 2000) -> LinearTarget:
    """The target of the appendix: the nonlinear prototype's force at u_max, under a reading."""
    if not (isinstance(points, int) and points >= 2):
        raise InvalidParameterError("points", points, "an integer >= 2")
    design = preset_design("nonlinear").replace(**reading.overrides)
    return LinearTarget(u_max, float(force(design, u_max)), points)


@dataclass(frozen=True)
class Problem:
    """One search: the target, N, the crease stiffnesses, the reading, the bounds and the constraint rule."""

    target: LinearTarget
    N: int
    reading: Reading
    kM_hat: float = STIFF_CREASE
    kS_hat: float = SOFT_CREASE
    constraint: str = "scale"
    bounds: dict[str, tuple[float, float]] = field(default_factory=lambda: {
        v: PARAMETRIC_RANGES[v] for v in VARIABLES})

    def __post_init__(self) -> None:
        if self.constraint not in CONSTRAINTS:
            raise InvalidParameterError("constraint", self.constraint, "one of " + ", ".join(CONSTRAINTS))

    def design(self, values: dict[str, float]) -> TMPDesign:
        """The design of variable values (user units), with the reading's model options."""
        return TMPDesign.from_user_units(N=self.N, kM_hat=self.kM_hat, kS_hat=self.kS_hat, alpha_deg=values["alpha_deg"],
                                         c_mm=values["c_mm"], d_mm=values["d_mm"], l_mm=values["l_mm"],
                                         m_mm=values["m_mm"]).replace(**self.reading.overrides)

    def unscale(self, z: np.ndarray) -> dict[str, float]:
        return {v: lo + float(zi) * (hi - lo) for v, zi, (lo, hi) in zip(VARIABLES, z, self.bounds.values())}

    def error(self, design: TMPDesign) -> float:
        """e = sum |F_TMP - F_ideal| at the target's points, N."""
        return float(np.sum(np.abs(force(design, self.target.u) - self.target.F_ideal)))

    def constrained(self, values: dict[str, float]) -> tuple[dict[str, float], float]:
        """Values with c, l, m scaled onto F(u_max) = F_target, and the bound violation (mm), for 'scale'."""
        design = self.design(values)
        main, sub = (float(x) for x in force_parts(design, self.target.u_max))
        if main <= 0.0:
            return values, math.inf
        factor = (self.target.F_target - sub) / main  # F is affine in L = c + l + m
        if factor <= 0.0:
            return values, math.inf
        out = dict(values)
        violation = 0.0
        for v in ("c_mm", "l_mm", "m_mm"):
            out[v] = values[v] * factor
            lo, hi = self.bounds[v]
            violation += max(0.0, lo - out[v]) + max(0.0, out[v] - hi)
        return out, violation

    def objective(self, z: np.ndarray) -> float:
        """The search's objective of scaled variables z (N)."""
        z = np.clip(np.asarray(z, dtype=float), 0.0, 1.0)
        values = self.unscale(z)
        violation = 0.0
        if self.constraint == "scale":
            values, violation = self.constrained(values)
            if not math.isfinite(violation):
                return INFEASIBLE
        try:
            design = self.design(values)
            e = self.error(design)
        except (OutOfRangeError, InvalidParameterError):
            # u_max beyond the fold range (N d sin theta_M0 <= u_max): push towards longer bellows
            return INFEASIBLE + 1e3 * float(np.sum(1.0 - z))
        if self.constraint == "scale":
            return e + self.target.points * violation
        return e + self.target.points * abs(float(force(design, self.target.u_max)) - self.target.F_target)


@dataclass(frozen=True)
class LinearOptimum:
    """A search result: the design (user units), its error and final force, and how it was found."""

    method: str
    N: int
    alpha_deg: float
    c_mm: float
    d_mm: float
    l_mm: float
    m_mm: float
    error_N: float
    F_u_max_N: float
    F_target_N: float
    R_n: float
    evaluations: int
    constraint: str
    feasible: bool

    @property
    def values(self) -> dict[str, float]:
        return {v: getattr(self, v) for v in VARIABLES}

    def as_dict(self) -> dict:
        """JSON form with the design in MODEL.md names, SI."""
        from tmpjump.units import DEG, MM

        return {"method": self.method, "constraint": self.constraint, "feasible": self.feasible,
                "design": {"N": self.N, "alpha": self.alpha_deg * DEG, "c": self.c_mm * MM, "d": self.d_mm * MM,
                           "l": self.l_mm * MM, "m": self.m_mm * MM},
                "error_N": self.error_N, "F_u_max_N": self.F_u_max_N, "F_target_N": self.F_target_N,
                "R_n": self.R_n, "evaluations": self.evaluations}


def evaluate_design(problem: Problem, values: dict[str, float], method: str, evaluations: int = 0) -> LinearOptimum:
    """Error, final force and R_n of a design (user units) in a problem (for ours and the paper's rows)."""
    design = problem.design(values)
    F_end = float(force(design, problem.target.u_max))
    ok = all(problem.bounds[v][0] - 1e-9 <= values[v] <= problem.bounds[v][1] + 1e-9 for v in VARIABLES)
    return LinearOptimum(method, problem.N, values["alpha_deg"], values["c_mm"], values["d_mm"], values["l_mm"],
                         values["m_mm"], problem.error(design), F_end,
                         problem.target.F_target, float(nonlinearity_ratio(design, problem.target.u_max)), evaluations,
                         problem.constraint, ok and math.isclose(F_end, problem.target.F_target, rel_tol=1e-6))


def search(problem: Problem, method: str, *, max_evaluations: int = 4000) -> LinearOptimum:
    """Minimise the appendix objective with one scipy.optimize method from the centre of the bounds."""
    if method not in METHODS:
        raise InvalidParameterError("method", method, "one of " + ", ".join(METHODS))
    if not (isinstance(max_evaluations, int) and max_evaluations >= 1):
        raise InvalidParameterError("max_evaluations", max_evaluations, "an integer >= 1")
    z0 = np.full(len(VARIABLES), 0.5)
    options = {"maxfev": max_evaluations, "xtol": 1e-6, "ftol": 1e-10} if method == "Powell" else \
        {"maxfev": max_evaluations, "xatol": 1e-6, "fatol": 1e-8, "adaptive": True}
    result = minimize(problem.objective, z0, method=method, bounds=[(0.0, 1.0)] * len(VARIABLES),
                      options=options)
    values = problem.unscale(np.clip(result.x, 0.0, 1.0))
    if problem.constraint == "scale":
        values, _ = problem.constrained(values)
    try:
        return evaluate_design(problem, values, method, int(result.nfev))
    except (OutOfRangeError, InvalidParameterError) as exc:
        raise TMPJumpError(f"{method} found no design inside the model's range for N = {problem.N}: {exc}") from exc


def paper_rows(problem: Problem) -> list[tuple[LinearTMPOptimum, LinearOptimum | None, str]]:
    """The appendix's rows, and each printed design evaluated in this model (None where out of range)."""
    out: list[tuple[LinearTMPOptimum, LinearOptimum | None, str]] = []
    for row in LINEAR_TMP_OPTIMA:
        values = {v: getattr(row, v) for v in VARIABLES}
        try:
            ours = evaluate_design(Problem(problem.target, row.N, problem.reading, problem.kM_hat, problem.kS_hat,
                                           problem.constraint, problem.bounds), values, f"paper {row.method}")
            out.append((row, ours, ""))
        except (OutOfRangeError, InvalidParameterError) as exc:
            out.append((row, None, str(exc)))
    return out


@dataclass
class ReadingResult:
    """All searches of one reading: the target, the best per method (over N), every run."""

    reading: Reading
    target: LinearTarget
    best: dict[str, LinearOptimum]
    runs: list[LinearOptimum]
    paper: list[tuple[LinearTMPOptimum, LinearOptimum | None, str]]


def optimise_reading(reading: Reading, *, N_values: Sequence[int] = (8,), methods: Sequence[str] = METHODS,
                     constraint: str = "scale", points: int = 2000, u_max: float = RELEASE_COMPRESSION_M,
                     max_evaluations: int = 4000) -> ReadingResult:
    """The appendix search under one reading, for each N and each method."""
    if not N_values:
        raise InvalidParameterError("N", "none", "at least one N")
    target = nonlinear_target(reading, u_max=u_max, points=points)
    runs: list[LinearOptimum] = []
    best: dict[str, LinearOptimum] = {}
    for N in N_values:
        problem = Problem(target, int(N), reading, constraint=constraint)
        for method in methods:
            try:
                r = search(problem, method, max_evaluations=max_evaluations)
            except TMPJumpError:
                continue
            runs.append(r)
            key = (not r.feasible, r.error_N)
            if method not in best or key < (not best[method].feasible, best[method].error_N):
                best[method] = r
    if not best:
        raise TMPJumpError(f"no N of {list(N_values)} admits u_max = {u_max * 1e3:g} mm inside the bounds")
    problem = Problem(target, int(N_values[0]), reading, constraint=constraint)
    return ReadingResult(reading, target, best, runs, paper_rows(problem))
