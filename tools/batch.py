"""Batches of independent runs on Dask: the one engine under every command that runs many.

`batch(fn, items)` submits `fn(item)` for every item to a Dask cluster (a
LocalCluster of single-threaded worker processes on this machine, listening on
127.0.0.1 only, or a running scheduler by address, whose workers have the
project installed) and gives back one `Outcome` per item, in the items' order.
A run that raises, or whose worker dies, is an outcome with its error, not a
dead batch; Ctrl-C cancels what has not finished and `BatchInterrupted` carries
the outcomes finished so far. Dask's scheduler, queue and retries do the rest.
Users: `cranehil sweep`, `energy`, `identify`, `test` (the fault suite's cases) and `fit` (its
impulse tests).
"""

from __future__ import annotations

import logging
import os
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import dask
from distributed import Client, Future, LocalCluster, as_completed

# The workers' statistical profiler samples the running task's stack every 10 ms, which takes the GIL from a run
# (~10 % of its time): off for the local cluster (an external cluster's workers are configured by its owner).
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


@dataclass
class Outcome:
    index: int
    value: Any = None
    error: str | None = None   # the exception's type and message (and where it was raised)


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C during a batch: `outcomes` holds the runs that had finished."""

    def __init__(self, outcomes: list[Outcome]):
        super().__init__()
        self.outcomes = outcomes


class SchedulerUnreachable(OSError):
    """The scheduler address given does not answer."""


class BatchFailed(RuntimeError):
    """Runs of a batch that must all succeed (a table of them) raised."""


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Client]:
    """A client of a running scheduler at `scheduler`, or of a LocalCluster of `workers` processes (default:
    one per core) that lives as long as the context."""
    if workers is not None and workers < 1:
        raise ValueError(f"--workers {workers}: must be at least 1")
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachable(f"--scheduler {scheduler}: no Dask scheduler answers ({exc})") from exc
        with client:
            yield client
        return
    quiet = logging.getLogger("distributed")
    level = quiet.level
    quiet.setLevel(logging.getLogger().getEffectiveLevel())   # as quiet as the command
    try:
        # no dashboard, and the scheduler's HTTP server on a free loopback port, not on 8787
        with dask.config.set(WORKER_CONFIG), \
                LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                             host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR,
                             scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster, \
                Client(cluster) as client:
            yield client
    finally:
        quiet.setLevel(level)


def _guarded(fn: Callable[[Any], Any], index: int, item: Any) -> Outcome:
    """Run one item on a worker; an exception becomes the outcome's error."""
    try:
        return Outcome(index, fn(item))
    except Exception as exc:   # a run that fails is a result of the batch, not the end of it
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return Outcome(index, error=f"{type(exc).__name__}: {exc} ({os.path.basename(where.filename)}:"
                                    f"{where.lineno})")


def batch(fn: Callable[[Any], Any], items: Sequence[Any], *, workers: int | None = None,
          scheduler: str | None = None, progress: Callable[[Outcome], None] | None = None,
          client: Client | None = None) -> list[Outcome]:
    """`fn(item)` for every item on the cluster (or on `client`'s); `progress` is called as each one finishes.
    Whatever ends the batch early (Ctrl-C, a progress callback that raises) cancels the runs not finished."""
    if client is None:
        with dask_client(workers, scheduler) as own:
            return batch(fn, items, progress=progress, client=own)
    futures = [client.submit(_guarded, fn, i, item, pure=False) for i, item in enumerate(items)]
    index = {future.key: i for i, future in enumerate(futures)}
    done: dict[int, Outcome] = {}
    try:
        for future in as_completed(futures):
            outcome = _outcome(future, index[future.key])
            done[outcome.index] = outcome
            if progress:
                progress(outcome)
    except KeyboardInterrupt:
        raise BatchInterrupted([done[i] for i in sorted(done)]) from None
    finally:
        client.cancel([f for f in futures if not f.done()])
    return [done[i] for i in range(len(items))]


def values(outcomes: list[Outcome], name: Callable[[int], str]) -> list[Any]:
    """The outcomes' values, for a batch whose every run must succeed; `name(index)` says which run failed."""
    failed = [o for o in outcomes if o.error is not None]
    if failed:
        raise BatchFailed(f"{len(failed)} of {len(outcomes)} runs failed; {name(failed[0].index)}: "
                          f"{failed[0].error}")
    return [o.value for o in outcomes]


def _outcome(future: Future, index: int) -> Outcome:
    if future.status == "finished":
        return future.result()
    exc = future.exception() if future.status == "error" else None   # the worker died, or it could not run
    return Outcome(index, error=f"{type(exc).__name__}: {exc}" if exc else f"not run ({future.status})")
