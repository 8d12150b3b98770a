"""A Dask worker SIGKILLed while it runs a unit: the unit is retried, the campaign completes with
exactly the local executor's results and no duplicate records."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from experiments.executors import DaskExecutor, LocalExecutor
from tests.experiments.campaign_helpers import assert_same_results, run, tiny

SLOWER = {"trials": 4, "fit": {"preset": "paper", "iterations": 40}}  # 4 units of ~1 s each


def _kill_a_busy_worker(address: str, out: Path, done: threading.Event, report: dict[str, object]) -> None:
    """Wait until a worker is running a unit, then SIGKILL that worker process (not its nanny)."""
    from distributed import Client

    with Client(address, set_as_default=False) as client:
        deadline = time.monotonic() + 120
        while not done.is_set() and time.monotonic() < deadline:
            busy = [worker for worker, keys in client.processing().items() if keys]
            if busy:
                time.sleep(1.0)  # the unit is past torch's import and into its fits
                pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
                report["stored_at_kill"] = len(list((out / "runs").rglob("trial*.json")))
                report["pid"] = pid
                os.kill(pid, signal.SIGKILL)
                return
            time.sleep(0.05)


@pytest.mark.parametrize("allowed_failures", [3, 0], ids=["scheduler-reschedules", "executor-resubmits"])
def test_a_killed_dask_worker_loses_no_unit(tmp_path: Path, allowed_failures: int):
    distributed = pytest.importorskip("distributed")
    import dask

    reference = tmp_path / "local"
    run(tiny(**SLOWER), reference, LocalExecutor(2))
    out = tmp_path / "dask"
    report: dict[str, object] = {}
    done = threading.Event()
    # allowed-failures 0: the scheduler gives up on the first death (KilledWorker) and the
    # executor's own resubmission must save the unit.
    with dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures}), distributed.LocalCluster(
        processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        killer = threading.Thread(target=_kill_a_busy_worker, args=(cluster.scheduler_address, out, done, report))
        killer.start()
        try:
            summary = run(tiny(**SLOWER), out, DaskExecutor(cluster.scheduler_address))
        finally:
            done.set()
            killer.join()
        with distributed.Client(cluster, set_as_default=False) as client:
            pids = set(client.run(os.getpid).values())
    assert "pid" in report, "no worker was seen running a unit, so none was killed"
    assert report["pid"] not in pids  # it really died (its nanny started a new process)
    assert report["stored_at_kill"] < 8  # killed while the campaign was running
    assert summary.errors == 0 and summary.ok == 8 and summary.complete
    sidecars = sorted((out / "runs").rglob("trial*.json"))
    assert len(sidecars) == 8 == len({p.as_posix() for p in sidecars})
    for path in (out / "runs").rglob("trial*[0-9].parquet"):
        records = pd.read_parquet(path)
        assert records["run_id"].nunique() == 1 and not records["step"].duplicated().any(), path
    assert_same_results(reference, out)
