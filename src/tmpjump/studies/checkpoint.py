"""Checkpoints of long runs: finished chunks are kept on disk as they land, a rerun resumes after a crash.

A checkpoint file holds JSON lines: a header naming the run (a fingerprint of the designs, the
batch options, the chunk size), then one line per finished chunk with its
:class:`~tmpjump.simulation.batch.BatchEvaluation`. Each line is written in one ``write``, then
flushed and fsynced, so a crash (even ``kill -9``) leaves every earlier line intact and at worst
a torn last line, which :meth:`Checkpoint.load` drops. Floats are written with ``repr`` and read
back bit for bit (NaN as ``NaN``), so resumed results equal an uninterrupted run exactly.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from tmpjump.errors import TMPJumpError
from tmpjump.model.jumper import Jumper
from tmpjump.simulation import batch_results
from tmpjump.simulation.batch_options import BatchOptions
from tmpjump.simulation.batch_results import BatchEvaluation
from tmpjump.file_io import write_text_atomic

FORMAT = "tmpjump-checkpoint-1"


class CheckpointError(TMPJumpError):
    """A checkpoint file that belongs to another run, or that cannot be used."""


def fingerprint(jumpers: Sequence[Jumper], options: BatchOptions, chunk_size: int, linear: bool) -> str:
    """SHA-256 of everything a run's results depend on."""
    text = json.dumps({"designs": [j.to_dict() for j in jumpers], "options": dataclasses.asdict(options),
                       "chunk_size": chunk_size, "linear": linear}, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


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


def _decode(value: Any) -> Any:
    if isinstance(value, dict) and "__array__" in value:
        return np.array(value["values"], dtype=np.dtype(value["__array__"]))
    if isinstance(value, dict) and "__class__" in value:
        cls = getattr(batch_results, value["__class__"])  # only the batch engine's result classes
        return cls(**{k: _decode(v) for k, v in value.items() if k != "__class__"})
    if isinstance(value, list):
        return [_decode(v) for v in value]
    return value


def encode_evaluation(ev: BatchEvaluation) -> str:
    """One line of JSON, exact."""
    return json.dumps(_encode(ev), separators=(",", ":"))


def _record(index: int, ev: BatchEvaluation) -> str:
    return '{"chunk":%d,"result":%s}' % (index, encode_evaluation(ev))


# -- the file -------------------------------------------------------------------------------------------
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
        self._fingerprint: str | None = None

    def start(self, run_fingerprint: str, chunks: int) -> dict[int, BatchEvaluation]:
        """Open the checkpoint for a run; the chunks it already holds, by chunk index.

        Raises
        ------
        CheckpointError
            If the file exists without ``resume``, belongs to another run, or is not a checkpoint.
        """
        self._fingerprint = run_fingerprint
        done: dict[int, BatchEvaluation] = {}
        header = {"format": FORMAT, "fingerprint": run_fingerprint, "chunks": chunks}
        if self.path.exists():
            if not self.resume:
                raise CheckpointError(f"checkpoint {str(self.path)!r} exists: pass --resume to continue that run, "
                                      "or remove the file")
            done = self._read(run_fingerprint, chunks)
        # Rewrite the file with its valid lines only (dropping a torn last line), then append to it.
        lines = [json.dumps(header)] + [_record(i, ev) for i, ev in sorted(done.items())]
        write_text_atomic(self.path, "\n".join(lines) + "\n")
        return done

    def _read(self, run_fingerprint: str, chunks: int) -> dict[int, BatchEvaluation]:
        try:
            lines = self.path.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise CheckpointError(f"cannot read checkpoint {str(self.path)!r}: {exc}") from exc
        try:
            header = json.loads(lines[0]) if lines else {}
        except json.JSONDecodeError:
            header = {}
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            raise CheckpointError(f"{str(self.path)!r} is not a tmpjump checkpoint")
        if header.get("fingerprint") != run_fingerprint or header.get("chunks") != chunks:
            raise CheckpointError(f"checkpoint {str(self.path)!r} belongs to another run (other designs, batch "
                                  "options or chunk size): remove it, or rerun the command that made it")
        done: dict[int, BatchEvaluation] = {}
        for line in lines[1:]:
            try:
                record = json.loads(line)
                done[int(record["chunk"])] = _decode(record["result"])
            except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                break  # a line torn by a crash: it and anything after it are recomputed
        return done

    def add(self, index: int, ev: BatchEvaluation) -> None:
        """Record a finished chunk durably (one write, flush, fsync)."""
        line = _record(index, ev) + "\n"
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())

    def remove(self) -> None:
        """The run is complete and its outputs written: the checkpoint is no longer needed."""
        self.path.unlink(missing_ok=True)
