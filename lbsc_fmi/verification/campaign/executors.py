"""Where campaign tasks run: local worker processes by default, or a Dask cluster.

Both offer ``imap(fn, tasks)`` yielding ``(task, result)`` as tasks finish, in any order; the
result is what ``fn`` returned, or the exception that ended the task. A task whose worker
process dies is an error outcome (never a crash of the campaign); tasks that merely shared
the dead pool are run again.
"""

from __future__ import annotations

import multiprocessing
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol, TypeVar

__all__ = [
    "DaskExecutor",
    "Executor",
    "InlineExecutor",
    "LocalExecutor",
    "WorkerDied",
    "make_executor",
]

T = TypeVar("T")  # a task: picklable, since it is sent to another process
R = TypeVar("R")


class WorkerDied(Exception):
    """The process running a task died (twice): the task's outcome is an error."""


class Executor(Protocol):
    workers: int

    def imap(
        self, fn: Callable[[T], R], tasks: Sequence[T]
    ) -> Iterator[tuple[T, R | Exception]]: ...

    def close(self) -> None: ...


class LocalExecutor:
    """A pool of ``workers`` spawned processes; at most 2 x workers tasks in flight."""

    def __init__(self, workers: int) -> None:
        self.workers = max(1, workers)
        self._pool: ProcessPoolExecutor | None = None

    def _fresh_pool(self) -> ProcessPoolExecutor:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = ProcessPoolExecutor(
            self.workers, mp_context=multiprocessing.get_context("spawn")
        )
        return self._pool

    def imap(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Iterator[tuple[T, R | Exception]]:
        """Run ``tasks``; when a worker dies, every task that was in flight becomes a suspect
        and is run again alone on a fresh pool, so only the task that kills a worker when it
        runs by itself is reported as :class:`WorkerDied`."""
        pending = deque(tasks)
        suspects: deque[T] = deque()
        pool = self._pool or self._fresh_pool()
        running: dict[Future[R], tuple[T, bool]] = {}
        while pending or suspects or running:
            if suspects:
                if not running:
                    task = suspects.popleft()
                    running[pool.submit(fn, task)] = (task, True)
            else:
                while pending and len(running) < 2 * self.workers:
                    task = pending.popleft()
                    running[pool.submit(fn, task)] = (task, False)
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            broken = False
            for future in done:
                task, alone = running.pop(future)
                try:
                    yield task, future.result()
                except BrokenProcessPool:
                    broken = True
                    if alone:
                        yield (
                            task,
                            WorkerDied("the worker process died while running this scenario alone"),
                        )
                    else:
                        suspects.append(task)
                except Exception as exc:  # the task itself raised: its outcome is an error
                    yield task, exc
            if broken:
                suspects.extend(task for task, _ in running.values())
                running.clear()
                pool = self._fresh_pool()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class InlineExecutor:
    """Tasks run one after the other in the calling process: for tests (a monkeypatched
    function is seen) and debugging (a breakpoint in a monitor is hit); no isolation, so a
    task that kills its process kills the campaign."""

    workers = 1

    def imap(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Iterator[tuple[T, R | Exception]]:
        for task in tasks:
            try:
                yield task, fn(task)
            except Exception as exc:  # the task itself raised: its outcome is an error
                yield task, exc

    def close(self) -> None:
        pass


class DaskExecutor:
    """Tasks on a Dask cluster (``distributed`` scheduler at ``address``)."""

    def __init__(self, address: str | Any) -> None:
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover - depends on the install
            from lbsc_fmi.errors import ConfigError

            raise ConfigError(
                "--scheduler: Dask is not installed; pip install 'lbsc-fmi[dask]'"
            ) from exc
        self._own = not hasattr(address, "submit")
        client: Any = Client(address) if self._own else address
        self._client = client
        self.workers = max(1, sum(client.nthreads().values()))

    def imap(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Iterator[tuple[T, R | Exception]]:
        from distributed import as_completed

        futures = {self._client.submit(fn, task, pure=False): task for task in tasks}
        for future in as_completed(futures):
            task = futures[future]
            try:
                yield task, future.result()
            except Exception as exc:  # a lost worker or a killed task
                yield task, WorkerDied(f"the Dask task failed: {type(exc).__name__}: {exc}")

    def close(self) -> None:
        if self._own:
            self._client.close()


def make_executor(workers: int, scheduler: str | None) -> Executor:
    return DaskExecutor(scheduler) if scheduler else LocalExecutor(workers)
