"""Seed and key: a key is good for its seed once, three wrong keys lock out for the lockout time, and the
lockout ends when that time has passed (not before)."""

import numpy as np

from cranehil.dbc.security import service_key
from cranehil.dbc.vocabulary import UnlockResult
from cranehil.firmware_sim.service_access import ServiceAccess


def test_the_lockout_lasts_its_time_and_then_a_right_key_unlocks():
    access = ServiceAccess(np.random.default_rng(1), max_attempts=3, lockout_s=10.0)
    for _ in range(2):
        access.request_seed(0.0)
        assert access.send_key(1, 0.0) == UnlockResult.Denied
    access.request_seed(0.0)
    assert access.send_key(1, 1.0) == UnlockResult.LockedOut     # the third wrong key, at t = 1 s
    assert access.request_seed(10.9)[0] == UnlockResult.LockedOut  # still within 10 s of it
    result, seed = access.request_seed(11.0)
    assert result == UnlockResult.Seed and not access.unlocked
    assert access.send_key(service_key(seed), 11.0) == UnlockResult.Granted and access.unlocked


def test_a_seed_is_good_for_one_key_only():
    access = ServiceAccess(np.random.default_rng(2))
    _, seed = access.request_seed(0.0)
    assert access.send_key(service_key(seed) ^ 1, 0.0) == UnlockResult.Denied
    assert access.send_key(service_key(seed), 0.0) == UnlockResult.Denied   # that seed is spent
