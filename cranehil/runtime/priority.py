"""Scheduling priority for real-time cycles, and a lower one for background work.

A cycle that becomes runnable while another process holds the core waits a
scheduler slice (3-12 ms measured here, behind the recording's writer). Where
the process may (root or CAP_SYS_NICE, or an RLIMIT_RTPRIO of at least
`FIFO_PRIORITY`), the thread running the cycles is put under SCHED_FIFO for
the run (`realtime_priority`), so it preempts every ordinary process; children
it starts get the ordinary policy back (SCHED_RESET_ON_FORK). A thread that
already runs under a real-time policy (`chrt`) keeps it. The writer of a
real-time recording lowers its own priority (`background_priority`).
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator

log = logging.getLogger(__name__)

FIFO_PRIORITY = 10   # of 1-99: above ordinary work, below the kernel's own real-time threads (50)
BACKGROUND_NICE = 10
_REALTIME = (getattr(os, "SCHED_FIFO", None), getattr(os, "SCHED_RR", None))


@contextlib.contextmanager
def realtime_priority() -> Iterator[bool]:
    """The calling thread under SCHED_FIFO for the block where allowed (yields whether it runs under a real-time
    policy), its policy as before after."""
    if not hasattr(os, "sched_setscheduler"):
        yield False
        return
    reset_on_fork = getattr(os, "SCHED_RESET_ON_FORK", 0)
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    if policy & ~reset_on_fork in _REALTIME:
        yield True
        return
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO | reset_on_fork, os.sched_param(FIFO_PRIORITY))
    except OSError as exc:
        log.info("real-time cycles at ordinary priority: SCHED_FIFO not allowed (%s)", exc.strerror)
        raised = False
    else:
        raised = True
    try:
        yield raised
    finally:
        if raised:
            os.sched_setscheduler(0, policy, param)


def background_priority() -> None:
    """Lower this process's priority (nice +10): its work can wait where the nodes' cannot."""
    with contextlib.suppress(OSError):
        os.nice(BACKGROUND_NICE)
