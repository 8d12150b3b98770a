"""Executors: where work units run. Each yields `(task, outcome)` pairs as units finish.

- `InlineExecutor`: in this process, one unit after another (debugging; ``--workers 0``).
- `LocalExecutor`: a pool of `workers` local processes started with the ``spawn`` context, each
  limited to one torch thread (`experiments.units.limit_threads`), so 2 workers fill 2 cores.
  A worker process that dies (killed, out of memory) breaks the pool: the pool is restarted and
  the units that were in flight are retried up to `max_retries` times before they are reported
  as failed.
- `DaskExecutor`: a Dask distributed cluster at a scheduler address (``--scheduler``) or a
  `distributed` cluster / client object. Units are submitted with ``pure=False``. A worker that
  dies (killed, out of memory, its node preempted) is handled twice over: the scheduler
  reschedules its tasks on other workers up to ``distributed.scheduler.allowed-failures`` times
  (default 3), and a unit that still ends as `KilledWorker` is resubmitted by this executor up to
  `max_resubmits` times before it is reported as failed. Dask's own ``retries=`` (here
  `retries`) only re-runs a unit that *raised*; it is not consumed by worker deaths
  (``Scheduler.stimulus_task_erred`` vs ``Scheduler.remove_worker`` in distributed).

  On a Slurm or PBS machine, start the cluster with dask-jobqueue and pass its address::

      from dask_jobqueue import SLURMCluster        # or PBSCluster
      cluster = SLURMCluster(cores=8, processes=8, memory="16GB", walltime="04:00:00")
      cluster.scale(jobs=4)                         # 4 nodes x 8 one-thread workers
      print(cluster.scheduler_address)              # -> costal campaign ... --scheduler ADDRESS

  (``processes == cores`` gives one thread per worker, as the units expect.) Workers need this
  package installed and, for lunar surfaces, the same data files; results come back to the
  client, which alone writes the store, so workers need no shared file system.

Outcomes are results or exceptions, never raised: the campaign records a failed unit and goes on.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol, TypeVar

from costal.errors import InputError

T = TypeVar("T")
R = TypeVar("R")


class Executor(Protocol):
    """Runs `fn` over tasks, yielding `(task, result or exception)` as each finishes."""

    name: str

    def run(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Iterator[tuple[T, R | BaseException]]: ...

    def describe(self) -> str: ...


class InlineExecutor:
    """Runs tasks one after another in this process."""

    name = "inline"

    def run(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Iterator[tuple[T, R | BaseException]]:
        for task in tasks:
            try:
                yield task, fn(task)
            except Exception as exc:  # the campaign records it and goes on
                yield task, exc

    def describe(self) -> str:
        return "in-process (1 unit at a time)"


class LocalExecutor:
    """A spawn-context process pool of `workers` one-thread processes.

    Args:
        workers: processes, >= 1.
        max_retries: how often a unit whose process died is resubmitted.
        initializer: run once in each new process (default: `limit_threads`).
    """

    name = "local"

    def __init__(self, workers: int, *, max_retries: int = 1, initializer: Callable[[], None] | None = None) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InputError(f"--workers must be a whole number >= 1 (0 runs in-process), got {workers!r}")
        from experiments.units import limit_threads

        self.workers = workers
        self.max_retries = max_retries
        self.initializer = initializer or limit_threads

    def describe(self) -> str:
        return f"{self.workers} local worker process(es), 1 thread each"

    def run(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Iterator[tuple[T, R | BaseException]]:
        pending = dict(enumerate(tasks))
        attempts = dict.fromkeys(pending, 0)
        while pending:
            pool = ProcessPoolExecutor(max_workers=min(self.workers, len(pending)),
                                       mp_context=multiprocessing.get_context("spawn"), initializer=self.initializer)
            try:
                futures: dict[Future[R], int] = {pool.submit(fn, task): i for i, task in pending.items()}
                for future in as_completed(futures):
                    i = futures[future]
                    try:
                        outcome: Any = future.result()
                    except BrokenProcessPool as exc:
                        attempts[i] += 1
                        if attempts[i] <= self.max_retries:
                            continue  # resubmitted to a fresh pool below
                        outcome = exc
                    except Exception as exc:
                        outcome = exc
                    task = pending.pop(i)
                    yield task, outcome
            finally:
                pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """Units on a Dask distributed cluster.

    Args:
        scheduler: a scheduler address (``tcp://host:8786``), a scheduler-file path ending in
            ``.json``, or a `distributed.Client` / cluster object (e.g. `LocalCluster`,
            dask-jobqueue's `SLURMCluster`).
        retries: extra attempts for a unit that raised an exception (Dask's ``retries=``).
        max_resubmits: how often a unit that ended as `KilledWorker` (its workers died more
            than ``allowed-failures`` times) is submitted again.
    """

    name = "dask"

    def __init__(self, scheduler: Any, *, retries: int = 0, max_resubmits: int = 1) -> None:
        self.scheduler = scheduler
        self.retries = retries
        self.max_resubmits = max_resubmits

    def _client(self) -> tuple[Any, bool]:
        from distributed import Client

        if isinstance(self.scheduler, Client):
            return self.scheduler, False
        try:
            if isinstance(self.scheduler, str) and self.scheduler.endswith(".json"):
                return Client(scheduler_file=self.scheduler), True
            return Client(self.scheduler), True
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(
                f"cannot reach a Dask scheduler at {self.scheduler!r} ({exc}); start one (`dask scheduler`, "
                "or dask-jobqueue on Slurm/PBS) and pass its address, e.g. --scheduler tcp://HOST:8786"
            ) from None

    def describe(self) -> str:
        return f"Dask cluster at {getattr(self.scheduler, 'scheduler_address', self.scheduler)}"

    def run(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Iterator[tuple[T, R | BaseException]]:
        from distributed import KilledWorker
        from distributed import as_completed as dask_completed

        client, owned = self._client()
        futures: dict[Any, tuple[T, int]] = {}
        try:
            for task in tasks:
                futures[client.submit(fn, task, pure=False, retries=self.retries)] = (task, 0)
            completed = dask_completed(list(futures))
            for future in completed:
                task, resubmits = futures.pop(future)
                if future.status == "finished":
                    outcome: Any = future.result()
                elif future.status == "error":
                    outcome = future.exception()
                else:
                    outcome = RuntimeError(f"the Dask task ended as {future.status!r}")
                future.release()
                if isinstance(outcome, KilledWorker) and resubmits < self.max_resubmits:
                    again = client.submit(fn, task, pure=False, retries=self.retries)
                    futures[again] = (task, resubmits + 1)
                    completed.add(again)
                    continue
                yield task, outcome
        finally:
            for future in futures:
                future.cancel()
            if owned:
                client.close()


def usable_cores() -> int:
    """Cores this process may run on (CPU affinity where the platform reports it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return max(1, multiprocessing.cpu_count())


def make_executor(*, workers: int | None = None, scheduler: Any = None) -> Executor:
    """The executor a campaign command asks for.

    Args:
        workers: local processes (None: one per usable core; 0: in-process).
        scheduler: a Dask scheduler address or object; wins over `workers`.
    """
    if scheduler is not None:
        return DaskExecutor(scheduler)
    if workers is None:
        workers = usable_cores()
    if workers == 0:
        return InlineExecutor()
    return LocalExecutor(workers)
