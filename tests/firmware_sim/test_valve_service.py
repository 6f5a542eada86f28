"""Parameters over the protocol: unlock enforcement, get/set/commit, ranges, persistence, crash safety."""

import json
import os
import signal
import struct
import subprocess
import sys
import time

import can
import pytest

from cranehil.dbc.checksum import message_checksum
from cranehil.dbc.codec import Decoded
from cranehil.dbc.vocabulary import ValveMode
from cranehil.firmware_sim.param_store import ParamStore, ParamStoreError
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from cranehil.tools.service_client import Result
from tests.runtime.helpers import CODECS, private_ports

from .valve_rig import make_valve, run_service

WRITES = [("DampGainExtend", 1e-7), ("JointKp", 2.5), ("CommandTimeout", 0.25), ("DeadbandExtend", 0.2)]


def test_no_write_is_accepted_without_unlock():
    valve = make_valve()
    before = dict(valve.params.values)

    def script(c):
        for name, value in WRITES:
            c.set(name, value)
        c.commit()
        c.restore_defaults()
        c.send_key(0x12345678)  # a guessed key
        c.set("JointKp", 3.0)
        c.get("JointKp")

    results = run_service(valve, script)
    assert [r.status for r in results[:6]] == ["Locked"] * 6
    assert results[6] == Result("send_key", None, "Denied")
    assert results[7].status == "Locked"
    assert results[8] == Result("get", "JointKp", "Ok", pytest.approx(1.0))
    assert valve.params.values == before and valve.params.version == 0


def test_three_wrong_keys_lock_out_even_the_right_one():
    valve = make_valve()
    results = run_service(valve, lambda c: [c.send_key(1), c.send_key(2), c.send_key(3), c.unlock()])
    assert [r.status for r in results] == ["Denied", "Denied", "LockedOut", "LockedOut"]
    assert not valve.service.access.unlocked


def test_unlock_set_commit_get_and_version(tmp_path):
    store = tmp_path / "valve1.json"
    valve = make_valve(store)

    def script(c):
        c.unlock()
        for name, value in WRITES:
            c.set(name, value)
        c.set("ActiveProgram", 1.5)  # in the DBC's range, but not an enumeration value
        c.commit()
        c.get("JointKp")
        c.lock()
        c.set("JointKp", 4.0)

    results = run_service(valve, script)
    assert results[0].status == "Granted"
    assert [r.status for r in results[1:5]] == ["Ok"] * 4
    assert results[5] == Result("set", "ActiveProgram", "OutOfRange", 0.0)
    assert results[6].status == "Ok"
    assert results[7] == Result("get", "JointKp", "Ok", pytest.approx(2.5))
    assert [r.status for r in results[8:]] == ["Locked", "Locked"]
    assert valve.params.version == 1
    assert valve.watchdog.timeout_s == pytest.approx(0.25)  # a set takes effect at once
    values, version = ParamStore(store).load()
    assert version == 1 and values["JointKp"] == pytest.approx(2.5)

    restarted = make_valve(store)  # power cycle: the committed set comes back
    assert restarted.params.version == 1
    assert restarted.params.values["DeadbandExtend"] == pytest.approx(0.2)
    assert restarted.compensator.flow.extend.deadband == pytest.approx(0.2)
    assert not restarted.service.param_fault and restarted.mode == ValveMode.Init


def test_a_set_outside_the_range_from_a_foreign_tool_is_answered_out_of_range():
    valve = make_valve()
    valve.service.access.unlocked = True
    codec = CODECS["machine"]
    spec = codec.message("ParamRequest_1")
    data = bytearray(codec.encode(spec.name, {"Command": 1, "Counter": 5, "ParamId": 14, "JointKp": 1.0}))
    data[2:6] = struct.pack("<f", 1000.0)  # JointKp outside [0, 100], checksum made good again
    data[7] = message_checksum(spec.key, bytes(data), 7)
    listener = Node("ServiceTool", CODECS, 0xF9)
    response = listener.subscribe("machine", "ParamResponse_1")
    ports = private_ports()
    valve.attach(ports)
    listener.attach(ports)
    valve.handle_frame("machine", can.Message(arbitration_id=codec.arbitration_id(spec, 0xF9), data=bytes(data),
                                              is_extended_id=True))
    listener.drain("machine")
    assert response.values["Status"] == 2 and response.values["Counter"] == 5
    assert response.values["JointKp"] == pytest.approx(1.0) == valve.params.values["JointKp"]


def test_uncommitted_sets_are_lost_on_restart_and_defaults_on_first_start(tmp_path):
    store = tmp_path / "v.json"
    valve = make_valve(store)
    run_service(valve, lambda c: [c.unlock(), c.set("JointKp", 7.0)])
    assert valve.params.values["JointKp"] == 7.0
    assert not store.exists()
    assert make_valve(store).params.values["JointKp"] == pytest.approx(1.0)


def test_commit_refuses_a_flow_curve_that_does_not_rise(tmp_path):
    valve = make_valve(tmp_path / "v.json")
    results = run_service(valve, lambda c: [c.unlock(), c.set("FlowCoefExtend1", -0.001), c.commit()])
    assert [r.status for r in results] == ["Granted", "Ok", "CommitFailed"]
    assert valve.params.version == 0 and not (tmp_path / "v.json").exists()


def test_damaged_file_gives_defaults_and_a_parameter_fault(tmp_path):
    store = tmp_path / "v.json"
    ParamStore(store).commit({"JointKp": 3.0}, 4)
    doc = json.loads(store.read_text())
    doc["params"]["JointKp"] = 9.0  # changed behind the CRC
    store.write_text(json.dumps(doc))
    with pytest.raises(ParamStoreError, match="CRC mismatch"):
        ParamStore(store).load()
    valve = make_valve(store)
    assert valve.service.param_fault and valve.params.version == 0
    assert valve.params.values["JointKp"] == pytest.approx(1.0)


def test_full_disk_keeps_the_old_set(tmp_path, monkeypatch):
    store = ParamStore(tmp_path / "v.json")
    store.commit({"JointKp": 3.0}, 1)

    def no_space(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", no_space)
    with pytest.raises(ParamStoreError, match="previous set is kept"):
        store.commit({"JointKp": 5.0}, 2)
    monkeypatch.undo()
    assert store.load() == ({"JointKp": 3.0}, 1)
    assert [p.name for p in tmp_path.iterdir()] == ["v.json"]


CRASH_WRITER = """
import sys
from cranehil.firmware_sim.param_store import ParamStore
store = ParamStore(sys.argv[1])
version = 0
print("ready", flush=True)
while True:
    version += 1
    store.commit({"JointKp": float(version), "Padding": float(version)}, version)
"""


@pytest.mark.slow
def test_killed_mid_commit_leaves_the_old_or_the_new_set(tmp_path):
    path = tmp_path / "v.json"
    ParamStore(path).commit({"JointKp": 0.0, "Padding": 0.0}, 0)
    seen = set()
    for i in range(15):
        proc = subprocess.Popen([sys.executable, "-c", CRASH_WRITER, str(path)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(0.01 + 0.013 * i)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        values, version = ParamStore(path).load()  # never raises: the file is always whole
        assert values["JointKp"] == float(version) == values["Padding"]
        seen.add(version)
    assert len(seen) > 1  # the kills landed at different points of the commit loop


def test_gain_scheduled_damping_is_taken_at_run_time_without_unlock_or_commit():
    valve = make_valve()

    class Scheduler(Node):
        def __init__(self):
            super().__init__("Controller", CODECS, 0x20)
            self.turn = 0
            self.every("machine", "ValveDamping_1", self.gains)

        def gains(self, now):
            self.turn ^= 1
            return {"Direction": self.turn, "DampGain": 2e-8 * (1 + self.turn), "DampTau": 0.2 + 0.1 * self.turn}

    LocalRunner([Scheduler(), valve], private_ports(), 0.01, clock_node=Node("RigClock", CODECS)).run_lockstep(1.0)
    assert valve.damping.retract.gain == pytest.approx(4e-8) and valve.damping.retract.tau_s == pytest.approx(0.3)
    assert valve.damping.extend.gain == pytest.approx(2e-8) and valve.damping.extend.tau_s == pytest.approx(0.2)
    assert valve.params.values["DampGainExtend"] == 0.0 and valve.params.version == 0


def test_a_damping_update_keeps_the_joint_program_running():
    valve = make_valve()
    program = valve.joint_program
    program.position_ref = 0.4
    valve._on_damping(Decoded("ValveDamping_1", {"Direction": 0, "DampGain": 1e-8, "DampTau": 0.1}, 0x20, None), 0.0)
    assert valve.joint_program is program and program.position_ref == 0.4
    assert valve.damping.extend.gain == pytest.approx(1e-8)


def test_a_commit_whose_folder_fsync_fails_after_the_rename_is_committed_and_says_so(tmp_path, monkeypatch, caplog):
    """The new file is in place once renamed: answering CommitFailed then would be a lie (the next start loads
    it). A folder fsync that fails (no real disk fails here on demand: os.fsync is made to fail on folders only)
    is logged as a durability doubt."""
    import os
    import stat

    real_fsync = os.fsync

    def folder_fails(fd):
        if stat.S_ISDIR(os.fstat(fd).st_mode):
            raise OSError(5, "Input/output error")
        return real_fsync(fd)

    store = tmp_path / "v.json"
    valve = make_valve(store)
    monkeypatch.setattr(os, "fsync", folder_fails)
    results = run_service(valve, lambda c: [c.unlock(), c.set("JointKp", 3.0), c.commit()])
    assert [r.status for r in results] == ["Granted", "Ok", "Ok"]
    assert "committed, but the folder's fsync failed" in caplog.text
    monkeypatch.setattr(os, "fsync", real_fsync)
    assert make_valve(store).params.values["JointKp"] == 3.0   # what the next start loads


def test_only_the_tool_that_unlocked_the_valve_may_command_it_besides_the_controller(tmp_path):
    """A stranger's wrong key after the service tool's unlock does not make it a commander (nor take the right
    from the tool); the tool's lock ends its right."""
    from cranehil.dbc.codec import Decoded
    from cranehil.dbc.vocabulary import UnlockStep

    valve = make_valve(tmp_path / "v.json")
    assert [r.status for r in run_service(valve, lambda c: [c.unlock()])] == ["Granted"]
    commanders = valve.subscription("machine", "AuxValveCommand_1").sources
    assert commanders == {0x20, 0xF9}
    for step in (UnlockStep.RequestSeed, UnlockStep.SendKey):
        request = Decoded("ServiceUnlockRequest_1", {"Step": step, "Key": 1, "Counter": 3}, 0x99, 0x81)
        valve.service.on_unlock(request, 9.0)
    assert valve.subscription("machine", "AuxValveCommand_1").sources == {0x20, 0xF9}
    run_service(valve, lambda c: [c.lock()])
    assert valve.subscription("machine", "AuxValveCommand_1").sources == {0x20}
