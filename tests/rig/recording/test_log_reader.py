"""Reading ahead of the caller: every batch in order, the reader's error raised where the frames are taken, and a
caller that stops early stops the reading."""

import threading
import time

import pytest

from cranehil.rig.recording.log_reader import _read_ahead


def test_every_batch_comes_in_order():
    assert list(_read_ahead(iter(range(1000)), depth=3)) == list(range(1000))


def test_the_readers_error_comes_out_where_the_batches_are_taken():
    def failing():
        yield 1
        raise OSError("read error")

    got = []
    with pytest.raises(OSError, match="read error"):
        for item in _read_ahead(failing()):
            got.append(item)
    assert got == [1]


def test_a_caller_that_stops_early_stops_the_reading():
    produced = []

    def counting():
        for i in range(10_000):
            produced.append(i)
            yield i

    before = set(threading.enumerate())
    batches = _read_ahead(counting(), depth=2)
    assert next(batches) == 0
    batches.close()
    time.sleep(0.5)
    assert len(produced) <= 5   # the one taken, two queued, one waiting to be, and the next read
    assert not set(threading.enumerate()) - before   # and the reader has ended
