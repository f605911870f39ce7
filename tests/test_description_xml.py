"""One model-description writer (tmpjump.fmi.description_xml) for the native and the pythonfmu FMUs.

- Numbers: the shortest text that reads back to the same double; NaN and infinities refused.
- The pythonfmu FMU's description (written by the shared writer from pythonfmu's file and the
  table) spells every variable it shares with the native FMI 2 FMU exactly as the native one does,
  apart from the value reference (and the enumerations, which pythonfmu writes as Integers): the
  same ScalarVariable text, so one writer made both.
- fmpy reads the pythonfmu description, and every attribute is the interface table's.
"""

from __future__ import annotations

import re
import zipfile

import pytest

from tmpjump.fmi import description_xml as xml
from tmpjump.fmi import interface, native_codegen


def test_numbers_read_back_exactly() -> None:
    for x in (0.1, 1 / 3, 1e-300, 5e-324, 2.0 ** 60, -0.0, 1e15, 0.0342, 180 / 3.141592653589793):
        assert float(xml.number(x)) == x
    assert xml.number(8.0) == "8" and xml.number(1e-10) == "1e-10"
    for bad in (float("nan"), float("inf"), -float("inf")):
        with pytest.raises(ValueError, match="non-finite"):
            xml.number(bad)
    assert xml.attrs(a=None, b=True, c=0.5, class_="x") == 'b="true" c="0.5" class="x"'
    assert xml.tag("Category", name="n", description=None) == '<Category name="n"/>'


def _blocks(text: str) -> dict[str, str]:
    """name -> the ScalarVariable block without its valueReference and index comment."""
    out = {}
    for match in re.finditer(r"<ScalarVariable (.*?)</ScalarVariable>", text, re.S):
        block = re.sub(r' valueReference="\d+"', "", match.group(0))
        block = re.sub(r'derivative="\d+"', "", block)
        name = re.search(r'name="([^"]+)"', block)
        assert name is not None
        out[name.group(1)] = re.sub(r"\s+", " ", block)
    return out


@pytest.mark.parametrize("model", list(interface.MODELS))
def test_both_fmus_spell_their_shared_variables_alike(python_fmus, model: str) -> None:
    with zipfile.ZipFile(python_fmus[model]) as z:
        python = z.read("modelDescription.xml").decode()
    native = native_codegen.model_description_fmi2(native_codegen.model_table(model))
    py_blocks, native_blocks = _blocks(python), _blocks(native)
    enumerations = {v.name for v in interface.model_variables(model) if v.type == "Enumeration"}
    shared = (set(py_blocks) & set(native_blocks)) - enumerations
    assert len(shared) == len(py_blocks) - len(enumerations) > 10
    for name in sorted(shared):
        assert py_blocks[name] == native_blocks[name], name
    # the same writer made the model structure's lines
    assert "<InitialUnknowns>" in python and 'generationDateAndTime' not in python


@pytest.mark.parametrize("model", list(interface.MODELS))
def test_fmpy_reads_the_table_in_the_pythonfmu_description(python_fmus, model: str) -> None:
    from fmpy import read_model_description

    md = read_model_description(str(python_fmus[model]))
    rows = [v for v in interface.model_variables(model) if not v.me_only]
    assert [v.name for v in md.modelVariables] == [r.name for r in rows]
    for var, row in zip(md.modelVariables, rows):
        assert (var.causality, var.variability, var.description.split(": 0 = ")[0]) == \
            (row.causality, row.variability, row.description), row.name
        assert var.unit == row.unit and var.displayUnit == row.display_unit, row.name
        start = interface.start_value(row)
        if row.causality in ("parameter", "input") and row.type == "Real":
            assert float(var.start) == start, row.name
        if row.type == "Real" and row.min is not None:
            assert float(var.min) == row.min, row.name
