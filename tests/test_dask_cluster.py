"""Sweeps on a real dask cluster (``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1),
a worker killed mid-sweep, Ctrl-C, and checkpoints that survive ``kill -9``.

The cluster's processes are started and stopped by the test (tmpjump.studies.loopback_cluster),
listen on loopback only, on ports the system picks. Expected results are the serial run's: a
chunk is a pure function of its designs, so every way of running must give the same numbers.
"""

from __future__ import annotations

import csv
import io
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import as_at_a_terminal

from tmpjump.cli import main
from tmpjump.studies.loopback_cluster import LoopbackCluster

distributed = pytest.importorskip("distributed")

# 400 random designs in 8 chunks on the C batch engine: tasks of about a tenth of a second each
# (the NumPy engine's fixed cost per chunk would make this suite minutes long on a loaded machine)
DESIGNS, CHUNKS = 400, 8
SWEEP = ["sweep", "--samples", str(DESIGNS), "--seed", "16", "--chunk-size", str(DESIGNS // CHUNKS), "--engine", "c",
         "--no-progress"]
WAIT = 60.0  # s: the longest any step may take on the loaded 2-core machine before the test fails


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with LoopbackCluster(tmp_path_factory.mktemp("dask"), workers=2) as c:
        yield c


@pytest.fixture(scope="module")
def serial_csv(tmp_path_factory) -> str:
    out = tmp_path_factory.mktemp("serial") / "serial.csv"
    assert main(SWEEP + ["--serial", "--csv", str(out)]) == 0
    return out.read_text()


def _cli(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "tmpjump.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=as_at_a_terminal, **kw)


def _wait_until(condition, what: str, process: subprocess.Popen | None = None) -> None:
    deadline = time.monotonic() + WAIT
    while not condition():
        if process is not None and process.poll() is not None:
            pytest.fail(f"the sweep ended before {what} (make its chunks longer?): {process.stderr.read()}")
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.05)


def _chunk_lines(path: Path) -> int:
    return max(0, len(path.read_text().splitlines()) - 1) if path.exists() else 0


def test_the_cluster_is_real_and_on_loopback(cluster):
    assert cluster.address.startswith("tcp://127.0.0.1:")
    workers = cluster.worker_addresses()
    assert len(workers) == 2 and all(a.startswith("tcp://127.0.0.1:") for a in workers.values())
    assert all(p.poll() is None for p in [cluster.scheduler, *cluster.workers])


def test_sweep_through_the_scheduler_equals_the_serial_run(cluster, serial_csv, tmp_path, capsys):
    out = tmp_path / "cluster.csv"
    assert main(SWEEP + ["--scheduler", cluster.address, "--csv", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)["study"]["execution"]
    assert out.read_text() == serial_csv
    assert report["where"] == f"on the dask scheduler {cluster.address}" and report["workers_lost"] == []


def test_a_worker_killed_mid_sweep(cluster, serial_csv, tmp_path):
    """Every design exactly once, the same numbers, and the run says that a worker was lost."""
    out = tmp_path / "fault.csv"
    run = _cli(*SWEEP, "--scheduler", cluster.address, "--csv", str(out))
    victim = cluster.workers[0]
    name = "worker1"
    with cluster.client() as client:
        def victim_busy() -> bool:
            address = cluster.worker_addresses(client).get(name)
            return bool(address and client.processing().get(address))

        _wait_until(victim_busy, f"{name} to run a chunk", run)
        victim.send_signal(signal.SIGKILL)
        victim.wait()
    stdout, stderr = run.communicate(timeout=WAIT * 2)
    assert run.returncode == 0, stderr
    assert out.read_text() == serial_csv                      # same numbers, same order
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert sorted(int(r["index"]) for r in rows) == list(range(DESIGNS))  # every design exactly once
    assert "warning: dask worker tcp://127.0.0.1:" in stderr and "lost" in stderr
    assert "1 dask worker lost during the run" in stdout
    cluster.workers.remove(victim)      # a fresh second worker for the tests that follow
    cluster.add_worker()
    cluster.wait_for_workers(2)


def test_ctrl_c_leaves_no_partial_output_and_the_previous_file_intact(cluster, tmp_path):
    out = tmp_path / "result.csv"
    out.write_text("the previous result\n")
    checkpoint = tmp_path / "sweep.ckpt"
    # 40 chunks on the NumPy engine (a fixed cost per chunk, most of a second): the sweep is still
    # running when the Ctrl-C arrives after the first chunk, even on an idle machine (8 chunks of the
    # C engine, or even of NumPy, could all finish before the signal is sent)
    slow = ["sweep", "--samples", "4000", "--seed", "16", "--chunk-size", "100", "--engine", "numpy", "--no-progress"]
    run = _cli(*slow, "--scheduler", cluster.address, "--csv", str(out), "--checkpoint", str(checkpoint))
    _wait_until(lambda: _chunk_lines(checkpoint) >= 1, "the first chunk", run)
    run.send_signal(signal.SIGINT)
    stdout, stderr = run.communicate(timeout=WAIT)
    assert run.returncode == 130, stderr
    assert "interrupted" in stderr
    assert out.read_text() == "the previous result\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.csv", "sweep.ckpt"]  # no temporary files


def test_checkpoint_resume_after_kill_9(tmp_path, serial_csv, monkeypatch, capsys):
    """Kill the whole sweep mid-run; --resume computes only the chunks the checkpoint lacks.

    The designs of SWEEP in 200 chunks of 2: a sweep of 8 C-engine chunks can end before the kill
    arrives on an idle machine, one of 200 (each fsynced) cannot."""
    sweep = [("2" if SWEEP[k - 1] == "--chunk-size" else a) for k, a in enumerate(SWEEP)]
    chunks = DESIGNS // 2
    out = tmp_path / "resumed.csv"
    checkpoint = tmp_path / "sweep.ckpt"
    run = _cli(*sweep, "--serial", "--csv", str(out), "--checkpoint", str(checkpoint))
    _wait_until(lambda: _chunk_lines(checkpoint) >= 2, "two finished chunks", run)
    run.send_signal(signal.SIGKILL)
    run.wait()
    assert not out.exists()
    kept = _chunk_lines(checkpoint)
    assert 2 <= kept < chunks
    # without --resume the checkpoint is not silently overwritten
    assert main(sweep + ["--serial", "--csv", str(out), "--checkpoint", str(checkpoint)]) == 2
    assert "--resume" in capsys.readouterr().err
    import tmpjump.studies.distributed as dist

    computed = []
    real = dist.evaluate_chunk
    monkeypatch.setattr(dist, "evaluate_chunk", lambda chunk, *a, **k: computed.append(len(chunk)) or real(chunk, *a, **k))
    assert main(sweep + ["--serial", "--csv", str(out), "--checkpoint", str(checkpoint), "--resume", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)["study"]["execution"]
    assert len(computed) == chunks - kept                         # the finished chunks were not recomputed
    assert report["from_checkpoint"] == kept and report["computed"] == chunks - kept
    assert out.read_text() == serial_csv                      # bit for bit the uninterrupted run
    assert not checkpoint.exists()                            # complete: nothing left to resume
    # a checkpoint of another sweep (other designs: another fingerprint) is refused
    checkpoint.write_text('{"format": "tmpjump-checkpoint-2", "fingerprint": "0123", "chunks": %d}\n' % chunks)
    assert main(sweep + ["--serial", "--checkpoint", str(checkpoint), "--resume"]) == 2
    assert "belongs to another run" in capsys.readouterr().err
