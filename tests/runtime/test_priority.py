"""Real-time cycles run under SCHED_FIFO where the process may, and at ordinary priority otherwise; background
work runs niced."""

import os
import shutil

import pytest

from cranehil.runtime.priority import BACKGROUND_NICE, realtime_priority
from tests.runtime.helpers import needs_fifo, python_c

RESET = getattr(os, "SCHED_RESET_ON_FORK", 0)
POLICY = f"print(os.sched_getscheduler(0) & ~{RESET})"


@needs_fifo
def test_the_cycles_run_first_in_first_out_their_children_not_and_the_policy_is_restored_after():
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
    with realtime_priority() as raised:
        assert raised and os.sched_getscheduler(0) & ~RESET == os.SCHED_FIFO
        assert python_c(POLICY).stdout.split() == [str(os.SCHED_OTHER)]   # a child starts ordinary
    assert os.sched_getscheduler(0) == os.SCHED_OTHER


@needs_fifo
def test_a_thread_already_real_time_keeps_its_priority():
    done = python_c("from cranehil.runtime.priority import realtime_priority\n"
                    "with realtime_priority() as raised:\n    print(raised, os.sched_getparam(0).sched_priority)",
                    "chrt", "-f", "30")
    assert done.stdout.split() == ["True", "30"], done.stderr


@pytest.mark.skipif(shutil.which("setpriv") is None, reason="util-linux's setpriv is not installed")
def test_without_the_right_the_cycles_run_at_ordinary_priority():
    """In a Python whose process lacks CAP_SYS_NICE (setpriv drops it from the bounding set, so even root's exec
    gets none; RLIMIT_RTPRIO is 0)."""
    done = python_c("import logging\nlogging.basicConfig(level=logging.INFO)\n"
                    "from cranehil.runtime.priority import realtime_priority\n"
                    "with realtime_priority() as raised:\n    print(raised)\n" + POLICY,
                    "setpriv", "--bounding-set", "-sys_nice")
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", str(os.SCHED_OTHER)]
    assert "SCHED_FIFO not allowed" in done.stderr and "Traceback" not in done.stderr


def test_background_work_is_niced():
    done = python_c("from cranehil.runtime.priority import background_priority\n"
                    "before = os.nice(0)\nbackground_priority()\nprint(os.nice(0) - before, before)")
    change, before = map(int, done.stdout.split())
    assert change == min(BACKGROUND_NICE, 19 - before)
