"""Replay timing on a fake clock (absolute schedule: one late frame does not shift the rest; speed; loops) and
for real onto a virtual bus, frame for frame, with the log's filters."""

import threading
import time

import can
import pytest

from cranehil.cli import main
from cranehil.rig.recording.log_reader import FrameFilter, LogFrames
from cranehil.tools.replay import replay
from tests.refusal import refused

from .test_export import FIXTURE, SHORT, log  # noqa: F401 - the recorded-run fixture


class FakeClock:
    def __init__(self):
        self.t = 100.0
        self.hiccup_at = None

    def __call__(self):
        self.t += 1e-5   # reading the clock takes a little time, so spinning ends
        return self.t

    def sleep(self, dt):
        self.t += dt
        if self.hiccup_at is not None and self.t >= self.hiccup_at:
            self.t += 0.05   # the process was descheduled once for 50 ms
            self.hiccup_at = None


def frames(times):
    return lambda: [can.Message(timestamp=t, arbitration_id=1, data=b"") for t in times]


def test_the_schedule_is_absolute_so_a_late_frame_does_not_shift_the_rest():
    clock = FakeClock()
    clock.hiccup_at = 100.3
    sent = []
    stats = replay(frames([10.0 + 0.1 * k for k in range(10)]), lambda m: sent.append(clock.t), clock=clock,
                   sleep=clock.sleep)
    lateness = [t - (100.0 + 0.1 * k) for k, t in enumerate(sent)]
    assert stats.frames == 10 and stats.max_lateness_s == pytest.approx(max(lateness), abs=1e-4)
    assert 0.0 < max(lateness) <= 0.05   # the frame the hiccup caught
    assert max(lateness[5:]) < 1e-4   # back on schedule right after the hiccup
    assert stats.lateness_quantile_s(0.5) <= 2e-5 and stats.lateness_quantile_s(1.0) >= stats.max_lateness_s
    assert sent[-1] - 100.0 == pytest.approx(0.9, abs=1e-3)


def test_speed_and_loops():
    clock = FakeClock()
    sent = []
    replay(frames([0.0, 1.0, 2.0]), lambda m: sent.append(round(m.timestamp, 6)), speed=2.0, loops=2,
           clock=clock, sleep=clock.sleep)
    assert sent == pytest.approx([0.0, 0.5, 1.0, 1.01, 1.51, 2.01], abs=1e-3)
    with pytest.raises(ValueError, match="speed 0 must be positive"):
        replay(frames([0.0]), print, speed=0)


def test_the_command_replays_a_recording_onto_a_bus(log, capsys):  # noqa: F811
    rx = can.Bus(interface="virtual", channel="replay-test")
    got = []

    def listen():
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            msg = rx.recv(0.5)
            if msg is None and got:
                return
            if msg is not None:
                got.append(msg)

    t = threading.Thread(target=listen)
    t.start()
    assert main(["replay", str(log), "--to-bus", "virtual:replay-test", "--message", "ShoulderAngle",
                 "--speed", "4"]) == 0
    t.join()
    rx.shutdown()
    out = capsys.readouterr().out
    n = int(out.split(": ")[1].split()[0])
    assert len(got) == n > 20 and {m.arbitration_id & 0x3FFFF00 for m in got} == {got[0].arbitration_id & 0x3FFFF00}
    # a 20 ms cycle at 4x: 5 ms apart on schedule; the schedule is absolute, so however busy the machine the
    # replay is never early: the frames span at least their recorded span over 4 (the timing itself is a benchmark)
    recorded = [m.timestamp for m in LogFrames(log, FrameFilter(messages={"ShoulderAngle"}))]
    assert len(recorded) == n
    assert got[-1].timestamp - got[0].timestamp >= (recorded[-1] - recorded[0]) / 4 - 0.02   # the first may be late


@pytest.mark.parametrize(("options", "named"), [
    (["--loop", "-1"], "argument --loop: must be a whole number, 0 or more, not '-1'"),
    (["--speed", "nan"], "argument --speed: must be a finite number above 0, not 'nan'"),
    (["--speed", "10", "--start", "100"], "--start 100: after the end of"),
])
def test_bad_options_are_refused_before_a_frame_is_sent(capsys, options, named):
    assert named in refused(["replay", str(FIXTURE), "--to-bus", "virtual:replay-refused", *options], capsys)
