"""What a real interface does to a run, recorded: the driver's error frames on the bus's own raw channel and read
on /log, frames that the interface refused (never on the bus) marked on /log, and a valve that keeps its cycle,
counts them and names them in DM1 (SPN 639, FMI 9)."""

import json

import can
from mcap.reader import make_reader

from cranehil.dbc import dm1
from cranehil.dbc.vocabulary import Fmi
from cranehil.firmware_sim.valve_node import ValveNode, ValveSettings
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.rig.recording.recorder import RecorderNode
from cranehil.runtime.can_errors import CAN_ERR_BUSOFF
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.rig.recording.recorded import format_2 as raw_frames_of
from tests.runtime.helpers import CODECS, private_ports

CRANE = load_crane(CRANE_DIR / "hmf680.toml")


class Driver(Node):
    """At 0.2 s the interface's driver reports bus-off (an error frame, linux/can/error.h, coming in from the bus
    like any received frame); at 0.3 s the interface starts refusing every frame (as a full transmit queue does:
    ENOBUFS)."""

    def __init__(self, ports, wire: can.BusABC):
        super().__init__("Driver", CODECS)
        self.bus_ports, self.wire = ports, wire

    def step(self, now):
        if abs(now - 0.2) < 1e-6:
            self.wire.send(can.Message(arbitration_id=CAN_ERR_BUSOFF, is_error_frame=True, data=bytes(8)))
        if abs(now - 0.3) < 1e-6:
            self.bus_ports["machine"].bus.shutdown()   # from now on python-can refuses every send


def test_refused_frames_and_error_frames_are_recorded_counted_and_reported(tmp_path):
    ports = private_ports()
    wire = can.Bus(interface="virtual", channel=ports["machine"].bus.channel_id)   # the other end of the bus
    valve = ValveNode(CRANE.joint("elbow"), ValveSettings(2, 0x82), CODECS)
    out = tmp_path / "trouble.mcap"
    recorder = RecorderNode(CODECS, out, attachments=[], metadata={}, background=False)
    try:
        LocalRunner([valve, Driver(ports, wire), recorder], ports, 0.01).run_in_process(0.6)
    finally:
        wire.shutdown()
        for node in (valve, recorder):
            node.close()
    assert valve.bus_errors["machine"].state == "bus-off"   # heard through the port, as a driver's frame is
    assert valve.tx_failed["machine"] >= 5 and valve.sent["machine"] > 0   # it kept its cycle, refused frames counted
    assert dm1.Dtc(dm1.SPN_NETWORK, Fmi.AbnormalUpdateRate, valve.tx_failed["machine"] + valve.tx_failed["rig"]) \
        in valve.dtcs()
    logs, error_frames = [], []
    with out.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic == "/log":
                logs.append((message.log_time, json.loads(message.data)["message"]))
            elif channel.topic == "/machine/frames":
                error_frames += [fr for fr in raw_frames_of(message.data, "machine", message.log_time)
                                 if fr.is_error_frame]
    assert [fr.arbitration_id for fr in error_frames] == [CAN_ERR_BUSOFF]
    assert any("error frame: bus-off" in text for _, text in logs)
    refused = [(t, text) for t, text in logs if "refused by the interface" in text]
    assert refused and refused[0][0] >= 0.3e9 and refused[0][1].startswith("machine: ")
