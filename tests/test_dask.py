"""Studies on a real dask.distributed cluster equal the serial run exactly (tmpjump.studies.distributed).

The cluster is a LocalCluster of two worker processes talking over loopback TCP, the way
``--scheduler ADDRESS`` reaches a remote one.
"""

from __future__ import annotations

import json

import dask

import numpy as np
import pytest

from tmpjump.cli import main
from tmpjump.studies.distributed import chunked, evaluate
from tmpjump.errors import InvalidParameterError, TMPJumpError
from tmpjump.model.presets import preset_jumper
from tmpjump.studies.sweep import StudyBase, random_points, study_bounds

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as lc:
        yield lc


@pytest.fixture(scope="module")
def jumpers():
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    return [base.jumper(p) for p in random_points(study_bounds(), 6, seed=11)]


def _same(a, b) -> None:
    for name in ("F_max", "stored_energy", "R_n", "k_eq", "C", "H0", "u_max"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for which in ("tmp", "linear"):
        for name in ("airtime", "clearance", "t_liftoff", "t_landing", "steps"):
            np.testing.assert_array_equal(getattr(getattr(a, which), name), getattr(getattr(b, which), name))
    assert a.error == b.error


def _executed_per_worker(address: str) -> dict[str, int]:
    """How many tasks each worker of the cluster has run so far."""
    with distributed.Client(address) as client:
        return client.run(lambda dask_worker: dask_worker.state.executed_count)


def test_a_cluster_run_equals_the_serial_run_exactly(cluster, jumpers):
    serial = evaluate(jumpers, chunk_size=2, serial=True)
    seen = []
    before = _executed_per_worker(cluster.scheduler_address)
    remote = evaluate(jumpers, chunk_size=2, scheduler=cluster.scheduler_address, progress=seen.append)
    after = _executed_per_worker(cluster.scheduler_address)
    _same(serial, remote)
    assert sorted(seen) == [2, 2, 2]  # three tasks
    assert np.all(np.isfinite(serial.tmp.airtime))
    # and both workers took part (three chunks of seconds each, one thread per worker)
    assert len(after) == 2 and all(after[w] > before.get(w, 0) for w in after), (before, after)


def test_serial_chunks_share_one_engine_call_with_the_chunks_numbers(jumpers, monkeypatch):
    """In this process the chunks run as one batch (the engine's fixed cost once), with the same numbers."""
    import tmpjump.studies.distributed as dist
    from tmpjump.simulation.batch import BatchEvaluation, BatchOptions

    calls = []
    real = dist.evaluate_chunk
    monkeypatch.setattr(dist, "evaluate_chunk", lambda chunk, *a, **k: calls.append(len(chunk)) or real(chunk, *a, **k))
    together = evaluate(jumpers, chunk_size=2, serial=True)
    assert calls == [6]
    _same(together, BatchEvaluation.concatenate([real(c, BatchOptions()) for c in chunked(jumpers, 2)]))
    assert dist.serial_batches([0, 1, 2, 3], [3, 3, 3, 1], limit=6) == [[0, 1], [2, 3]]
    assert dist.serial_batches([1, 3], [5, 9, 5, 5], limit=4) == [[1], [3]]  # a chunk above the limit alone


def test_sweep_command_on_the_cluster_equals_the_serial_command(cluster, capsys):
    argv = ["sweep", "--param", "alpha", "--values", "40:70:10", "--chunk-size", "2", "--no-progress", "--json"]
    assert main(argv + ["--serial"]) == 0
    serial = json.loads(capsys.readouterr().out)["rows"]
    assert main(argv + ["--scheduler", cluster.scheduler_address]) == 0
    remote = json.loads(capsys.readouterr().out)["rows"]
    assert remote == serial


def test_chunks_and_bad_execution_settings(monkeypatch):
    assert chunked(list(range(5)), 2) == [[0, 1], [2, 3], [4]]
    with pytest.raises(InvalidParameterError):
        chunked([1], 0)
    with pytest.raises(InvalidParameterError, match="not both"):
        evaluate([preset_jumper("nonlinear")], scheduler="tcp://127.0.0.1:1", workers=2)
    monkeypatch.setattr("tmpjump.studies.distributed.CONNECT_TIMEOUT", "1s")  # nothing listens on port 9
    with pytest.raises(TMPJumpError, match="cannot connect"):
        evaluate([preset_jumper("nonlinear")], scheduler="tcp://127.0.0.1:9")


# a lambda: cloudpickle sends it by value (the workers cannot import this test module)
_profiler_running = (lambda dask_worker: bool(dask.config.get("distributed.worker.profile.enabled"))
                     or ("profile" in dask_worker.periodic_callbacks
                         and dask_worker.periodic_callbacks["profile"].is_running()))


def test_the_workers_tmpjump_starts_run_without_the_statistical_profiler(tmp_path):
    """The profiler's 10 ms stack samples cost 30 % of a two-worker C sweep on two cores
    (tmpjump.studies.distributed.WORKER_CONFIG): off in a local cluster and in the loopback one."""
    from tmpjump.studies.distributed import local_client
    from tmpjump.studies.loopback_cluster import LoopbackCluster

    with local_client(1) as client:
        assert list(client.run(_profiler_running).values()) == [False]
    with LoopbackCluster(tmp_path, workers=1) as loopback, loopback.client() as client:
        assert list(client.run(_profiler_running).values()) == [False]
    # and dask's own default, which this guards against, has it on
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as lc, distributed.Client(lc) as client:
        assert list(client.run(_profiler_running).values()) == [True]
