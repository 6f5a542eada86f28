"""Command time-out: trip after the time-out, release only on a fresh valid sequence."""

from cranehil.firmware_sim.command_watchdog import CommandWatchdog


def test_idle_until_a_valid_sequence_then_trips_and_recovers():
    w = CommandWatchdog(0.1, recovery_frames=2)
    assert not w.update(0.0) and not w.tripped
    w.valid(0.0)
    assert not w.update(0.0)
    w.valid(0.02)
    assert w.update(0.02)
    assert w.update(0.12)  # exactly the time-out: still fine
    assert not w.update(0.13) and w.tripped and w.trips == 1
    w.valid(0.2)
    assert not w.update(0.2)  # one frame is not a sequence
    w.invalid()
    w.valid(0.22)
    assert not w.update(0.22)  # the invalid frame broke the sequence
    w.valid(0.24)
    assert w.update(0.24) and not w.tripped
