"""Results are bit-identical whatever runs them: in-process, 1 or 2 local workers, Dask."""

from __future__ import annotations

from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from experiments.executors import DaskExecutor, LocalExecutor, make_executor
from tests.experiments import dying_task
from tests.experiments.campaign_helpers import assert_same_results, run, tiny


@pytest.mark.parametrize("workers", [1, 2])
def test_local_workers_match_the_in_process_reference(reference: Path, tmp_path: Path, workers: int):
    out = tmp_path / f"workers{workers}"
    summary = run(tiny(), out, LocalExecutor(workers))
    assert summary.ok == 4
    assert_same_results(reference, out)


def test_dask_local_cluster_matches_the_local_executor(reference: Path, tmp_path: Path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "dask"
    with distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        summary = run(tiny(), out, DaskExecutor(cluster.scheduler_address))
    assert summary.ok == 4
    assert_same_results(reference, out)


def test_a_dead_worker_is_replaced_and_its_unit_retried(tmp_path: Path):
    marker = str(tmp_path / "marker")
    executor = LocalExecutor(1, max_retries=1, initializer=dying_task.noop)
    assert list(executor.run(dying_task.die_once, [marker])) == [(marker, "survived")]
    (tmp_path / "marker").unlink()
    [(task, outcome)] = LocalExecutor(1, max_retries=0, initializer=dying_task.noop).run(dying_task.die_once, [marker])
    assert isinstance(outcome, BrokenProcessPool)


def test_executor_choice():
    assert make_executor(workers=0).name == "inline"
    assert make_executor(workers=2).name == "local"
    assert make_executor(scheduler="tcp://127.0.0.1:1").name == "dask"
    with pytest.raises(ValueError, match="--workers"):
        LocalExecutor(0)
