"""Executors: run a picklable module-level function over many independent inputs.

- ``local``: a ``concurrent.futures.ProcessPoolExecutor`` (forkserver start method, the worker
  modules preloaded in the server so workers start fast and no thread is forked);
- ``ray``: ray tasks, on the cluster at ``address`` or on a local ray started here
  (``num_cpus=workers``, no dashboard);
- ``serial``: in this process, one after the other (debugging, baselines).

``imap_unordered`` yields (index, result) as runs finish; ``map`` returns results in order.
An exception in a run is raised in the driver, naming the input's index.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol, TypeVar

from core.optional_extras import import_extra

T = TypeVar("T")
R = TypeVar("R")

PRELOAD = ["lab.campaign.worker", "lab.tune.tasks"]
"""Modules imported once in the forkserver, inherited by every worker."""


class RunFailed(RuntimeError):
    """A run raised in a worker; the message names the input's index and the error."""


class Executor(Protocol):
    name: str
    workers: int

    def imap_unordered(
        self, fn: Callable[[T], R], items: Sequence[T]
    ) -> Iterator[tuple[int, R]]: ...

    def map(self, fn: Callable[[T], R], items: Sequence[T]) -> list[R]: ...

    def close(self) -> None: ...

    def __enter__(self) -> Executor: ...

    def __exit__(self, *exc: object) -> None: ...


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)


class _Ordered:
    """``map`` in terms of ``imap_unordered``."""

    def map(self, fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
        out: list[Any] = [None] * len(items)
        for i, r in self.imap_unordered(fn, items):  # type: ignore[attr-defined]
            out[i] = r
        return out

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()  # type: ignore[attr-defined]


class SerialExecutor(_Ordered):
    name = "serial"

    def __init__(self) -> None:
        self.workers = 1

    def imap_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[tuple[int, R]]:
        for i, item in enumerate(items):
            try:
                yield i, fn(item)
            except Exception as err:
                raise RunFailed(f"run {i} failed: {type(err).__name__}: {err}") from err

    def close(self) -> None:
        pass


class LocalExecutor(_Ordered):
    """A process pool of ``workers`` processes (kept for the executor's lifetime)."""

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or default_workers()
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD)
        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx)

    def imap_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[tuple[int, R]]:
        futures: dict[Future[R], int] = {self._pool.submit(fn, x): i for i, x in enumerate(items)}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    err = f.exception()
                    if err is not None:
                        raise RunFailed(
                            f"run {futures[f]} failed: {type(err).__name__}: {err}"
                        ) from err
                    yield futures[f], f.result()
        finally:
            for f in pending:
                f.cancel()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class RayExecutor(_Ordered):
    """ray tasks (one CPU each). Connects to ``address`` (e.g. "ray://head:10001" or "auto"),
    or starts a local ray with ``workers`` CPUs; reuses a ray already initialised in this
    process. Shuts ray down on close only if it started it."""

    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        ray = import_extra("ray", "the ray executor (or use --executor local)")
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if address is None:  # "local": a new local ray, never a cluster found on the host
                address, kwargs["num_cpus"] = "local", workers or default_workers()
            ray.init(address=address, **kwargs)
        self.workers = int(ray.cluster_resources().get("CPU", workers or 1))
        self._remote: dict[Callable[..., Any], Any] = {}

    def imap_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[tuple[int, R]]:
        ray = self._ray
        remote = self._remote.get(fn)
        if remote is None:
            remote = self._remote[fn] = ray.remote(num_cpus=1, max_retries=0)(fn)
        refs = {remote.remote(x): i for i, x in enumerate(items)}
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=min(16, len(pending)), timeout=0.05)
                for ref in done:
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayTaskError as err:
                        cause = err.cause if err.cause is not None else err
                        raise RunFailed(
                            f"run {refs[ref]} failed: {type(cause).__name__}: {cause}"
                        ) from err
                    yield refs[ref], result
        finally:  # force: a task interrupted mid-import would leave its worker half-loaded
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        if self._started and self._ray.is_initialized():
            self._ray.shutdown()


def make_executor(name: str, workers: int | None = None, address: str | None = None) -> Executor:
    """The executor called ``name`` ("local", "ray" or "serial")."""
    if address is not None and name != "ray":
        raise ValueError("--address is for the ray executor")
    if name == "local":
        return LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(workers, address)
    if name == "serial":
        return SerialExecutor()
    raise ValueError(f"unknown executor {name!r}; choose local, ray or serial")
