"""The numbers the README shows, against the independent oracle (tests/oracle_model.py).

tests/test_readme.py runs every README example and compares its output with the README to every
digit: that holds the README to what the package prints (regression). Here each number the README
shows for the paper's prototype is held to the oracle instead: the printed digits must be the
oracle's value rounded, within half a unit of the last printed digit plus the integrators' shared
tolerance (1e-8 relative: the package's and the oracle's event-located jumps agree to about 1e-9).
"""

from __future__ import annotations

import math
import re

import pytest

import oracle_model as oracle
from helpers import oracle_params
from test_readme import ROOT, shell_examples

NUMBER = re.compile(r"(?<![\w.])[-+]?\d+\.?\d*(?:[eE][-+]?\d+)?")
"""A number in running text (not the digit of a name such as H0)."""
RELATIVE = 1e-8


def _close(shown: str, value: float) -> bool:
    places = len(shown.split(".")[1]) if "." in shown else 0
    return abs(float(shown) - value) <= 0.5 * 10.0 ** -places + RELATIVE * abs(value)


def _output(command: str) -> list[str]:
    found = [out for c, out in shell_examples() if c == command]
    assert found and found[0], f"the README no longer shows the output of {command!r}"
    return found[0]


@pytest.fixture(scope="module")
def prototype() -> tuple[dict, dict, dict]:
    p = oracle_params("nonlinear")
    return p, oracle.jump(p), oracle.jump(p, linear=True)


def test_the_jump_example_shows_the_oracles_jump(prototype) -> None:
    _, tmp, lin = prototype
    lines = _output("tmpjump jump")
    expected = [
        [tmp["airtime"], lin["airtime"], tmp["airtime"] / lin["airtime"]],
        [tmp["clearance"] * 1e3, lin["clearance"] * 1e3, tmp["clearance"] / lin["clearance"]],
        [tmp["t_liftoff"], tmp["t_landing"]],
        [tmp["F_max"], tmp["stored_energy"], tmp["R_n"], tmp["k_eq"], tmp["C"], tmp["H0"] * 1e3],
    ]
    assert len(lines) == len(expected)
    for line, values in zip(lines, expected):
        shown = NUMBER.findall(line)
        assert len(shown) == len(values), (line, shown)
        for s, v in zip(shown, values):
            assert _close(s, v), (line, s, v)


def test_the_curve_example_shows_the_oracles_force_and_energy(prototype) -> None:
    p, tmp, _ = prototype
    lines = _output("tmpjump curve --points 3")
    rows = [line for line in lines if re.match(r"\| \d", line)]
    assert len(rows) == 3
    for row in rows:
        u_mm, F, U = NUMBER.findall(row)
        u = float(u_mm) * 1e-3
        assert _close(F, oracle.force(p, u)) and _close(U, oracle.energy(p, u)), row
    summary = next(line for line in lines if line.startswith("F_max"))
    F_max, u_max, R_n = NUMBER.findall(summary)
    assert _close(F_max, tmp["F_max"]) and _close(u_max, p["u_max"] * 1e3) and _close(R_n, tmp["R_n"]), summary


def test_the_fmu_example_comment_is_the_oracles_jump() -> None:
    """The README's fmpy example (tangent crease law, theta_M0 = 52 deg) prints what the oracle gives."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## The FMUs\n", 1)[1].split("\n## ", 1)[0]
    comment = re.search(r'"theta_M0": \(52, "deg"\).*?print\(.*?\)\s+# ([^\n]*)$', section, flags=re.S | re.M)
    assert comment, "the FMU example changed: update this test"
    airtime, clearance = NUMBER.findall(comment.group(1))
    r = oracle.jump(oracle_params("nonlinear", crease_law="tangent", theta_M0_deg=52.0))
    assert _close(airtime, r["airtime"]) and _close(clearance, r["clearance"]), (comment.group(1), r)
    assert not math.isclose(float(airtime), oracle.jump(oracle_params("nonlinear"))["airtime"], rel_tol=1e-3)
