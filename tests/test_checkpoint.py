"""Checkpoint records: a resumed run equals a fresh one bit for bit, or computes again the chunks whose
records do not prove they belong to it (and says so); resuming from any set of finished chunks, gaps included.

The expected results are a fresh, uncheckpointed run of the same designs (a chunk is a pure function of
its designs). Tampered records are written by this file's own code: a payload moved to another chunk, a
value edited, and, for the shape checks, records re-signed with the digest rule stated in
:mod:`tmpjump.studies.checkpoint` (a record a buggy writer could have produced).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

import tmpjump.studies.distributed as dist
from tmpjump.cli import main
from tmpjump.model.jumper import Jumper
from tmpjump.model.presets import preset_jumper
from tmpjump.simulation.batch_options import BatchOptions
from tmpjump.studies.checkpoint import Checkpoint, CheckpointError
from tmpjump.studies.distributed import RunReport, evaluate

from helpers import random_designs

CHUNK = 3
OPTIONS = BatchOptions(engine="c")


@pytest.fixture(scope="module")
def jumpers() -> list[Jumper]:
    # random designs over the study's range: some lanes end early (fold limit, no lift-off), so
    # records hold NaN with a reason as well as finite values
    return [preset_jumper("nonlinear", design=d) for d in random_designs(12, seed=3)]


@pytest.fixture(scope="module")
def fresh(jumpers):
    return evaluate(jumpers, OPTIONS, chunk_size=CHUNK, serial=True)


@pytest.fixture(scope="module")
def full_checkpoint(jumpers, tmp_path_factory) -> list[str]:
    path = tmp_path_factory.mktemp("ckpt") / "run.ckpt"
    evaluate(jumpers, OPTIONS, chunk_size=CHUNK, serial=True, checkpoint=Checkpoint(path))
    lines = path.read_text().splitlines()
    assert len(lines) == 1 + len(jumpers) // CHUNK
    return lines


def _same(a, b) -> None:
    """Bit for bit: every array (NaN where NaN) and every reason."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), f.name
            assert np.array_equal(np.signbit(x), np.signbit(y)), f.name
        elif dataclasses.is_dataclass(x):
            _same(x, y)
        else:
            assert x == y, f.name


def _resume(jumpers, path: Path, lines: list[str], monkeypatch) -> tuple[object, RunReport, list[int]]:
    path.write_text("\n".join(lines) + "\n")
    computed: list[int] = []
    real = dist.evaluate_chunk
    chunks = dist.chunked(jumpers, CHUNK)

    def counting(chunk, *a, **k):
        computed.append(chunks.index(chunk))
        return real(chunk, *a, **k)

    monkeypatch.setattr(dist, "evaluate_chunk", counting)
    report = RunReport()
    notes: list[str] = []
    ev = evaluate(jumpers, OPTIONS, chunk_size=CHUNK, serial=True, checkpoint=Checkpoint(path, resume=True),
                  report=report, notice=notes.append)
    assert len(notes) == len(report.checkpoint_rejected)
    return ev, report, sorted(computed)


def _sign(record: dict) -> str:
    """A record re-signed by the rule the module states: SHA-256 of inputs, a newline, the result's JSON."""
    text = json.dumps(record["result"], separators=(",", ":"))
    record["digest"] = hashlib.sha256(f"{record['inputs']}\n{text}".encode()).hexdigest()
    return json.dumps(record)


def test_the_fresh_run_has_failed_and_finished_lanes(fresh):
    assert any(fresh.error) and not all(fresh.error)


def test_an_intact_checkpoint_is_taken_whole(jumpers, fresh, full_checkpoint, tmp_path, monkeypatch):
    ev, report, computed = _resume(jumpers, tmp_path / "c", full_checkpoint, monkeypatch)
    assert computed == [] and report.from_checkpoint == 4 and report.checkpoint_rejected == {}
    _same(ev, fresh)


@pytest.mark.parametrize("kept", [(0, 2), (1, 3), (3,), (0,), (2, 0)])
def test_resume_from_any_set_of_chunks_with_gaps(jumpers, fresh, full_checkpoint, tmp_path, monkeypatch, kept):
    lines = [full_checkpoint[0]] + [full_checkpoint[1 + i] for i in kept]
    ev, report, computed = _resume(jumpers, tmp_path / "c", lines, monkeypatch)
    assert computed == sorted(set(range(4)) - set(kept))
    assert report.from_checkpoint == len(kept) and report.checkpoint_rejected == {}
    _same(ev, fresh)


def _swap(lines: list[str], keys: tuple[str, ...]) -> list[str]:
    a, b = json.loads(lines[1]), json.loads(lines[2])
    for k in keys:
        a[k], b[k] = b[k], a[k]
    return [lines[0], json.dumps(a), json.dumps(b), *lines[3:]]


@pytest.mark.parametrize("keys", [("result",), ("result", "digest"), ("result", "digest", "inputs")],
                         ids=["payload", "payload+digest", "everything-but-the-index"])
def test_swapped_chunk_payloads_are_computed_again(jumpers, fresh, full_checkpoint, tmp_path, monkeypatch, keys):
    ev, report, computed = _resume(jumpers, tmp_path / "c", _swap(full_checkpoint, keys), monkeypatch)
    assert computed == [0, 1] and sorted(report.checkpoint_rejected) == [0, 1]
    _same(ev, fresh)


def _edit(lines: list[str], chunk: int, change, sign: bool = True) -> list[str]:
    record = json.loads(lines[1 + chunk])
    change(record)
    out = list(lines)
    out[1 + chunk] = _sign(record) if sign else json.dumps(record)
    return out


def _set_first_finished(field: str, value):
    def change(record):
        errors = record["result"]["tmp"]["error"]
        k = errors.index("")
        record["result"]["tmp"][field]["values"][k] = value
    return change


def _set(path: tuple, value):
    def change(record):
        target = record
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
    return change


def _append_value(record):
    record["result"]["F_max"]["values"].append(1.0)


def _drop_value(record):
    record["result"]["tmp"]["airtime"]["values"].pop()


def _nest(record):
    record["result"]["error"] = json.loads("[" * 50 + "]" * 50)


BAD_RECORDS = {
    "nan-where-no-error": (_set_first_finished("airtime", float("nan")), "not finite"),
    "inf-airtime": (_set_first_finished("clearance", float("inf")), "not finite"),
    "float32-dtype": (_set(("result", "F_max", "__array__"), "<f4"), "not an array of float64"),
    "int-for-float": (_set(("result", "R_n", "__array__"), "<i8"), "not an array of float64"),
    "longer-array": (_append_value, "does not hold 3 values"),
    "shorter-array": (_drop_value, "does not hold 3 values"),
    "string-value": (_set_first_finished("t_landing", "0.3"), "not a float64 number"),
    "negative-steps": (_set(("result", "tmp", "steps", "values"), [-1, 5, 5]), "negative"),
    "missing-field": (lambda r: r["result"].pop("H0"), "has the fields"),
    "extra-field": (_set(("result", "extra"), 1), "has the fields"),
    "other-class": (_set(("result", "__class__"), "JumpResult"), "not a BatchEvaluation"),
    "nested-errors": (_nest, "not a list of 3 reasons"),
    "error-list-short": (_set(("result", "error"), ["", ""]), "not a list of 3 reasons"),
}


@pytest.mark.parametrize("name", sorted(BAD_RECORDS))
def test_a_record_of_the_wrong_shape_is_computed_again(jumpers, fresh, full_checkpoint, tmp_path, monkeypatch, name):
    change, reason = BAD_RECORDS[name]
    ev, report, computed = _resume(jumpers, tmp_path / "c", _edit(full_checkpoint, 1, change), monkeypatch)
    assert computed == [1] and list(report.checkpoint_rejected) == [1]
    assert reason in report.checkpoint_rejected[1]
    _same(ev, fresh)


def test_an_edited_value_fails_the_digest(jumpers, fresh, full_checkpoint, tmp_path, monkeypatch):
    lines = _edit(full_checkpoint, 2, _set(("result", "F_max", "values", 0), 4.0), sign=False)
    ev, report, computed = _resume(jumpers, tmp_path / "c", lines, monkeypatch)
    assert computed == [2] and "digest" in report.checkpoint_rejected[2]
    _same(ev, fresh)


@pytest.mark.parametrize("index", [4, -1, 1.0, True, "1", None, 10 ** 30])
def test_a_record_naming_no_chunk_of_the_run_is_not_used(jumpers, fresh, full_checkpoint, tmp_path, monkeypatch,
                                                          index):
    lines = _edit(full_checkpoint, 1, _set(("chunk",), index), sign=False)
    ev, report, computed = _resume(jumpers, tmp_path / "c", lines, monkeypatch)
    assert computed == [1] and list(report.checkpoint_rejected) == [None]
    assert "not an integer 0 .. 3" in report.checkpoint_rejected[None]
    _same(ev, fresh)


@pytest.mark.parametrize("line", ["[" * 100_000, '{"chunk": 1', "", "null", '{"chunk": 1, "result": {}}'])
def test_garbage_lines_are_not_used(jumpers, fresh, full_checkpoint, tmp_path, monkeypatch, line):
    lines = list(full_checkpoint)
    lines[2] = line
    ev, report, computed = _resume(jumpers, tmp_path / "c", lines, monkeypatch)
    assert computed == [1]
    _same(ev, fresh)


def test_reordered_and_repeated_records_are_used(jumpers, fresh, full_checkpoint, tmp_path, monkeypatch):
    lines = [full_checkpoint[0], full_checkpoint[4], full_checkpoint[2], full_checkpoint[2], full_checkpoint[1]]
    ev, report, computed = _resume(jumpers, tmp_path / "c", lines, monkeypatch)
    assert computed == [2] and report.checkpoint_rejected == {}
    _same(ev, fresh)


def test_a_record_of_another_run_is_not_used(jumpers, fresh, full_checkpoint, tmp_path, monkeypatch):
    """The header of this run on records of another one (other designs): every record is computed again."""
    other = tmp_path / "other.ckpt"
    shifted = jumpers[1:] + jumpers[:1]
    evaluate(shifted, OPTIONS, chunk_size=CHUNK, serial=True, checkpoint=Checkpoint(other))
    lines = [full_checkpoint[0]] + other.read_text().splitlines()[1:]
    ev, report, computed = _resume(jumpers, tmp_path / "c", lines, monkeypatch)
    assert computed == [0, 1, 2, 3] and all("other inputs" in r for r in report.checkpoint_rejected.values())
    _same(ev, fresh)


def test_a_checkpoint_that_is_no_file_is_refused(jumpers, tmp_path):
    folder = tmp_path / "folder.ckpt"
    folder.mkdir()
    with pytest.raises(CheckpointError):
        evaluate(jumpers, OPTIONS, chunk_size=CHUNK, serial=True, checkpoint=Checkpoint(folder, resume=True))


def test_the_cli_says_which_chunks_it_computed_again(tmp_path, capsys, monkeypatch):
    sweep = ["sweep", "--param", "alpha", "--values", "30,40,50,60", "--chunk-size", "1", "--engine", "c",
             "--serial", "--no-progress"]
    fresh_csv, resumed_csv, ckpt = tmp_path / "fresh.csv", tmp_path / "resumed.csv", tmp_path / "s.ckpt"
    assert main(sweep + ["--csv", str(fresh_csv)]) == 0
    # a complete checkpoint of the same sweep, then chunks 0 and 1 (alpha 30 and 40) with payloads swapped
    with monkeypatch.context() as m:
        m.setattr(Checkpoint, "remove", lambda self: None)  # keep the complete file to tamper with
        assert main(sweep + ["--csv", str(tmp_path / "first.csv"), "--checkpoint", str(ckpt)]) == 0
    capsys.readouterr()
    ckpt.write_text("\n".join(_swap(ckpt.read_text().splitlines(), ("result",))) + "\n")
    assert main(sweep + ["--csv", str(resumed_csv), "--checkpoint", str(ckpt), "--resume", "--json"]) == 0
    out, err = capsys.readouterr()
    assert "checkpoint: chunk 0 is computed again" in err and "checkpoint: chunk 1 is computed again" in err
    execution = json.loads(out)["study"]["execution"]
    assert [r["chunk"] for r in execution["checkpoint_rejected"]] == [0, 1]
    assert execution["from_checkpoint"] == 2
    assert resumed_csv.read_text() == fresh_csv.read_text()
