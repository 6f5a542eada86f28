"""DM1 on the bus as J1939-73 and J1939-21 ask: a single frame with none or one active DTC, a BAM transfer with
more (announced at once when the DTCs change, its packets 50 to 200 ms apart, one transfer at a time), and every
node's DTCs received whole by `listen_dm1`, timed by the frames a listener saw."""

import itertools

import pytest

from cranehil.dbc import dm1
from cranehil.dbc.vocabulary import TpControl
from cranehil.runtime.diagnostics import Dm1Reporter, listen_dm1
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import CODECS, private_ports

FAULTS = [dm1.Dtc(dm1.SPN_COMMAND_TIMEOUT, 9), dm1.Dtc(dm1.SPN_SENSOR, 4), dm1.Dtc(dm1.SPN_PARAMETERS, 13)]


class Reporter(Node):
    """Has `script[t]` active from time t (s) on."""

    def __init__(self, script: dict[float, list[dm1.Dtc]]):
        super().__init__("Valve1", CODECS, 0x81)
        self.script = script
        self.diagnostics = Dm1Reporter(self, self.active)

    def active(self) -> list[dm1.Dtc]:
        return next((dtcs for t, dtcs in sorted(self.script.items(), reverse=True) if self.now + 1e-9 >= t), [])

    def step(self, now: float) -> None:
        self.diagnostics.update()


class Listener(Node):
    def __init__(self):
        super().__init__("ServiceTool", CODECS, 0xF9)
        self.frames: list[tuple[float, str, dict]] = []
        self.received: list[tuple[float, int, list[dm1.Dtc]]] = []
        listen_dm1(self, lambda source, dtcs, now: self.received.append((now, source, dtcs)))

    def handle_frame(self, bus, msg):
        decoded = CODECS[bus].decode_message(msg)
        self.frames.append((round(msg.timestamp, 6), decoded.name, decoded.values))
        super().handle_frame(bus, msg)


def run(script: dict[float, list[dm1.Dtc]], seconds: float = 2.5) -> Listener:
    listener = Listener()
    LocalRunner([Reporter(script), listener], private_ports(), 0.01).run_in_process(seconds)
    return listener


def test_none_or_one_dtc_is_a_single_frame_once_a_second_and_at_once_on_a_change():
    seen = run({0.0: [], 0.53: FAULTS[:1]}).frames
    assert {name for _, name, _ in seen} == {"DM1"}
    assert [t for t, _, _ in seen] == [0.0, 0.53, 1.0, 2.0]
    assert dm1.dtc_of(seen[1][2]) == FAULTS[0] and dm1.dtc_of(seen[0][2]) is None


def test_more_dtcs_go_by_bam_with_packets_50_to_200_ms_apart():
    listener = run({0.0: [], 0.53: FAULTS})
    tp = [(t, name, v) for t, name, v in listener.frames if name != "DM1"]
    (t_cm, _, cm), *packets = tp[:3]
    assert t_cm == 0.53 and cm["ControlByte"] == TpControl.BAM and cm["TransferredPgn"] == 0xFECA
    assert cm["BamMessageSize"] == 2 + 4 * 3 and cm["BamPackets"] == 2
    assert [v["SequenceNumber"] for _, _, v in packets] == [1, 2]
    times = [t_cm] + [t for t, _, _ in packets]
    gaps = [b - a for a, b in itertools.pairwise(times)]
    assert all(0.05 - 1e-9 <= g <= 0.2 for g in gaps)
    # the message whole, as sent: lamps, then the three DTCs; and again every second, never two at once
    first = next(r for r in listener.received if r[2])
    assert first[0] == pytest.approx(packets[-1][0] + 0.01)   # heard a tick after it was sent
    assert first[1] == 0x81 and first[2] == [dm1.Dtc(d.spn, d.fmi, 1) for d in FAULTS]
    announcements = [t for t, name, v in tp if name == "TP_CM"]
    assert announcements == [0.53, 1.0, 2.0]
    assert not any(name == "DM1" for t, name, _ in listener.frames if t > 0.5)


def test_a_change_during_a_transfer_goes_out_once_it_has_finished():
    listener = run({0.0: FAULTS, 0.07: FAULTS[:1]}, seconds=0.5)
    names = [(t, name) for t, name, _ in listener.frames]
    assert names[:3] == [(0.0, "TP_CM"), (0.05, "TP_DT"), (0.1, "TP_DT")]
    assert names[3] == (0.11, "DM1") and dm1.dtc_of(listener.frames[3][2]) == FAULTS[0]
    assert [len(dtcs) for _, _, dtcs in listener.received] == [3, 1]
