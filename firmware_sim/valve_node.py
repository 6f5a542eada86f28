"""One smart valve on the buses: the adapter between frames and the firmware's programs.

Machine bus: takes Auxiliary Valve Commands (rolling counter and checksum
checked), sends Estimated Flow, its status, its converted analog inputs, DM1
and its address claim. Rig bus: sends the spool reference to the plant's
physical spool and reads back the actual spool position and the two analog
input voltages. All decisions are in `FactoryProgram` and `CommandWatchdog`.
"""

from __future__ import annotations

from dataclasses import dataclass

from cranehil.dbc import dm1
from cranehil.dbc.codec import Codec, Decoded
from cranehil.dbc.errors import ProtocolError
from cranehil.model.crane import JointSpec
from cranehil.runtime.diagnostics import Dm1Reporter
from cranehil.runtime.node import Node, Subscription

from .command_watchdog import CommandWatchdog
from .factory_program import STATE_BLOCKED, STATE_FLOATING, FactoryProgram

VALVE_BASE_ADDRESS = 0x80
MODE_INIT, MODE_OPERATIONAL, MODE_FAILSAFE = 0, 1, 2
FAILSAFE_BLOCK, FAILSAFE_FLOAT = 0, 1
# J1939 NAME fields of the emulated valve: function 129 (off-vehicle gateway range
# is 128+; here "auxiliary valve control"), industry group 5 (construction).
NAME_FUNCTION, NAME_INDUSTRY_GROUP, NAME_MANUFACTURER = 129, 5, 0x7FF


@dataclass
class ValveSettings:
    number: int
    source_address: int
    command_timeout_s: float = 0.1
    failsafe: int = FAILSAFE_BLOCK
    identity: int = 0


class ValveNode(Node):
    period_s = 0.01

    def __init__(self, joint: JointSpec, settings: ValveSettings, codecs: dict[str, Codec]):
        super().__init__(f"Valve{settings.number}", codecs, settings.source_address)
        self.joint = joint
        self.settings = settings
        self.program = FactoryProgram(joint.flow, joint.rated_flow_m3s)
        self.watchdog = CommandWatchdog(settings.command_timeout_s)
        self.spool_reference = 0.0
        self.spool_position = 0.0
        self.state = STATE_BLOCKED
        self.sequence_fault = False
        n = settings.number
        self._cmd = self.subscribe("machine", f"AuxValveCommand_{n}", check_sequence=True, handler=self._on_command)
        self._io = self.subscribe("rig", f"ValveInputs_{n}", handler=self._on_inputs)
        self.every("rig", f"SpoolReference_{n}", lambda now: {"SpoolReference": self.spool_reference})
        self.every("machine", f"AuxValveEstimatedFlow_{n}", self._estimated_flow)
        self.every("machine", f"ValveStatus_{n}", self._status)
        self.diagnostics = Dm1Reporter(self, self.dtcs)

    def _on_command(self, decoded: Decoded, now: float) -> None:
        self.watchdog.valid(now)
        self.sequence_fault = False

    def on_rejected(self, sub: Subscription, exc: ProtocolError) -> None:
        if sub is self._cmd:
            self.watchdog.invalid()
            self.sequence_fault = True

    def _on_inputs(self, decoded: Decoded, now: float) -> None:
        self.spool_position = decoded.values["SpoolPosition"]

    def start(self, now: float) -> None:
        s = self.settings
        self.send("machine", "AddressClaimed", {
            "IdentityNumber": s.identity, "ManufacturerCode": NAME_MANUFACTURER, "EcuInstance": 0,
            "FunctionInstance": s.number, "Function": NAME_FUNCTION, "VehicleSystem": 0,
            "VehicleSystemInstance": 0, "IndustryGroup": NAME_INDUSTRY_GROUP, "ArbitraryAddressCapable": 0,
        })

    def step(self, now: float) -> None:
        if self.watchdog.update(now):
            cmd = self._cmd.values
            self.state = int(cmd["ValveState"])
            self.spool_reference = self.program.spool_reference(cmd["PortFlowCommandExt"], self.state)
        else:
            self.program.reset()
            self.state = STATE_FLOATING if self.settings.failsafe == FAILSAFE_FLOAT else STATE_BLOCKED
            self.spool_reference = 0.0
        self.diagnostics.update()

    @property
    def mode(self) -> int:
        if self.watchdog.active:
            return MODE_OPERATIONAL
        return MODE_FAILSAFE if self.watchdog.tripped else MODE_INIT

    def dtcs(self) -> list[dm1.Dtc]:
        out = []
        if self.watchdog.tripped:
            out.append(dm1.Dtc(dm1.SPN_COMMAND_TIMEOUT, dm1.FMI_UPDATE_RATE, self.watchdog.trips))
        if self.sequence_fault:
            out.append(dm1.Dtc(dm1.SPN_COMMAND_SEQUENCE, dm1.FMI_NETWORK_DATA, self._cmd.rejected))
        return out

    def _estimated_flow(self, now: float) -> dict[str, float]:
        pct = 100.0 * self.joint.flow.flow(self.spool_position) / self.joint.rated_flow_m3s
        return {
            "ExtendEstimatedFlow": round(max(pct, 0.0)), "RetractEstimatedFlow": round(max(-pct, 0.0)),
            "ValveState": self.state, "FailSafeMode": self.settings.failsafe, "LimitStatus": 0,
        }

    def _status(self, now: float) -> dict[str, float]:
        return {
            "SpoolReference": self.spool_reference, "SpoolPosition": max(-1.2, min(1.2, self.spool_position)),
            "Program": 0, "Mode": self.mode, "FaultCommandTimeout": int(self.watchdog.tripped),
            "FaultSpoolMonitor": 0, "FaultSequence": int(self.sequence_fault),
            "FaultSensor": int(self._io.is_stale(now)),
            "FaultParameters": 0, "ServiceUnlocked": 0, "ParamSetVersion": 0,
        }

