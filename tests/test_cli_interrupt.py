"""Ctrl-C at the terminal during a sweep on a local dask cluster: one line, exit status 130.

A terminal's Ctrl-C signals every process of the foreground process group, the dask workers
too; the test does the same (the CLI runs in a session of its own, and SIGINT goes to its whole
group) once the sweep's first chunk has landed in its checkpoint, so the workers are running.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import as_at_a_terminal

pytest.importorskip("distributed")

WAIT = 90.0  # s: the longest the cluster's start and the first chunk may take on a loaded machine


def test_ctrl_c_during_a_local_cluster_sweep_prints_one_line_and_exits_130(tmp_path: Path) -> None:
    checkpoint = tmp_path / "sweep.ckpt"
    # 4000 designs in chunks of 100 on the NumPy engine: long enough to be interrupted mid-run
    run = subprocess.Popen([sys.executable, "-m", "tmpjump.cli", "sweep", "--samples", "4000", "--seed", "3",
                            "--chunk-size", "100", "--engine", "numpy", "--workers", "2", "--no-progress", "--csv", str(tmp_path / "out.csv"),
                            "--checkpoint", str(checkpoint)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                           preexec_fn=as_at_a_terminal)
    try:
        deadline = time.monotonic() + WAIT
        while not (checkpoint.exists() and len(checkpoint.read_text().splitlines()) >= 2):
            assert run.poll() is None, f"the sweep ended before its first chunk: {run.stderr.read()}"
            assert time.monotonic() < deadline, "timed out waiting for the first chunk"
            time.sleep(0.05)
        os.killpg(run.pid, signal.SIGINT)
        _, stderr = run.communicate(timeout=WAIT)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
            run.wait()
    assert run.returncode == 130, stderr
    assert stderr.splitlines() == ["error: interrupted"]
    assert not (tmp_path / "out.csv").exists()
