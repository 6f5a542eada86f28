"""The bus monitor on frames from the rig's own nodes: cycle times against the DBC, staleness, load, faults."""

import can
import pytest

from cranehil.cli import main
from cranehil.dbc import dm1, transport
from cranehil.dbc.busload import frame_bits
from cranehil.dbc.codec import machine_codec
from cranehil.dbc.vocabulary import Fmi
from cranehil.tools.bus_monitor import BusMonitor
from tests.refusal import refused

CODEC = machine_codec()


def frame(name, values, t, source=None):
    spec = CODEC.message(name)
    data = CODEC.encode(name, values)
    return can.Message(timestamp=t, arbitration_id=CODEC.arbitration_id(spec, source), data=data,
                       is_extended_id=spec.is_extended)


def angle(t):
    return frame("ShoulderAngle", {"ShoulderAngle": 0.5, "SensorStatus": 0, "Counter": round(t * 50) % 16}, t,
                 CODEC.node_addresses["ShoulderSensor"])


def test_cycle_time_staleness_and_load():
    mon = BusMonitor(CODEC)
    cycle = CODEC.message("ShoulderAngle").cycle_time_s
    for k in range(100):
        mon.feed(angle(k * cycle))
    stats = mon.messages["ShoulderAngle"]
    assert stats.sender == "ShoulderSensor" and stats.count == 100
    assert stats.period_s == pytest.approx(cycle) and stats.cycle_s == pytest.approx(cycle)
    assert stats.values["ShoulderAngle"] == pytest.approx(0.5, abs=1e-3)
    bits = frame_bits(CODEC.message("ShoulderAngle").length, True)
    assert mon.load == pytest.approx(bits / cycle / 250000, rel=0.03)
    last = 99 * cycle
    assert not stats.stale(last + 2.9 * cycle) and stats.stale(last + 3.1 * cycle)
    mon.feed(frame("ControllerStatus", {"Mode": 5, "ActiveStrategy": 0, "FlowSharingFactor": 1.0,
                                        "DeflectionEstimate": 0.0, "NaturalFrequency": 1.0, "FaultSensorStale": 1,
                                        "FaultSensorImplausible": 0, "FaultValve": 0, "FaultOperatorLost": 0,
                                        "FaultHydraulic": 0, "FlowLimited": 0, "Counter": 0}, last + 0.2, 0x20))
    faults = mon.faults()
    assert "ShoulderSensor: ShoulderAngle stale (0.20 s old)" in faults
    assert "Controller: ControllerStatus.FaultSensorStale" in faults
    screen = mon.render()
    assert "[ShoulderSensor]" in screen and "STALE" in screen and "load" in screen


def test_dm1_codes_come_and_go_and_bad_frames_are_counted():
    mon = BusMonitor(CODEC)
    mon.feed(frame("DM1", dm1.dm1_values([dm1.Dtc(dm1.SPN_VALVE, Fmi.ConditionExists, 2)], amber=True), 0.0, 0x20))
    assert any("DM1 SPN 520198 FMI 31 (x2)" in f for f in mon.faults())
    mon.feed(frame("DM1", dm1.dm1_values([]), 1.0, 0x20))
    assert not any("DM1" in f for f in mon.faults())
    mon.feed(can.Message(timestamp=1.1, arbitration_id=0x123, data=b"\x00", is_extended_id=False))
    short = angle(1.2)
    short.data, short.dlc = short.data[:2], 2
    mon.feed(short)
    assert mon.unknown == 1 and mon.malformed == 1 and "1 malformed frames" in mon.faults()


def test_the_command_prints_a_last_screen(capsys):
    assert main(["monitor", "--bus", "virtual:monitor-test", "--duration", "0.2"]) == 0
    assert "machine bus: load   0.0 %" in capsys.readouterr().out


@pytest.mark.parametrize("option", ["--duration", "--refresh"])
@pytest.mark.parametrize("value", ["-1", "0", "nan"])
def test_a_duration_or_refresh_that_shows_nothing_is_refused(capsys, option, value):
    bounded = ["--duration", "0.2"] if option == "--refresh" else []   # (were it taken, the run still ends)
    err = refused(["monitor", "--bus", "virtual:monitor-refused", *bounded, option, value], capsys)
    assert f"argument {option}: must be a finite number above 0, not '{value}'" in err


def bam(dtcs, source, t0, packets=None):
    """A DM1 of `dtcs` from `source` by BAM, as frames from t0, 50 ms apart (the first `packets` of them)."""
    message = dm1.payload(dtcs, dm1.dm1_values(dtcs, amber=True))
    out = [frame("TP_CM", transport.bam_values(dm1.PGN_DM1, message), t0, source)]
    out += [frame("TP_DT", transport.dt_values(i, data), t0 + 0.05 * i, source)
            for i, data in enumerate(transport.packets(message), 1)]
    return out[:packets]


def test_every_dtc_of_a_dm1_by_bam_is_shown_and_a_broken_transfer_is_counted():
    mon = BusMonitor(CODEC)
    two = [dm1.Dtc(dm1.SPN_COMMAND_TIMEOUT, Fmi.AbnormalUpdateRate, 3), dm1.Dtc(dm1.SPN_SENSOR, Fmi.Erratic, 1)]
    for msg in bam(two, 0x82, 1.0) + bam(two, 0x83, 1.0, packets=2):   # valve 3's transfer stops after a packet
        mon.feed(msg)
    faults = mon.faults()
    assert "Valve2: DM1 SPN 520192 FMI 9 (x3)" in faults and "Valve2: DM1 SPN 520195 FMI 2 (x1)" in faults
    assert not any(f.startswith("Valve3: DM1") for f in faults)
    mon.feed(frame("TP_CM", transport.bam_values(dm1.PGN_DM1, bytes(20)), 1.3, 0x83))   # announced anew
    assert "1 multi-packet transfers broken or aborted" in mon.faults()


def test_the_interfaces_state_from_the_drivers_error_frames_is_shown_and_is_no_traffic():
    mon = BusMonitor(CODEC)
    passive = can.Message(timestamp=1.0, arbitration_id=0x004 | 0x200, is_error_frame=True,
                          data=bytes((0, 0x20, 0, 0, 0, 0, 130, 0)))   # controller problem: tx error-passive
    mon.feed(passive)
    mon.feed(can.Message(timestamp=1.5, arbitration_id=0x040, is_error_frame=True, data=bytes(8)))   # bus-off
    assert "interface bus-off: bus-off (2 error frames)" in mon.faults()
    assert mon.messages == {} and mon.unknown == 0 and mon.load == 0.0
