"""The SocketCAN tests' session. In the test VM every node process would compile numba's kernels again if none
were cached for the guest's CPU (tests/vcan/warm.py: `make test` caches them on the host for numba's generic
CPU, which the guest uses): the session's first step makes sure they are cached, loading them (or, where the
host did not, compiling them) before the first test. Python runs about 13 times slower in the guest: a Dask
worker process takes longer than Dask's default 30 s to import and connect, so the guest's processes get 3
minutes."""

import os
from pathlib import Path

import pytest

from tests.vcan.vm import IN_GUEST
from tests.vcan.warm import warm

if os.environ.get(IN_GUEST):   # inherited by every process a test starts (cranehil test's Dask workers)
    os.environ.setdefault("DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT", "180s")


@pytest.fixture(scope="session", autouse=True)
def compiled_in_the_guest(tmp_path_factory: pytest.TempPathFactory) -> None:
    if os.environ.get(IN_GUEST):
        warm(Path(tmp_path_factory.mktemp("warm")))
