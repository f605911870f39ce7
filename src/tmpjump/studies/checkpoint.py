"""Checkpoints of long runs: finished chunks are kept on disk as they land, a rerun resumes after a crash.

A checkpoint file holds JSON lines: a header naming the run (a fingerprint of the designs, the
batch options, the chunk size), then one record per finished chunk with its
:class:`~tmpjump.simulation.batch.BatchEvaluation`. Each line is written in one ``write``, then
flushed and fsynced, so a crash (even ``kill -9``) leaves every earlier line intact and at worst
a torn last line. Floats are written with ``repr`` and read back bit for bit (NaN as ``NaN``), so
resumed results equal an uninterrupted run exactly.

A record is used only if it proves that it belongs to this run and this chunk: its chunk index is
an integer in range; it names the digest of that chunk's inputs (the run's fingerprint, the index
and the chunk's designs); its own digest over those inputs and its result text matches; and its
result has this chunk's shape: the batch engine's result classes with exactly their fields, one
entry per design, float64 and integer arrays where the engine writes them, every value finite
except the NaN of a failed lane (or of the linear jumps a run without them leaves empty). A
record that fails any of these (two chunks' payloads swapped, a value edited, a line torn by a
crash) is not used: :meth:`Checkpoint.start` reports why, and the run computes that chunk again.
The digests guard against accidents (a torn write, an edited or spliced file), not against
someone who recomputes them on purpose.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from tmpjump.errors import TMPJumpError
from tmpjump.file_io import write_text_atomic
from tmpjump.input_files import InputFileError, read_input_text
from tmpjump.model.jumper import Jumper
from tmpjump.simulation.batch_options import BatchOptions
from tmpjump.simulation.batch_results import DESIGN_ARRAYS, JUMP_ARRAYS, BatchEvaluation, BatchJumps

FORMAT = "tmpjump-checkpoint-2"
MAX_CHECKPOINT_BYTES = 4 * 1024 ** 3
"""The largest checkpoint file read, bytes (a million designs take about 1 GiB)."""
_FLOAT = np.dtype(np.float64)
_STEPS = np.dtype(np.intp)


class CheckpointError(TMPJumpError):
    """A checkpoint file that belongs to another run, or that cannot be used."""


class RecordError(Exception):
    """A chunk record that cannot be used (the message says why); the chunk is computed again."""


def fingerprint(jumpers: Sequence[Jumper], options: BatchOptions, chunk_size: int, linear: bool) -> str:
    """SHA-256 of everything a run's results depend on."""
    text = json.dumps({"designs": [j.to_dict() for j in jumpers], "options": dataclasses.asdict(options),
                       "chunk_size": chunk_size, "linear": linear}, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def chunk_inputs_digest(run_fingerprint: str, index: int, jumpers: Sequence[Jumper]) -> str:
    """SHA-256 of what chunk ``index`` of a run computes: the run, the index and the chunk's designs."""
    text = json.dumps({"run": run_fingerprint, "chunk": index, "designs": [j.to_dict() for j in jumpers]},
                      sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def _record_digest(inputs: str, result_text: str) -> str:
    return hashlib.sha256(f"{inputs}\n{result_text}".encode()).hexdigest()


# -- exact JSON of the batch results ---------------------------------------------------------------------
def _encode(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"__class__": type(value).__name__,
                **{f.name: _encode(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    if isinstance(value, np.ndarray):
        return {"__array__": value.dtype.str, "values": value.tolist()}
    if isinstance(value, (list, tuple)):
        return [_encode(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _result_text(value: Any) -> str:
    """The one spelling of a result's JSON that its digest is computed over."""
    return json.dumps(value, separators=(",", ":"))


def encode_evaluation(ev: BatchEvaluation) -> str:
    """One line of JSON, exact."""
    return _result_text(_encode(ev))


# -- reading a result back, checking its shape on the way -----------------------------------------------
def _fields(value: Any, cls: type, where: str) -> dict[str, Any]:
    names = {f.name for f in dataclasses.fields(cls)}
    if not isinstance(value, dict) or value.get("__class__") != cls.__name__:
        raise RecordError(f"{where} is not a {cls.__name__}")
    if set(value) - {"__class__"} != names:
        raise RecordError(f"{where} has the fields {sorted(set(value) - {'__class__'})}, not {sorted(names)}")
    return value


def _array(value: Any, dtype: np.dtype, n: int, where: str) -> np.ndarray:
    if not isinstance(value, dict) or set(value) != {"__array__", "values"} or value["__array__"] != dtype.str:
        raise RecordError(f"{where} is not an array of {dtype.name}")
    values = value["values"]
    if not isinstance(values, list) or len(values) != n:
        raise RecordError(f"{where} does not hold {n} values (one per design of the chunk)")
    number = (int,) if dtype.kind == "i" else (int, float)
    if not all(isinstance(v, number) and not isinstance(v, bool) for v in values):
        raise RecordError(f"{where} holds a value that is not a {dtype.name} number")
    return np.array(values, dtype=dtype)


def _errors(value: Any, n: int, where: str) -> list[str]:
    if not isinstance(value, list) or len(value) != n or not all(isinstance(e, str) for e in value):
        raise RecordError(f"{where} is not a list of {n} reasons")
    return list(value)


def _check_finite(values: np.ndarray, errors: list[str], where: str, empty_run: bool = False) -> None:
    """Finite where the lane has no error; NaN allowed only where it failed (or was never run)."""
    for k, v in enumerate(values.tolist()):
        if empty_run:
            if not math.isnan(v) or errors[k]:
                raise RecordError(f"{where}[{k}] = {v!r} in a run without linear jumps")
        elif math.isinf(v) or (math.isnan(v) and not errors[k]):
            raise RecordError(f"{where}[{k}] = {v!r} is not finite and the design has no error")


def _jumps(value: Any, n: int, where: str, empty_run: bool) -> BatchJumps:
    raw = _fields(value, BatchJumps, where)
    errors = _errors(raw["error"], n, f"{where}.error")
    arrays = {}
    for name in JUMP_ARRAYS:
        arrays[name] = _array(raw[name], _STEPS if name == "steps" else _FLOAT, n, f"{where}.{name}")
        if name == "steps":
            if np.any(arrays[name] < 0):
                raise RecordError(f"{where}.steps holds a negative step count")
        else:
            _check_finite(arrays[name], errors, f"{where}.{name}", empty_run)
    return BatchJumps(**arrays, error=errors)


def decode_evaluation(value: Any, n: int, linear: bool) -> BatchEvaluation:
    """The evaluation of a chunk of ``n`` designs from its JSON value, or RecordError saying what is wrong.

    Parameters
    ----------
    value : object
        The parsed JSON of :func:`encode_evaluation`.
    n : int
        Designs of the chunk.
    linear : bool
        Whether the run jumps with the equivalent linear springs (else their columns are all NaN).
    """
    raw = _fields(value, BatchEvaluation, "the result")
    errors = _errors(raw["error"], n, "the result's error")
    arrays = {name: _array(raw[name], _FLOAT, n, name) for name in DESIGN_ARRAYS}
    for name, values in arrays.items():
        _check_finite(values, errors, name)
    tmp = _jumps(raw["tmp"], n, "tmp", empty_run=False)
    lin = _jumps(raw["linear"], n, "linear", empty_run=not linear)
    return BatchEvaluation(**arrays, tmp=tmp, linear=lin, error=errors)


@dataclass
class ChunkRecord:
    """What one chunk's record must prove: the expected inputs digest and the chunk's size."""

    inputs: str
    designs: int


def parse_record(line: str, expected: Sequence[ChunkRecord], linear: bool) -> tuple[int, BatchEvaluation]:
    """The chunk index and evaluation of one record line, or RecordError saying why it cannot be used."""
    try:
        record = json.loads(line)
    except (json.JSONDecodeError, RecursionError) as exc:  # a torn line; absurdly nested JSON
        raise RecordError(f"is not a JSON record ({type(exc).__name__})") from None
    if not isinstance(record, dict) or set(record) != {"chunk", "inputs", "digest", "result"}:
        raise RecordError("is not a chunk record")
    index = record["chunk"]
    if type(index) is not int or not 0 <= index < len(expected):
        raise RecordError(f"names chunk {index!r}, not an integer 0 .. {len(expected) - 1}")
    if record["inputs"] != expected[index].inputs:
        raise RecordError(f"of chunk {index} was computed for other inputs than this run's chunk {index}")
    try:
        text = _result_text(record["result"])
    except (ValueError, RecursionError):
        raise RecordError(f"of chunk {index} has a result that cannot be read") from None
    if record["digest"] != _record_digest(record["inputs"], text):
        raise RecordError(f"of chunk {index} does not match its digest (its result was changed or spliced)")
    try:
        return index, decode_evaluation(record["result"], expected[index].designs, linear)
    except RecordError as exc:
        raise RecordError(f"of chunk {index}: {exc}") from None
    except RecursionError:
        raise RecordError(f"of chunk {index} has a result that cannot be read") from None


def _record(index: int, inputs: str, ev: BatchEvaluation) -> str:
    text = encode_evaluation(ev)
    return '{"chunk":%d,"inputs":"%s","digest":"%s","result":%s}' % (index, inputs, _record_digest(inputs, text),
                                                                    text)


# -- the file -------------------------------------------------------------------------------------------
@dataclass
class ResumeReport:
    """What :meth:`Checkpoint.start` took from the file and what it could not use.

    Attributes
    ----------
    taken : list of int
        Chunks whose records passed every check.
    rejected : dict of int or None to str
        Chunks (None: a record naming no valid chunk) computed again, with the reason.
    """

    taken: list[int] = field(default_factory=list)
    rejected: dict[int | None, str] = field(default_factory=dict)

    def notes(self) -> list[str]:
        """One line per record not used, for the user."""
        out = []
        for index, reason in self.rejected.items():
            what = f"chunk {index}" if index is not None else "a record"
            out.append(f"checkpoint: {what} is computed again: {reason}")
        return out


class Checkpoint:
    """The checkpoint of one run.

    Parameters
    ----------
    path : path
        The file.
    resume : bool
        Continue the run recorded in ``path``. Without it an existing file is an error (it would
        be overwritten).
    """

    def __init__(self, path: str | Path, *, resume: bool = False) -> None:
        self.path = Path(path)
        self.resume = resume
        self._inputs: list[str] = []
        self.last_resume = ResumeReport()

    def start(self, run_fingerprint: str, chunks: Sequence[Sequence[Jumper]],
              linear: bool = True) -> dict[int, BatchEvaluation]:
        """Open the checkpoint for a run; the chunks it already holds that prove they belong to it.

        Parameters
        ----------
        run_fingerprint : str
            :func:`fingerprint` of the run.
        chunks : sequence of sequence of Jumper
            The run's chunks, in order.
        linear : bool
            Whether the run jumps with the equivalent linear springs.

        Returns
        -------
        dict of int to BatchEvaluation
            The usable chunks by index; :attr:`last_resume` says which records were not used and why.

        Raises
        ------
        CheckpointError
            If the file exists without ``resume``, belongs to another run, or is not a checkpoint.
        """
        expected = [ChunkRecord(chunk_inputs_digest(run_fingerprint, i, c), len(c)) for i, c in enumerate(chunks)]
        self._inputs = [e.inputs for e in expected]
        self.last_resume = ResumeReport()
        done: dict[int, BatchEvaluation] = {}
        header = {"format": FORMAT, "fingerprint": run_fingerprint, "chunks": len(chunks)}
        if self.path.exists() or self.path.is_symlink():
            if not self.resume:
                raise CheckpointError(f"checkpoint {str(self.path)!r} exists: pass --resume to continue that run, "
                                      "or remove the file")
            done = self._read(header, expected, linear)
        # Rewrite the file with its usable records only, then append to it.
        lines = [json.dumps(header)] + [_record(i, self._inputs[i], ev) for i, ev in sorted(done.items())]
        write_text_atomic(self.path, "\n".join(lines) + "\n")
        return done

    def _read(self, header: dict[str, Any], expected: Sequence[ChunkRecord],
              linear: bool) -> dict[int, BatchEvaluation]:
        try:
            lines = read_input_text(self.path, "checkpoint", max_bytes=MAX_CHECKPOINT_BYTES).splitlines()
        except InputFileError as exc:
            raise CheckpointError(str(exc)) from exc
        try:
            found = json.loads(lines[0]) if lines else {}
        except (json.JSONDecodeError, RecursionError):
            found = {}
        if not isinstance(found, dict) or found.get("format") != FORMAT:
            raise CheckpointError(f"{str(self.path)!r} is not a tmpjump checkpoint (of this version)")
        if found.get("fingerprint") != header["fingerprint"] or found.get("chunks") != header["chunks"]:
            raise CheckpointError(f"checkpoint {str(self.path)!r} belongs to another run (other designs, batch "
                                  "options or chunk size): remove it, or rerun the command that made it")
        done: dict[int, BatchEvaluation] = {}
        report = self.last_resume
        for number, line in enumerate(lines[1:], start=2):
            try:
                index, ev = parse_record(line, expected, linear)
            except RecordError as exc:
                report.rejected.setdefault(_claimed_index(line, len(expected)), f"the record on line {number} {exc}")
                continue
            if index in done:
                continue  # the same chunk recorded twice (both passed the digest): identical
            done[index] = ev
        for claimed in list(report.rejected):
            if claimed in done:
                del report.rejected[claimed]  # a later or earlier record of that chunk was good
        report.taken = sorted(done)
        return done

    def add(self, index: int, ev: BatchEvaluation) -> None:
        """Record a finished chunk durably (one write, flush, fsync)."""
        line = _record(index, self._inputs[index], ev) + "\n"
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())

    def remove(self) -> None:
        """The run is complete and its outputs written: the checkpoint is no longer needed."""
        self.path.unlink(missing_ok=True)


def _claimed_index(line: str, chunks: int) -> int | None:
    """The chunk a rejected record claims to be, where that is a valid index (for the note)."""
    try:
        index = json.loads(line).get("chunk")
    except (json.JSONDecodeError, RecursionError, AttributeError):
        return None
    return index if type(index) is int and 0 <= index < chunks else None
