"""Beyond the paper: the design that jumps highest (or longest) under a user's constraints.

A global search (:func:`scipy.optimize.differential_evolution`, vectorised: one generation is
one batch of the batch engine) over chosen design parameters inside bounds, with the masses,
eta and the crease stiffnesses of a base experiment held fixed.

How far a candidate is compressed before release: as far as the *first* of these limits allows
(the force grows with the compression, so every limit is an upper bound on u):

* the release compression asked for (a fixed compression in mm, or a folding ratio);
* ``max_folding_ratio``: the compression at that folding ratio;
* ``max_force``: the compression at which F(u) reaches that force (solved per design).

A candidate that cannot be built, cannot be compressed, or fails to jump (fold limit, no
lift-off) scores zero, worse than any jump.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from scipy.optimize import brentq, differential_evolution

from tmpjump.simulation.batch import BatchOptions
from tmpjump.model.design import TMPDesign
from tmpjump.model.jumper import Jumper
from tmpjump.studies.distributed import evaluate
from tmpjump.errors import InvalidParameterError, TMPJumpError
from tmpjump.model.bellow_force import force
from tmpjump.model.kinematics import compression_for_folding_ratio
from tmpjump.model.presets import preset_jumper
from tmpjump.studies.sweep import StudyBase, parameter
from tmpjump.units import MM

OBJECTIVES: dict[str, str] = {"airtime": "airtime_s", "clearance": "clearance_m"}


@dataclass(frozen=True)
class ReleaseLimits:
    """The release rule: a requested compression and optional upper limits.

    Parameters
    ----------
    release : (str, float)
        ``("compression", mm)`` or ``("folding_ratio", R_F)``.
    max_force : float, optional
        Largest allowed F(u_max), N.
    max_folding_ratio : float, optional
        Largest allowed folding ratio at release.
    """

    release: tuple[str, float]
    max_force: float | None = None
    max_folding_ratio: float | None = None

    def __post_init__(self) -> None:
        if self.max_force is not None and not (math.isfinite(self.max_force) and self.max_force > 0):
            raise InvalidParameterError("--max-force-N", self.max_force, "a force > 0 N")
        if self.max_folding_ratio is not None and not (0.0 < self.max_folding_ratio < 1.0):
            raise InvalidParameterError("--max-folding-ratio", self.max_folding_ratio, "0 < R_F < 1")

    def compression(self, design: TMPDesign) -> float:
        """The release compression u_max of a design, m (raises InvalidParameterError if there is none)."""
        top = design.full_fold_compression
        kind, value = self.release
        if kind == "folding_ratio":
            u = compression_for_folding_ratio(design, value)
        else:
            u = value * MM
        if self.max_folding_ratio is not None:
            u = min(u, compression_for_folding_ratio(design, self.max_folding_ratio))
        if not 0.0 < u < top:
            raise InvalidParameterError("u_max", f"{u / MM:.6g} mm", f"0 < u_max < {top / MM:.6g} mm "
                                        "(the design's fold range)")
        if self.max_force is not None and float(force(design, u)) > self.max_force:
            # F increases with u: the compression where the force reaches its limit
            u = brentq(lambda x: float(force(design, x)) - self.max_force, 0.0, u, xtol=1e-12, rtol=1e-12)
        return u

    def as_dict(self) -> dict[str, Any]:
        kind, value = self.release
        return {"release": {kind: value}, "max_force_N": self.max_force, "max_folding_ratio": self.max_folding_ratio}


@dataclass(frozen=True)
class JumpProblem:
    """Maximise a jump metric over some parameters (user units, inside bounds) of a base experiment."""

    base: StudyBase
    bounds: dict[str, tuple[float, float]]
    limits: ReleaseLimits
    objective: str = "airtime"
    options: BatchOptions = field(default_factory=BatchOptions)

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise InvalidParameterError("--maximize", self.objective, "one of " + ", ".join(OBJECTIVES))
        if not self.bounds:
            raise InvalidParameterError("bounds", "none", "at least one parameter to optimise")
        for name, (lo, hi) in self.bounds.items():
            p = parameter(name)
            if p.kind != "design":
                raise InvalidParameterError("--param", name, "a design parameter (masses, eta and the release "
                                            "are fixed or limited by their own flags)")
            if not lo < hi:
                raise InvalidParameterError(f"--values for {name}", f"{lo:g}:{hi:g}", "LO < HI")
            self.base.check_values(name, [lo, hi])

    @property
    def names(self) -> list[str]:
        return list(self.bounds)

    def jumper(self, values: Sequence[float] | np.ndarray) -> Jumper:
        """The jumper of parameter values (user units), compressed by the release rule."""
        design = self.base.design_for(dict(zip(self.names, (float(v) for v in values))))
        u_max = self.limits.compression(design)
        return Jumper(design=design, eta=self.base.eta, m1=self.base.m1, m2=self.base.m2, u_max=u_max,
                      g=self.base.g, liftoff=self.base.liftoff)  # type: ignore[arg-type]


@dataclass
class JumpOptimum:
    """The best design found, its jump, and the search's bookkeeping."""

    values: dict[str, float]
    jumper: Jumper
    metrics: dict[str, float]
    evaluations: int
    generations: int
    message: str
    converged: bool = False
    """True if differential evolution stopped because its population settled (relative spread of
    the population's objective values at most ``tol``), False if it ran out of generations."""
    spread: float = math.nan
    """The population's relative spread at the end, std / |mean| of the objective values."""
    tol: float = math.nan
    """The relative spread at which the search counts as converged."""

    def convergence_note(self) -> str:
        """One sentence on whether the optimum can be trusted, and what to change if not."""
        if self.converged:
            return (f"converged: the population settled (relative spread {self.spread:.2g} <= tol {self.tol:g}) "
                    f"after {self.generations} generations")
        return (f"not converged: {self.generations} generations ran out before the population settled "
                f"(relative spread {self.spread:.2g} > tol {self.tol:g}), so a better design may exist; "
                f"rerun with a larger --maxiter (e.g. {2 * max(self.generations, 1)}) or --popsize, or narrower "
                "bounds, and trust the optimum once it stops changing")


def _scores(problem: JumpProblem, X: np.ndarray, run: dict, history: list, counter: list) -> np.ndarray:
    """Minus the objective of each column of X (n_params, S); 0 for a candidate that fails."""
    key = OBJECTIVES[problem.objective]
    jumpers, where = [], []
    counter[0] += X.shape[1]
    for s in range(X.shape[1]):
        try:
            jumpers.append(problem.jumper(X[:, s]))
            where.append(s)
        except (InvalidParameterError, ValueError):
            pass
    out = np.zeros(X.shape[1])
    if jumpers:
        ev = evaluate(jumpers, problem.options, linear=False, **run)
        for k, s in enumerate(where):
            value = ev.metrics(k)[key]
            if math.isfinite(value):
                out[s] = -value
                history.append((value, X[:, s].copy(), jumpers[k], ev.metrics(k)))
    return out


def maximise(problem: JumpProblem, *, popsize: int = 15, maxiter: int = 30, seed: int | None = 0,
             tol: float = 1e-3, progress: Callable[[int], None] | None = None, **run: Any) -> JumpOptimum:
    """Differential evolution on the batch engine (``run``: serial / workers / scheduler / chunk_size)."""
    if not (isinstance(popsize, int) and popsize >= 2):
        raise InvalidParameterError("--popsize", popsize, "an integer >= 2")
    if not (isinstance(maxiter, int) and maxiter >= 1):
        raise InvalidParameterError("--maxiter", maxiter, "an integer >= 1")
    names = problem.names
    integrality = [parameter(n).integer for n in names]
    history: list = []
    generations, candidates = [0], [0]

    def fun(X: np.ndarray) -> np.ndarray:
        return _scores(problem, np.atleast_2d(X), run, history, candidates)

    def callback(*_args: Any, **_kw: Any) -> None:
        generations[0] += 1
        if progress is not None:
            progress(1)

    result = differential_evolution(fun, [problem.bounds[n] for n in names], integrality=integrality,
                                    vectorized=True, updating="deferred", popsize=popsize, maxiter=maxiter,
                                    seed=seed, tol=tol, polish=False, callback=callback)
    if not history:
        raise TMPJumpError("no candidate design jumped: widen the bounds or relax the limits")
    # The best jump evaluated (DE's own best, kept here with its jumper and metrics).
    _, best_x, jumper, _ = max(history, key=lambda h: h[0])
    # The search jumps the candidates without their equivalent linear springs (half the work);
    # the optimum is reported with its linear spring too, so it is jumped once more, in this
    # process (a design's jump does not depend on its batch: the same TMP numbers, bit for bit).
    metrics = evaluate([jumper], problem.options, serial=True).metrics(0)
    x = {n: float(v) for n, v in zip(names, best_x)}
    energies = np.asarray(result.population_energies, dtype=float)
    spread = float(np.std(energies) / abs(np.mean(energies))) if energies.size and np.mean(energies) else math.nan
    return JumpOptimum(x, jumper, metrics, candidates[0], generations[0], str(result.message),
                       converged=bool(result.success), spread=spread, tol=tol)


def prototype_jumps(problem: JumpProblem, **run: Any) -> dict[str, tuple[Jumper | None, dict[str, float], str]]:
    """The paper's nonlinear prototype as built (110 mm) and compressed by the problem's release rule."""
    built = preset_jumper("nonlinear")
    out: dict[str, tuple[Jumper | None, dict[str, float], str]] = {}
    candidates: list[tuple[str, Jumper | None, str]] = [("as built (110 mm)", built, "")]
    try:
        same = Jumper(design=built.design, eta=built.eta, m1=built.m1, m2=built.m2,
                      u_max=problem.limits.compression(built.design), g=built.g, liftoff=built.liftoff)
        candidates.append(("under the same limits", same, ""))
    except InvalidParameterError as exc:
        candidates.append(("under the same limits", None, str(exc)))
    ok = [j for _, j, _ in candidates if j is not None]
    ev = evaluate(ok, problem.options, **run)
    k = 0
    for label, j, why in candidates:
        if j is None:
            out[label] = (None, {}, why)
        else:
            out[label] = (j, ev.metrics(k), ev.error[k])
            k += 1
    return out
