"""The numbers the package's docstring examples print, against the independent oracle.

The doctests (run by the suite's doctest modules) only compare the package with numbers it once
printed itself: regression, not reference. Here every numeric example of the package has an
independent value (tests/oracle_model.py, or the closed form written here), and the printed digits
must be the reference rounded the same way: within half a unit of the last printed digit (plus
1e-9 for the integrators' tolerance at a rounding boundary). A new numeric example without a
reference here fails the completeness test.
"""

from __future__ import annotations

import ast
import doctest
import importlib
import math
import pkgutil
import re
from typing import Any, Callable

import pytest

import oracle_model as oracle
import tmpjump

NONLINEAR = oracle.PRESETS["nonlinear"]
LINEAR = oracle.PRESETS["linear"]
DEG = math.pi / 180.0


def _folding_ratio(p: dict) -> float:
    """R_F = (90 deg - theta_Mf) / 90 deg with sin theta_Mf = sin theta_M0 - u_max / (N d) (eq. 7, eq. 2)."""
    theta_f = math.asin(math.sin(p["theta_M0"]) - p["u_max"] / (p["N"] * p["d"]))
    return (0.5 * math.pi - theta_f) / (0.5 * math.pi)


def _flights(p: dict, t_end: float) -> list[tuple[float, float]]:
    run = oracle.free_run(p, t_end=t_end)
    return [(f["t_liftoff"], f["t_landing"]) for f in run["flights"] if f["t_landing"] is not None]


# (docstring, the example's source up to a comment) -> the printed structure, from the oracle
REFERENCES: dict[tuple[str, str], Callable[[], Any]] = {
    ("tmpjump.model.bellow_force.force",
     '[round(float(f), 3) for f in force(preset_design("nonlinear"), [0.0, 0.055, 0.11])]'):
        lambda: [oracle.force(NONLINEAR, u) for u in (0.0, 0.055, 0.11)],
    ("tmpjump.model.bellow_force.nonlinearity_ratio",
     'round(float(nonlinearity_ratio(preset_design("nonlinear"), 0.11)), 3)'):
        lambda: oracle.nonlinearity_ratio({**NONLINEAR, "u_max": 0.11}),
    ("tmpjump.model.bellow_force.stored_energy",
     'round(float(stored_energy(preset_design("nonlinear"), 0.11)), 4)'):
        lambda: oracle.energy(NONLINEAR, 0.11),
    # N = 8, d = 30 mm, theta_M0 = 60 deg: H0 = N d sin(theta_M0), in mm
    ("tmpjump.model.design.TMPDesign.from_user_units", "round(design.resting_height * 1e3, 2)"):
        lambda: 8 * 30.0 * math.sin(60.0 * DEG),
    ("tmpjump.model.jumper.Jumper.from_user_units", "round(jumper.u_max, 3), round(jumper.folding_ratio, 3)"):
        lambda: (0.110, _folding_ratio({**NONLINEAR, "u_max": 0.110})),
    ("tmpjump.model.presets.preset_jumper", "round(jumper.F_max, 3), round(jumper.k_eq, 3), round(jumper.C, 5)"):
        lambda: (lambda r: (r["F_max"], r["k_eq"], r["C"]))(oracle.jump(NONLINEAR)),
    ("tmpjump.simulation.batch.evaluate_jumpers",
     "[round(float(a), 4) for a in ev.tmp.airtime], [round(float(a), 4) for a in ev.linear.airtime]"):
        lambda: ([oracle.jump(NONLINEAR)["airtime"], oracle.jump(LINEAR)["airtime"]],
                 [oracle.jump(NONLINEAR, linear=True)["airtime"], oracle.jump(LINEAR, linear=True)["airtime"]]),
    ("tmpjump.simulation.solver.release_jump", "round(result.airtime, 4), round(result.clearance * 1e3, 1)"):
        lambda: (lambda r: (r["airtime"], r["clearance"] * 1e3))(oracle.jump(NONLINEAR)),
    ("tmpjump.simulation.solver.release_jump",
     'round(release_jump(preset_jumper("nonlinear"), linear=True).airtime, 4)'):
        lambda: oracle.jump(NONLINEAR, linear=True)["airtime"],
    ("tmpjump.simulation.solver.simulate",
     "[(round(f.t_liftoff, 4), round(f.t_landing, 4)) for f in run.flights if f.t_landing is not None]"):
        lambda: _flights(NONLINEAR, 1.0),
}


def numeric_examples() -> dict[tuple[str, str], str]:
    """Every docstring example of the package that prints numbers: (docstring, source) -> output."""
    finder = doctest.DocTestFinder()
    out: dict[tuple[str, str], str] = {}
    for info in pkgutil.walk_packages(tmpjump.__path__, "tmpjump."):
        module = importlib.import_module(info.name)
        for test in finder.find(module):
            for example in test.examples:
                want = example.want.strip()
                if want and not want.startswith("Traceback") and re.search(r"\d", want):
                    source = example.source.split("#")[0].strip()
                    out[(test.name, source)] = want
    return out


def _flatten(x: Any) -> list[float]:
    if isinstance(x, (list, tuple)):
        return [v for item in x for v in _flatten(item)]
    return [float(x)]


def _decimals(text: str) -> list[int]:
    """The printed decimals of each number of an output, in order."""
    return [len(m.group(1) or "") for m in re.finditer(r"-?\d+(?:\.(\d+))?(?:e-?\d+)?", text)]


@pytest.fixture(scope="module")
def examples() -> dict[tuple[str, str], str]:
    return numeric_examples()


def test_every_numeric_example_has_an_independent_reference(examples) -> None:
    assert len(examples) >= 10
    missing = sorted(set(examples) - set(REFERENCES))
    assert not missing, f"examples without a reference here: {missing}"
    stale = sorted(set(REFERENCES) - set(examples))
    assert not stale, f"references of examples that no longer exist: {stale}"


@pytest.mark.parametrize("key", list(REFERENCES), ids=lambda k: k[0].rsplit(".", 1)[-1] + ":" + k[1][:30])
def test_the_printed_digits_are_the_reference_rounded(examples, key) -> None:
    want = examples[key]
    printed = _flatten(ast.literal_eval(want))
    expected = _flatten(REFERENCES[key]())
    decimals = _decimals(want)
    assert len(printed) == len(expected) == len(decimals), (want, expected)
    for shown, value, places in zip(printed, expected, decimals):
        assert abs(shown - value) <= 0.5 * 10.0 ** -places + 1e-9, (key, want, expected)
