"""Scheduling priority for real-time cycles, and a lower one for background work.

A 10 ms cycle that becomes runnable while another process holds the core
waits a scheduler slice, 3-12 ms measured on this two-core machine with the
recorder's writer busy. Where the process may (root, CAP_SYS_NICE or an
RLIMIT_RTPRIO above zero, as on a rig's real-time kernel), the thread running
the cycles is put under the SCHED_FIFO policy for the run (`realtime_priority`),
so it preempts every ordinary process; the kernel's real-time throttling (5 %
of each second left to the others) keeps a runaway loop from freezing the
machine. Elsewhere it runs at its ordinary priority, and says so once.
Background processes (the recording's writer) lower their own priority
(`background_priority`), so that in a contest for a core the cycles win.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator

log = logging.getLogger(__name__)

FIFO_PRIORITY = 10   # of 1-99: above ordinary work, below the kernel's own real-time threads (50)
BACKGROUND_NICE = 10


@contextlib.contextmanager
def realtime_priority() -> Iterator[bool]:
    """The calling thread under SCHED_FIFO for the block where allowed (yields whether it is), as before after."""
    if not hasattr(os, "sched_setscheduler"):
        yield False
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
    except OSError as exc:
        log.info("real time at ordinary priority: SCHED_FIFO not allowed (%s)", exc.strerror)
        yield False
        return
    try:
        yield True
    finally:
        os.sched_setscheduler(0, policy, param)


def background_priority() -> None:
    """Lower this process's priority (nice +10): its work can wait where the nodes' cannot."""
    with contextlib.suppress(OSError):
        os.nice(BACKGROUND_NICE)
