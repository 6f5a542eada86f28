"""A crane controller that cranehil did not write: the reference outside node, made from `dbc/INTERFACE.md`.

Copy it to start your own. It uses python-can and cantools and nothing of
cranehil, and drives the crane in joint space, as a conventional crane's
levers do:

- claims the controller's address (0x20) with its own NAME at start-up, answers
  a request for the address claim, and goes silent (cannot claim, from 254) if
  a node with a lower NAME claims 0x20;
- each operator lever drives its joint's valve by Auxiliary Valve Commands
  (flow % of the lever, ramped 0 → 100 % in RAMP_S), with the rolling counter
  and the CRC-8 SAE J1850 checksum; the operator's frames are taken only with a
  good checksum, and only from the operator's address;
- the dead-man released, or the operator's frames lost (older than three of
  their cycles), ramp every valve to blocked (ControllerStatus: Stopping; a
  lost operator also raises DM1 SPN 520197 FMI 9); a joint whose angle sensor
  is lost is blocked (FaultSensorStale);
- it does NOT watch the valves (a lost or faulted valve goes unnoticed), check
  the sensors' plausibility, the hoses or the bus: the rig's fault suite tells
  what it does not handle.

Runs on the wall clock (10 ms cycle), or with `--lockstep` under the rig's
clock (the Tick / TickAck exchange on the rig bus), where a run is
deterministic and as fast as the rig goes:

    python tools/reference_controller.py --bus socketcan:vcan0 --rig-bus socketcan:vcan1 --lockstep
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import deque
from pathlib import Path

import can
import cantools

DBC_DIR = Path(__file__).resolve().parent.parent / "dbc"
TICK_MS = 10                 # the rig's cycle and lockstep tick
ADDRESS = 0x20               # the controller's source address
NULL_ADDRESS = 0xFE          # cannot claim
NAME = {"IdentityNumber": 4242, "ManufacturerCode": 1234, "EcuInstance": 0, "FunctionInstance": 0, "Function": 130,
        "Reserved": 0, "VehicleSystem": 0, "VehicleSystemInstance": 0, "IndustryGroup": 0,
        "ArbitraryAddressCapable": 0}
PGN_ADDRESS_CLAIMED = 0xEE00
PGN_REQUEST = 0xEA00
GLOBAL = 0xFF
SENSOR_GRACE_MS = 1000       # sensors never heard from in the first second are still starting: no fault
RAMP_S = 0.5                 # a lever's full stroke reaches the valve in this time
STALE_CYCLES = 3             # an input is lost once older than this many of its cycles
SPN_OPERATOR_INPUT, FMI_ABNORMAL_UPDATE_RATE = 520197, 9
JOINTS = {"slew": ("SlewLever", "SlewAngle", 0), "shoulder": ("ShoulderLever", "ShoulderAngle", 1),
          "elbow": ("ElbowLever", "ElbowAngle", 2), "extension": ("ExtensionLever", "ExtensionLength", 3)}
STOP_TICK = 0xFFFFFFFF


def crc8_j1850(data: bytes) -> int:
    """CRC-8 SAE J1850: polynomial 0x1D, initial 0xFF, final XOR 0xFF."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def pgn_of(frame_id: int) -> int:
    """The J1939 PGN of a 29-bit identifier (PDU1: without the destination)."""
    pgn = (frame_id >> 8) & 0x3FFFF
    return pgn & 0x3FF00 if (pgn >> 8) & 0xFF < 240 else pgn


class Machine:
    """The machine bus's DBC: encoding with counter and checksum, checking the checksum of what arrives."""

    def __init__(self, path: Path):
        self.db = cantools.database.load_file(path)
        self.addresses = {n.dbc.attributes["NmStationAddress"].value for n in self.db.nodes
                          if "NmStationAddress" in n.dbc.attributes}
        self.by_pgn = {pgn_of(m.frame_id): m for m in self.db.messages}   # one per PGN (the last of a name's kin)
        self.counters: dict[str, int] = {}

    def encode(self, name: str, values: dict, source: int = ADDRESS) -> can.Message:
        msg = self.db.get_message_by_name(name)
        values = {s.name: 0 for s in msg.signals} | values
        if "Counter" in values:
            self.counters[name] = values["Counter"] = (self.counters.get(name, -1) + 1) & 0xF
        data = bytearray(msg.encode(values))
        if "Checksum" in values:
            at = msg.get_signal_by_name("Checksum").start // 8
            data[at] = crc8_j1850(pgn_of(msg.frame_id).to_bytes(3, "little") + data[:at] + data[at + 1:])
        return can.Message(arbitration_id=(msg.frame_id & ~0xFF) | source, data=bytes(data), is_extended_id=True)

    def decode(self, frame: can.Message) -> tuple[str, dict] | None:
        """The message's name and values; None for a frame not in the DBC or with a bad checksum."""
        msg = self.by_pgn.get(pgn_of(frame.arbitration_id)) if frame.is_extended_id else None
        if msg is None or len(frame.data) < msg.length:
            return None
        data = bytes(frame.data)
        if any(s.name == "Checksum" for s in msg.signals):
            at = msg.get_signal_by_name("Checksum").start // 8
            if data[at] != crc8_j1850(pgn_of(frame.arbitration_id).to_bytes(3, "little") + data[:at] + data[at + 1:]):
                return None
        return msg.name, msg.decode(data, decode_choices=False)

    def is_own(self, frame: can.Message) -> bool:
        """A DBC message from a DBC node: what lockstep counts."""
        return (frame.is_extended_id and not frame.is_error_frame and pgn_of(frame.arbitration_id) in self.by_pgn
                and frame.arbitration_id & 0xFF in self.addresses)

    def choice(self, message: str, signal: str, label: str) -> int:
        choices = self.db.get_message_by_name(message).get_signal_by_name(signal).choices
        return next(int(value) for value, text in choices.items() if str(text) == label)

    def cycle_ms(self, name: str) -> int:
        return self.db.get_message_by_name(name).cycle_time


class ReferenceController:
    """The controller's behaviour over time `now_ms`: `receive` each machine-bus frame, `tick` every 10 ms."""

    def __init__(self, machine: Machine):
        self.m = machine
        self.heard: dict[str, tuple[int, dict]] = {}   # message name → (time ms, values)
        self.flow = dict.fromkeys(JOINTS, 0.0)          # commanded fraction of rated flow, -1..1
        self.silent = False                              # lost the address claim
        self.mode = "Off"
        self.start_ms: int | None = None
        self.operator = machine.db.get_node_by_name("Operator").dbc.attributes["NmStationAddress"].value

    def receive(self, frame: can.Message, now_ms: int) -> list[can.Message]:
        """Take one machine-bus frame; the frames to answer it with."""
        if not frame.is_extended_id or frame.is_error_frame:
            return []
        pgn, source = pgn_of(frame.arbitration_id), frame.arbitration_id & 0xFF
        if pgn == PGN_ADDRESS_CLAIMED:   # whoever claims: a claim of 0x20 is contested
            return self._contest(bytes(frame.data)) if source == ADDRESS and not self.silent else []
        decoded = self.m.decode(frame)
        if decoded is None:
            return []
        name, values = decoded
        if pgn == PGN_REQUEST:   # to everyone, or to this node
            asked = (frame.arbitration_id >> 8) & 0xFF in (GLOBAL, ADDRESS)
            wanted = values["RequestedPGN"] == PGN_ADDRESS_CLAIMED and asked and not self.silent
            return [self._claim()] if wanted else []
        if name.startswith("Operator") and source != self.operator:
            return []   # the operator's messages only from the operator
        self.heard[name] = (now_ms, values)
        return []

    def _claim(self, source: int = ADDRESS) -> can.Message:
        return self.m.encode("AddressClaimed", NAME, source)

    def _contest(self, their_name: bytes) -> list[can.Message]:
        """Another node claims 0x20: the lower NAME (the 8 bytes as a little-endian number) keeps it."""
        ours = int.from_bytes(self._claim().data, "little")
        if int.from_bytes(their_name, "little") < ours:
            self.silent = True
            return [self._claim(NULL_ADDRESS)]
        return [self._claim()]

    def fresh(self, name: str, now_ms: int) -> dict | None:
        """The last values of `name` while not older than STALE_CYCLES of its cycles."""
        t, values = self.heard.get(name, (None, None))
        if t is None or now_ms - t > STALE_CYCLES * self.m.cycle_ms(name):
            return None
        return values

    def tick(self, now_ms: int) -> list[can.Message]:
        """The frames due at `now_ms`: the address claim first, then every cyclic message on its grid."""
        if self.silent:
            return []
        out = []
        if self.start_ms is None:
            self.start_ms = now_ms
            out.append(self._claim())
        elapsed = now_ms - self.start_ms
        if elapsed % self.m.cycle_ms("AuxValveCommand_0") == 0:
            self._control(now_ms)
            out += [self._command(j) for j in JOINTS]
        if elapsed % self.m.cycle_ms("ControllerStatus") == 0:
            out.append(self._status(now_ms))
        if elapsed % self.m.cycle_ms("DM1") == 0:
            out.append(self._dm1(now_ms))
        return out

    def _control(self, now_ms: int) -> None:
        """Each valve's flow towards its lever (blocked without a sensor), at most a full stroke per RAMP_S."""
        command = self.fresh("OperatorCommand", now_ms)
        levers = self.fresh("OperatorLevers", now_ms)
        manual = command is not None and command["Mode"] == self.m.choice("OperatorCommand", "Mode", "Manual")
        pressed = command is not None and command["DeadMan"] == self.m.choice("OperatorCommand", "DeadMan", "Pressed")
        engaged = manual and pressed and levers is not None
        step = self.m.cycle_ms("AuxValveCommand_0") / 1000 / RAMP_S
        for joint, (lever, sensor, _) in JOINTS.items():
            target = levers[lever] / 100.0 if engaged and self.fresh(sensor, now_ms) is not None else 0.0
            self.flow[joint] += max(-step, min(step, target - self.flow[joint]))
            if abs(self.flow[joint]) < 1e-9:
                self.flow[joint] = 0.0
        if engaged:
            self.mode = "Manual"
        elif any(self.flow.values()) or (manual and not pressed) or self._operator_lost(now_ms):
            self.mode = "Stopping"   # ramping down, the dead-man let go, or the operator lost
        else:
            self.mode = "Off"

    def _command(self, joint: str) -> can.Message:
        flow, n = self.flow[joint], JOINTS[joint][2]
        state = "Extend" if flow > 0 else "Retract" if flow < 0 else "Blocked"
        pct = abs(flow) * 100.0
        return self.m.encode(f"AuxValveCommand_{n}", {
            "PortFlowCommand": pct, "PortFlowCommandExt": pct, "FailSafeMode": self.m.choice(
                f"AuxValveCommand_{n}", "FailSafeMode", "Block"),
            "ValveState": self.m.choice(f"AuxValveCommand_{n}", "ValveState", state)})

    def _operator_lost(self, now_ms: int) -> bool:
        return "OperatorCommand" in self.heard and self.fresh("OperatorCommand", now_ms) is None

    def _status(self, now_ms: int) -> can.Message:
        sensors_lost = any(self.fresh(sensor, now_ms) is None for _, sensor, _ in JOINTS.values())
        return self.m.encode("ControllerStatus", {
            "Mode": self.m.choice("ControllerStatus", "Mode", self.mode),
            "FaultSensorStale": int(sensors_lost and now_ms - self.start_ms > SENSOR_GRACE_MS),
            "FaultOperatorLost": int(self._operator_lost(now_ms))})

    def _dm1(self, now_ms: int) -> can.Message:
        """The active DTC (the lost operator) or none: SPN 0, FMI 0 (J1939-73)."""
        lost = self._operator_lost(now_ms)
        spn = SPN_OPERATOR_INPUT if lost else 0
        return self.m.encode("DM1", {"AmberWarningLamp": int(lost), "SPN_Low": spn & 0xFFFF, "SPN_High": spn >> 16,
                                     "FMI": FMI_ABNORMAL_UPDATE_RATE if lost else 0, "OccurrenceCount": int(lost),
                                     "FlashProtectLamp": 3, "FlashAmberWarningLamp": 3, "FlashRedStopLamp": 3,
                                     "FlashMalfunctionLamp": 3})


def run_realtime(controller: ReferenceController, bus: can.BusABC, duration_s: float) -> None:
    """Every 10 ms on the wall clock: take what arrived, send what is due."""
    start = time.monotonic()
    tick = 0
    while tick * TICK_MS < duration_s * 1000:
        now_ms = tick * TICK_MS
        while (frame := bus.recv(0.0)) is not None:
            _send(bus, controller.receive(frame, now_ms))
        _send(bus, controller.tick(now_ms))
        tick += 1
        time.sleep(max(0.0, start + tick * TICK_MS / 1000 - time.monotonic()))


def _send(bus: can.BusABC, frames: list[can.Message]) -> None:
    for frame in frames:
        bus.send(frame)


class Lockstep:
    """A participant of the rig's clock (dbc/INTERFACE.md, Lockstep): on each Tick take exactly the machine
    frames the others sent last tick, run the tick, acknowledge with the count of machine frames sent. Tick 0
    starts a run: the controller afresh (a power-up), and what the bus held from before the Tick left behind."""

    def __init__(self, machine: Machine, bus: can.BusABC, rig_bus: can.BusABC, rig_dbc: Path,
                 timeout_s: float = 30.0):
        self.machine, self.bus, self.rig_bus, self.timeout_s = machine, bus, rig_bus, timeout_s
        rig = cantools.database.load_file(rig_dbc)
        self.tick_msg = rig.get_message_by_name("Tick")
        self.ack = rig.get_message_by_name("TickAck_Controller")
        self.controller = ReferenceController(machine)
        self.sent_last = 0
        self.early: deque[can.Message] = deque()   # machine frames read while dropping the stale ones

    def run(self) -> int:
        """Serve one run's ticks until the rig stops it (waiting as long as it takes for its first); the ticks
        served."""
        served = 0
        while True:
            tick, machine_frames, at = self._next_tick(None if served == 0 else self.timeout_s)
            if tick == 0:
                self._start_afresh(at)
            now_ms = (tick if tick != STOP_TICK else served) * TICK_MS
            sent = self._take(machine_frames - self.sent_last, now_ms)
            if tick == STOP_TICK:
                return served
            sent += self._send(self.controller.tick(now_ms))
            self.sent_last = sent
            self.rig_bus.send(can.Message(arbitration_id=self.ack.frame_id, is_extended_id=False,
                                          data=self.ack.encode({"TickNumber": tick, "MachineFrames": sent})))
            served += 1

    def _start_afresh(self, tick_at: float) -> None:
        """A new run: a new controller, and of the frames waiting only those the bus got after the Tick (the
        run's own: both buses' receive times are the same clock's)."""
        self.machine.counters.clear()
        self.controller, self.sent_last = ReferenceController(self.machine), 0
        while (frame := self.bus.recv(0.0)) is not None:
            if frame.timestamp >= tick_at:
                self.early.append(frame)

    def _next_tick(self, timeout_s: float | None) -> tuple[int, int, float]:
        """The next Tick's number, machine-frame count and receive time."""
        deadline = time.monotonic() + timeout_s if timeout_s is not None else float("inf")
        while time.monotonic() < deadline:
            frame = self.rig_bus.recv(0.05)
            if frame is not None and not frame.is_extended_id and frame.arbitration_id == self.tick_msg.frame_id:
                values = self.tick_msg.decode(bytes(frame.data))
                return int(values["TickNumber"]), int(values["MachineFrames"]), frame.timestamp
        raise TimeoutError(f"no Tick from the rig clock within {timeout_s:g} s")

    def _take(self, count: int, now_ms: int) -> int:
        """Hand the controller `count` of the rig's machine frames (foreign ones too, uncounted); the frames its
        answers sent."""
        sent, deadline = 0, time.monotonic() + self.timeout_s
        while count > 0:
            frame = self.early.popleft() if self.early else self.bus.recv(0.05)
            if frame is None:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"{count} machine frames missing at {now_ms} ms")
                continue
            count -= self.machine.is_own(frame)
            sent += self._send(self.controller.receive(frame, now_ms))
        return sent

    def _send(self, frames: list[can.Message]) -> int:
        """Send `frames`; how many of them count (the rig's own: not the cannot-claim from 254)."""
        _send(self.bus, frames)
        return sum(self.machine.is_own(f) for f in frames)


def open_bus(spec: str) -> can.BusABC:
    """`interface:channel` (socketcan:vcan0, virtual:name, slcan:/dev/ttyACM0@250000) opened with python-can."""
    interface, _, channel = spec.partition(":")
    channel, _, bitrate = channel.partition("@")
    options = {"bitrate": int(bitrate)} if bitrate else {}
    return can.Bus(interface=interface, channel=channel or None, **options)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bus", required=True, help="machine bus, e.g. socketcan:vcan0")
    p.add_argument("--rig-bus", help="rig bus, for --lockstep, e.g. socketcan:vcan1")
    p.add_argument("--lockstep", action="store_true", help="take part in the rig's lockstep (needs --rig-bus)")
    p.add_argument("--duration", type=float, default=60.0, help="seconds to run on the wall clock")
    p.add_argument("--runs", type=int, help="with --lockstep: serve this many runs, then exit (default: until killed)")
    p.add_argument("--dbc", type=Path, default=DBC_DIR / "crane.dbc")
    p.add_argument("--rig-dbc", type=Path, default=DBC_DIR / "rig.dbc")
    args = p.parse_args(argv)
    if args.lockstep and not args.rig_bus:
        p.error("--lockstep needs --rig-bus")
    with open_bus(args.bus) as bus:
        if not args.lockstep:
            run_realtime(ReferenceController(Machine(args.dbc)), bus, args.duration)
            return 0
        with open_bus(args.rig_bus) as rig_bus:
            participant = Lockstep(Machine(args.dbc), bus, rig_bus, args.rig_dbc)
            runs = 0
            while args.runs is None or runs < args.runs:
                try:
                    participant.run()
                except TimeoutError as exc:   # the rig stopped without its stop tick: wait for the next run
                    print(f"reference controller: {exc}; waiting for the next run", file=sys.stderr)
                runs += 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
