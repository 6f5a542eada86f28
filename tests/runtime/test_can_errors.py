"""SocketCAN error frames read as linux/can/error.h lays them out: the controller's state and what went wrong."""

from cranehil.runtime.can_errors import classify


def test_the_states_a_driver_reports():
    assert classify(0x040, bytes(8)).state == "bus-off"
    assert classify(0x100, bytes(8)).state == "error-active"   # restarted after bus-off
    passive = classify(0x004, bytes((0, 0x20, 0, 0, 0, 0, 0, 0)))   # controller problem: tx error-passive
    assert passive.state == "error-passive" and passive.what == ("controller problem",)
    warning = classify(0x004, bytes((0, 0x08, 0, 0, 0, 0, 0, 0)))
    assert warning.state == "error-warning"
    assert classify(0x004, bytes((0, 0x40, 0, 0, 0, 0, 0, 0))).state == "error-active"


def test_what_went_wrong_and_the_error_counters():
    frame = classify(0x020 | 0x004 | 0x200, bytes((0, 0x20, 0, 0, 0, 0, 136, 0)))   # no ack, passive, counters
    assert frame.what == ("controller problem", "no acknowledgement") and frame.state == "error-passive"
    assert (frame.tx_errors, frame.rx_errors) == (136, 0)
    assert frame.describe() == "error-passive: controller problem, no acknowledgement (tx 136, rx 0 errors)"
    assert classify(0x020, bytes(8)).tx_errors is None and classify(0x020, bytes(8)).state is None
