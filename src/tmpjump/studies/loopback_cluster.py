"""A real dask cluster on this machine: ``dask scheduler`` and ``dask worker`` as their own processes.

Everything listens on the loopback address 127.0.0.1 only, on ports the system picks (the
scheduler writes its address to a scheduler file). Workers run without a nanny, so the pid of a
worker is the process that computes (killing it loses the worker, as a crashed machine would).
Used by the cluster tests and benchmarks/bench_cluster.py; the commands reach such a cluster
with ``--scheduler ADDRESS`` like any other.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Mapping

from tmpjump.errors import TMPJumpError
from tmpjump.studies.distributed import WORKER_ENVIRONMENT

HOST = "127.0.0.1"
START_TIMEOUT = 60.0
"""Seconds to wait for the scheduler's file and for workers to register (a loaded machine is slow)."""


class LoopbackCluster:
    """A scheduler and workers on 127.0.0.1, each its own process; a context manager that stops them.

    Parameters
    ----------
    workdir : path
        Where the scheduler file and the processes' logs go.
    workers : int
        Workers started with the scheduler (one thread each).
    worker_env : mapping, optional
        The whole environment of the workers (default: this process's), e.g. a clean one: a
        ``PATH`` without compilers, a ``PYTHONPATH`` of another installation of tmpjump.
    python : str
        The Python interpreter of the workers (default: this one).
    """

    def __init__(self, workdir: str | Path, workers: int = 2, *, worker_env: Mapping[str, str] | None = None,
                 python: str = sys.executable) -> None:
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.scheduler_file = self.workdir / "scheduler.json"
        self.scheduler: subprocess.Popen | None = None
        self.workers: list[subprocess.Popen] = []
        self._initial = workers
        self._worker_env = None if worker_env is None else dict(worker_env)
        self._python = python
        self._started = 0
        self.address = ""

    # -- processes ----------------------------------------------------------------------------------
    def _spawn(self, name: str, args: list[str], env: Mapping[str, str] | None = None,
               python: str = sys.executable) -> subprocess.Popen:
        log = open(self.workdir / f"{name}.log", "wb")
        # Scratch space in the work directory: dask's default (/tmp/dask-scratch-space) is shared with
        # every other dask user of the machine, whose stale directories a new process would purge.
        env = {**(os.environ if env is None else env), "DASK_TEMPORARY_DIRECTORY": str(self.workdir)}
        return subprocess.Popen([python, "-m", *args], stdout=log, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)  # a Ctrl-C meant for the caller does not reach it

    def start(self) -> "LoopbackCluster":
        self.scheduler_file.unlink(missing_ok=True)
        self.scheduler = self._spawn("scheduler", [
            "distributed.cli.dask_scheduler", "--host", HOST, "--port", "0", "--no-dashboard",
            "--scheduler-file", str(self.scheduler_file)])
        deadline = time.monotonic() + START_TIMEOUT
        while not self.scheduler_file.exists() or not self.scheduler_file.read_text().strip():
            if self.scheduler.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise TMPJumpError(f"the dask scheduler did not start (log: {self.workdir / 'scheduler.log'})")
            time.sleep(0.1)
        time.sleep(0.1)  # the file is written in one go, but give the writer its close
        self.address = json.loads(self.scheduler_file.read_text())["address"]
        if not self.address.startswith(f"tcp://{HOST}:"):
            self.stop()
            raise TMPJumpError(f"the scheduler listens on {self.address}, not on {HOST}")
        for _ in range(self._initial):
            self.add_worker()
        self.wait_for_workers(self._initial)
        return self

    def add_worker(self) -> subprocess.Popen:
        """Start one more worker (one thread, no nanny, loopback only); returns its process."""
        self._started += 1
        name = f"worker{self._started}"
        # started as docs/STUDIES.md tells a user to start workers: without the statistical profiler
        env = {**(os.environ if self._worker_env is None else self._worker_env), **WORKER_ENVIRONMENT}
        worker = self._spawn(name, [
            "distributed.cli.dask_worker", self.address, "--host", HOST, "--nthreads", "1", "--no-nanny",
            "--no-dashboard", "--name", name, "--local-directory", str(self.workdir / name)],
            env, self._python)
        self.workers.append(worker)
        return worker

    def client(self):
        """A dask client of this cluster (close it after use)."""
        from distributed import Client

        return Client(self.address, timeout="30s")

    def worker_addresses(self, client=None) -> dict[str, str]:
        """Worker name -> address of the workers registered now (through ``client``, else a new one)."""
        if client is None:
            with self.client() as own:
                return self.worker_addresses(own)
        return {w["name"]: a for a, w in client.scheduler_info(n_workers=-1)["workers"].items()}

    def wait_for_workers(self, n: int) -> None:
        with self.client() as client:
            try:
                client.wait_for_workers(n, timeout=START_TIMEOUT)
            except Exception as exc:  # a TimeoutError of dask's own kind
                self.stop()
                raise TMPJumpError(f"fewer than {n} dask workers came up in {START_TIMEOUT:g} s "
                                   f"(logs in {self.workdir})") from exc

    def stop(self) -> None:
        """Stop every process this cluster started, by its own pid: the workers, then the scheduler
        (a worker whose scheduler is gone would spend its time trying to reconnect)."""
        for group in (self.workers, [self.scheduler]):
            alive = [p for p in group if p is not None and p.poll() is None]
            for p in alive:
                p.send_signal(signal.SIGTERM)
            for p in alive:
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()

    def __enter__(self) -> "LoopbackCluster":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
