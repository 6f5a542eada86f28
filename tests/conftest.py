"""Test-wide fixtures: every bus port a test opened is shut down after it; one Dask cluster for batches."""

import pytest

from tests.runtime.helpers import OPEN


@pytest.fixture(autouse=True)
def _close_ports():
    yield
    while OPEN:
        OPEN.pop().close()


@pytest.fixture(scope="session")
def dask_cluster():
    """One local Dask cluster (two single-threaded worker processes on 127.0.0.1) for the tests that batch runs."""
    from cranehil.tools.batch import dask_client
    with dask_client(workers=2) as client:
        yield client
