"""Real-time cycles run under SCHED_FIFO where the process may, and at ordinary priority otherwise; background
work runs niced."""

import os
import subprocess
import sys

import pytest

from cranehil.runtime.priority import BACKGROUND_NICE, realtime_priority

ROOT = os.geteuid() == 0


@pytest.mark.skipif(not ROOT, reason="SCHED_FIFO needs root or CAP_SYS_NICE (CI runs as root)")
def test_the_cycles_run_first_in_first_out_and_the_policy_is_restored_after():
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
    with realtime_priority() as raised:
        assert raised and os.sched_getscheduler(0) == os.SCHED_FIFO
    assert os.sched_getscheduler(0) == os.SCHED_OTHER


def _without_sys_nice(code: str) -> subprocess.CompletedProcess:
    """`code` in a Python whose process lacks CAP_SYS_NICE (util-linux's setpriv drops it from the bounding
    set, so even root's exec gets none; RLIMIT_RTPRIO is 0)."""
    return subprocess.run(["setpriv", "--bounding-set", "-sys_nice", sys.executable, "-c", code],
                          capture_output=True, text=True, timeout=60, check=False)


@pytest.mark.skipif(not ROOT, reason="drops root's CAP_SYS_NICE to check the refusal (CI runs as root)")
def test_without_the_right_the_cycles_run_at_ordinary_priority():
    done = _without_sys_nice("import logging, os\nlogging.basicConfig(level=logging.INFO)\n"
                      "from cranehil.runtime.priority import realtime_priority\n"
                      "with realtime_priority() as raised:\n    print(raised, os.sched_getscheduler(0))")
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", str(os.SCHED_OTHER)]
    assert "SCHED_FIFO not allowed" in done.stderr


def test_background_work_is_niced():
    code = ("import os\nfrom cranehil.runtime.priority import background_priority\n"
            "before = os.nice(0)\nbackground_priority()\nprint(os.nice(0) - before)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert int(done.stdout) == BACKGROUND_NICE
