"""Batches of independent runs on Dask: the one engine under every command that runs many.

`batch(fn, items)` submits `fn(item)` for every item to a Dask cluster (a
LocalCluster of single-threaded worker processes on this machine, listening on
127.0.0.1 only, or a running scheduler by address, whose workers have the
project installed) and gives back one `Outcome` per item, in the items' order.
A run that raises, or whose worker dies, is an outcome with its error, not a
dead batch; Ctrl-C cancels what has not finished and `BatchInterrupted` carries
the outcomes finished so far. Dask's scheduler, queue and retries do the rest.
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
from distributed import Client, LocalCluster, as_completed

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


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Client]:
    """A client of a running scheduler at `scheduler`, or of a LocalCluster of `workers` processes (default:
    one per core) that lives as long as the context."""
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachable(f"--scheduler {scheduler}: no Dask scheduler answers ({exc})") from exc
        with client:
            yield client
        return
    logging.getLogger("distributed").setLevel(logging.getLogger().getEffectiveLevel())   # as quiet as the command
    with dask.config.set(WORKER_CONFIG), \
            LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                         host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR,
                         scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster, \
            Client(cluster) as client:
        yield client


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
    """`fn(item)` for every item on the cluster (or on `client`'s); `progress` is called as each one finishes."""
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
        client.cancel(futures)
        raise BatchInterrupted([done[i] for i in sorted(done)]) from None
    return [done[i] for i in range(len(items))]


def _outcome(future, index: int) -> Outcome:
    if future.status == "finished":
        return future.result()
    exc = future.exception()   # the worker died (KilledWorker) or the task could not be run at all
    return Outcome(index, error=f"{type(exc).__name__}: {exc}")
