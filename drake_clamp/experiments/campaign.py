"""Where a campaign's independent simulations run: local processes (joblib) or Dask.

A campaign (Table 4.2's trials, chapter 5's ground truth, the control comparison, a sweep) is
a list of independent tasks, each a call ``function(*arguments)`` that builds and simulates
its own diagram.  ``run_tasks`` sends them to a ``Backend`` and returns their results in the
order of the tasks, whatever order they finish in, so that the same seeds give the same
tables on every backend.  A progress bar (tqdm, on standard error) shows the tasks done, the
elapsed time and an estimate of the time left.
"""

from __future__ import annotations

import asyncio
import warnings
from dataclasses import dataclass
from typing import Callable, Sequence

from tqdm import tqdm

SCHEDULER_TIMEOUT_S = 10.0  # how long a connection to a Dask scheduler may take


class SchedulerError(ConnectionError):
    """A Dask scheduler address that is malformed or cannot be reached (one line: the
    address and what to check)."""


@dataclass(frozen=True)
class Backend:
    """A campaign's executor.

    ``kind``: ``"joblib"`` (the default: ``jobs`` local worker processes, joblib's loky) or
    ``"dask"`` (Dask distributed: the cluster at ``scheduler``, an address such as
    ``tcp://10.0.0.5:8786``, or, without one, a local cluster of ``jobs`` single-threaded
    worker processes started for the campaign and closed after it)."""

    kind: str = "joblib"
    jobs: int = 1
    scheduler: str | None = None

    def __post_init__(self):
        if self.kind not in ("joblib", "dask"):
            raise ValueError(f"backend kind must be 'joblib' or 'dask' (got {self.kind!r})")
        if self.scheduler is not None and self.kind != "dask":
            raise ValueError("a scheduler address needs the dask backend")
        if self.jobs < 1:
            raise ValueError(f"jobs must be >= 1 (got {self.jobs})")
        if self.scheduler is not None:
            check_address(self.scheduler)

    @property
    def description(self) -> str:
        """One line for the console and the JSON summaries' ``backend`` key."""
        if self.kind == "joblib":
            return f"joblib, {self.jobs} local process(es)"
        if self.scheduler:
            return f"dask, scheduler {self.scheduler}"
        return f"dask, local cluster of {self.jobs} worker(s)"


LOCAL = Backend()


def check_address(scheduler: str) -> None:
    """A ValueError unless ``scheduler`` reads as a Dask address (``tcp://host:8786``,
    ``host:8786``, ``tls://...``); nothing is contacted."""
    from distributed.comm import parse_address, parse_host_port
    from distributed.comm.registry import backends

    try:
        protocol, location = parse_address(scheduler)
        if protocol not in backends:
            raise ValueError(f"unknown protocol {protocol!r}; known: {', '.join(sorted(backends))}")
        if protocol in ("tcp", "tls"):
            parse_host_port(location)
    except ValueError as error:
        raise ValueError(f"{scheduler!r} is not a Dask scheduler address such as "
                         f"tcp://host:8786 ({error})") from None


def connect(scheduler: str, timeout_s: float | None = None):
    """A ``distributed.Client`` of the scheduler at ``scheduler``; a ``SchedulerError`` (one
    line) if the address is malformed or nothing answers there within ``timeout_s`` (default
    ``SCHEDULER_TIMEOUT_S``)."""
    from distributed import Client

    timeout_s = SCHEDULER_TIMEOUT_S if timeout_s is None else timeout_s
    try:
        check_address(scheduler)
        return Client(scheduler, timeout=timeout_s)
    except ValueError as error:
        raise SchedulerError(str(error)) from None
    except (OSError, TimeoutError, asyncio.TimeoutError) as error:
        why = "" if str(error).startswith("Timed out") else f" ({error})"
        raise SchedulerError(f"cannot reach a Dask scheduler at {scheduler} within "
                             f"{timeout_s:g} s{why}; is `dask scheduler` running there, and "
                             "is its port open?") from None


def run_tasks(function: Callable, tasks: Sequence[tuple], backend: Backend = LOCAL,
              description: str = "runs", show_progress: bool = True) -> list:
    """``[function(*task) for task in tasks]``, run on ``backend``, results in task order.

    ``function`` must be importable by the workers (a module-level function of an installed
    package) and its arguments and results picklable."""
    tasks = list(tasks)
    bar = tqdm(total=len(tasks), desc=description, unit="run", disable=not show_progress,
               dynamic_ncols=True, leave=True)
    try:
        if backend.kind == "dask":
            return _run_dask(function, tasks, backend, bar)
        return _run_joblib(function, tasks, backend, bar)
    finally:
        bar.close()


def _run_joblib(function, tasks, backend, bar) -> list:
    if backend.jobs == 1 or len(tasks) <= 1:
        results = []
        for task in tasks:
            results.append(function(*task))
            bar.update()
        return results
    from joblib import Parallel, delayed

    results = []
    for result in Parallel(n_jobs=backend.jobs, return_as="generator")(
            delayed(function)(*task) for task in tasks):
        results.append(result)
        bar.update()
    return results


def _run_dask(function, tasks, backend, bar) -> list:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if backend.scheduler:
        client = connect(backend.scheduler)
    else:
        with warnings.catch_warnings():  # the scheduler's HTTP server moves to a free port
            warnings.filterwarnings("ignore", message="Port 8787 is already in use")
            cluster = LocalCluster(n_workers=backend.jobs, threads_per_worker=1,
                                   processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [client.submit(function, *task, pure=False) for task in tasks]
        for _ in as_completed(futures):
            bar.update()
        return client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


__all__ = ["Backend", "LOCAL", "SchedulerError", "check_address", "connect", "run_tasks"]
