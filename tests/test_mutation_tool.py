"""The mutation tool's list cannot rot: every mutant applies to the current code and changes it.

tools/mutation_test.py finds each mutant's snippet by its tokens (tools/mutation_anchors.py); a
rewrite of the code it anchors on makes it "not applied", and this test fails, so a mutant that
silently stopped applying is noticed at the next run of the suite, not at the next mutation run.
The anchoring itself is tested on small sources: respelt code still takes the mutant, changed
code does not, and the ``within`` scope and the occurrence count are enforced.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import mutation_anchors as anchors  # noqa: E402
import mutation_test as tool  # noqa: E402


@pytest.mark.parametrize("mu", tool.MUTATIONS, ids=lambda mu: mu.name)
def test_every_mutant_applies_and_changes_the_code(mu: tool.Mutation) -> None:
    target, text, mutated = tool.mutant(ROOT, mu)  # NotApplied fails the test with the reason
    language = anchors.language_of(target.name)
    if language == "python":
        assert ast.dump(ast.parse(mutated)) != anchors._tree_dump(text)
    else:
        assert [t.text for t in anchors.tokens_of(mutated, "c")] != [t.text for t in anchors.tokens_of(text, "c")]
    assert tool.test_paths(ROOT, mu.tests), f"{mu.name}: none of {mu.tests} exists under tests/"


def test_mutant_names_are_unique() -> None:
    names = [mu.name for mu in tool.MUTATIONS]
    assert len(names) == len(set(names))


PHYSICS_PARTS = {"C physics", "C dynamics", "C events", "C integrator", "C FMU", "Python physics",
                 "Python dynamics", "Python solver", "Python batch", "Python batch lanes"}


def test_at_least_forty_mutants_outside_the_physics() -> None:
    """The harness, the cross-check kit, the studies, the measurements, the units and the FMI 3 CS flags."""
    outside = [mu for mu in tool.MUTATIONS if mu.module not in PHYSICS_PARTS]
    assert len(outside) >= 40, [mu.name for mu in outside]
    assert {"cross-check kit", "harness", "studies", "measurements", "units", "display units",
            "FMI 3 CS flags"} <= {mu.module for mu in outside}


PY_SOURCE = '''
def force(x, k):
    """Spring force."""
    return -k * (x - 0.5)


class Spring:
    def force(self, x):
        return -self.k * (x - 0.5)
'''

PY_RESPELT = '''
def force(x, k):
    """Spring force."""
    return (-k  # a comment in between
            * (x - .5))


class Spring:
    def force(self, x):
        return -self.k * (x - 5e-1)
'''


@pytest.mark.parametrize("source", [PY_SOURCE, PY_RESPELT], ids=["as written", "respelt"])
def test_a_python_anchor_survives_respelling(source: str) -> None:
    out = anchors.apply_anchor(source, "python", "-k * (x - 0.5)", "-k * (x + 0.5)", within="force")
    namespace: dict = {}
    exec(compile(out, "<mutant>", "exec"), namespace)  # noqa: S102 - our own test source
    assert namespace["force"](1.0, 2.0) == -3.0
    assert namespace["Spring"].force  # the method is left alone: the scope picked the function


def test_a_python_anchor_scoped_to_a_method() -> None:
    out = anchors.apply_anchor(PY_SOURCE, "python", "(x - 0.5)", "(x - 0.25)", within="Spring.force")
    assert "return -k * (x - 0.5)" in out and "(x - 0.25)" in out


def test_a_changed_python_expression_is_not_applied() -> None:
    changed = PY_SOURCE.replace("(x - 0.5)", "(x - 0.6)")
    with pytest.raises(anchors.NotApplied, match="occurs 0 times"):
        anchors.apply_anchor(changed, "python", "-k * (x - 0.5)", "-k * (x + 0.5)", within="force")


def test_the_count_is_enforced() -> None:
    with pytest.raises(anchors.NotApplied, match="occurs 2 times, expected 1"):
        anchors.apply_anchor(PY_SOURCE, "python", "(x - 0.5)", "(x + 0.5)")
    out = anchors.apply_anchor(PY_SOURCE, "python", "(x - 0.5)", "(x + 0.5)", count=2)
    assert out.count("(x + 0.5)") == 2


def test_a_mutant_that_does_not_parse_or_changes_nothing_is_refused() -> None:
    with pytest.raises(anchors.NotApplied, match="does not parse"):
        anchors.apply_anchor(PY_SOURCE, "python", "-k * (x - 0.5)", "-k * (x - ", within="force")
    with pytest.raises(anchors.NotApplied, match="changes nothing"):
        anchors.apply_anchor(PY_SOURCE, "python", "-k * (x - 0.5)", "-k*(x-.5)", within="force")
    with pytest.raises(anchors.NotApplied, match="same syntax tree"):
        anchors.apply_anchor(PY_SOURCE, "python", "(x - 0.5)", "((x - 0.5))", within="force")
    with pytest.raises(anchors.NotApplied, match="0 definitions"):
        anchors.apply_anchor(PY_SOURCE, "python", "x", "y", within="no_such_function")


C_SOURCE = """
double tmp_lever(double d, double c);  /* a prototype: no definition */
static double tmp_lever(double d, double c) {
    return -1.0 / (d * c);
}
double other(double d, double c) { return -1.0 / (d * c); }
"""

C_RESPELT = """
double tmp_lever(double d, double c);
static double tmp_lever(double d,
                        double c)
{
    /* the lever arm */ return -1. / (d*c);
}
double other(double d, double c) { return -1.0/(d * c); }
"""


@pytest.mark.parametrize("source", [C_SOURCE, C_RESPELT], ids=["as written", "respelt"])
def test_a_c_anchor_survives_respelling_and_keeps_to_its_function(source: str) -> None:
    out = anchors.apply_anchor(source, "c", "return -1.0 / (d * c);", "return -1.0 / (d * d);", within="tmp_lever")
    assert "return -1.0 / (d * d);" in out
    other = out[out.index("double other"):]
    assert [t.text for t in anchors.tokens_of(other, "c")] == [t.text for t in anchors.tokens_of(
        "double other(double d, double c) { return -1.0 / (d * c); }", "c")]


def test_c_numbers_are_compared_by_value() -> None:
    toks = [t.text for t in anchors.tokens_of("x = 0x10 + 1e-3 + 0.001f + 10u;", "c")]
    assert toks == ["x", "=", "16", "+", "0.001", "+", "0.001f", "+", "10u", ";"]


def test_the_tools_run_form_uses_the_scratch_copy_first(tmp_path: Path) -> None:
    env = tool.environment(tmp_path, "harness", tmp_path / "fmus")
    assert env["PYTHONPATH"].split(":")[0] == str(tmp_path / "src")
    assert env["TMPJUMP_TEST_FMU_DIR"] == str(tmp_path / "fmus")
    # the FMUs carry the physics, its mutants must build their own
    assert "TMPJUMP_TEST_FMU_DIR" not in tool.environment(tmp_path, "model", tmp_path / "fmus")
