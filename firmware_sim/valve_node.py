"""One smart valve on the buses: the adapter between frames and the firmware's layers.

Machine bus: Auxiliary Valve Commands (factory program) or joint velocity
references (joint velocity program), both with rolling counter and checksum
checked, and gain-scheduled damping (metering and at rest), all taken only
from the controller it serves (another sender's are counted and reported in
DM1); parameter get / set / commit and the service-unlock exchange
(`valve_service`); address claim. It sends Estimated and Measured Flow,
its status, its converted analog inputs and DM1. Rig bus: the spool reference
to the plant's physical spool out, the actual spool position and the two
analog input voltages in. The decisions live in the plain classes it holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cranehil.dbc import dm1
from cranehil.dbc.codec import Codec, Decoded
from cranehil.dbc.errors import ProtocolError
from cranehil.dbc.vocabulary import (
    DampingDirection,
    FailSafeMode,
    Fmi,
    LimitStatus,
    RefMode,
    ValveMode,
    ValveProgram,
    ValveState,
    signal_range,
)
from cranehil.model import analog
from cranehil.model.crane import JointSpec
from cranehil.runtime.diagnostics import Dm1Reporter, network_dtcs
from cranehil.runtime.frame import AnyFrame
from cranehil.runtime.node import Node, Subscription

from .address_claim import AddressClaim
from .command_watchdog import CommandWatchdog
from .damping import DampingGains, DampingUnit
from .deadband import DeadbandCompensator
from .factory_program import FactoryProgram
from .joint_velocity_program import JointVelocityProgram
from .param_store import ParamStore
from .parameters import ValveParameters, factory_defaults, parameter_defs
from .spool_monitor import SpoolMonitor
from .valve_service import ValveService

VALVE_BASE_ADDRESS = 0x80
NULL_ADDRESS = 0xFE
ADDRESS_CLAIMED_PGN = 0xEE00
# J1939 NAME of the emulated valve: function 129, industry group 5 (construction), no manufacturer code.
NAME_FUNCTION, NAME_INDUSTRY_GROUP, NAME_MANUFACTURER = 129, 5, 0x7FF


@dataclass
class ValveSettings:
    number: int
    source_address: int
    store_path: Path | None = None  # where committed parameters persist; None keeps them in RAM only
    seed: int = 0
    identity: int = 0
    program: int | None = None  # the `ValveProgram` as commissioned, when no parameter file says otherwise
    controller_address: int | None = None  # the only sender of its commands (None: the DBC's Controller)


class ValveNode(Node):
    period_s = 0.01

    def __init__(self, joint: JointSpec, settings: ValveSettings, codecs: dict[str, Codec]):
        super().__init__(f"Valve{settings.number}", codecs, settings.source_address)
        n = settings.number
        self.joint = joint
        self.settings = settings
        self.rng = np.random.default_rng([settings.seed, n])
        self._defs = parameter_defs(codecs["machine"], n)
        self._store = ParamStore(settings.store_path) if settings.store_path else None
        machine = codecs["machine"]
        self._controller = settings.controller_address if settings.controller_address is not None \
            else machine.node_addresses["Controller"]
        self._power_up()
        self._estimated_max_pct = tuple(signal_range(machine, f"AuxValveEstimatedFlow_{n}", f"{d}EstimatedFlow").maximum
                                        for d in ("Extend", "Retract"))
        self._measured_max_pct = tuple(signal_range(machine, f"AuxValveMeasuredFlow_{n}", f"{d}MeasuredFlow").maximum
                                       for d in ("Extend", "Retract"))
        self._pressure_range = signal_range(machine, f"AuxValveMeasuredFlow_{n}", "ExtendPortPressure")   # Pa
        self._spool_range = signal_range(machine, f"ValveStatus_{n}", "SpoolPosition")   # fraction of stroke
        self._voltage_ranges = tuple(signal_range(machine, f"ValveAnalogInputs_{n}", f"Input{i}Voltage")
                                     for i in (1, 2))   # V
        inputs = machine.message(f"ValveAnalogInputs_{n}").by_name
        self.position_scale = analog.LENGTH if inputs["Input1Converted"].unit == "m" else analog.ANGLE
        self.force_scale = analog.STRAIN if inputs["Input2Converted"].unit == "um/m" else analog.PRESSURE
        controller = {self._controller}   # commands from anyone else are foreign (but see `_take_commands_from`)
        self._avc = self.subscribe("machine", f"AuxValveCommand_{n}", check_sequence=True, handler=self._on_command,
                                   sources=controller)
        self._jvr = self.subscribe("machine", f"JointVelocityReference_{n}", check_sequence=True,
                                   handler=self._on_command, sources=controller)
        self._commands = (self._avc, self._jvr)
        self.subscribe("machine", f"ValveDamping_{n}", check_sequence=True, handler=self._on_damping,
                       sources=controller)
        self._param = self.subscribe("machine", f"ParamRequest_{n}",
                                     handler=lambda decoded, now: self.service.on_param(decoded, now))
        self.subscribe("machine", f"ServiceUnlockRequest_{n}",
                       handler=lambda decoded, now: self.service.on_unlock(decoded, now))
        self.subscribe("machine", "AddressClaimed", handler=self._on_claim)
        self.subscribe("machine", "Request", handler=self._on_request)
        self._io = self.subscribe("rig", f"ValveInputs_{n}", handler=self._on_inputs)
        self.every("rig", f"SpoolReference_{n}", lambda now: {"SpoolReference": self.spool_reference})
        self.every("machine", f"AuxValveEstimatedFlow_{n}", self._estimated_flow)
        self.every("machine", f"AuxValveMeasuredFlow_{n}", self._measured_flow)
        self.every("machine", f"ValveStatus_{n}", self._status)
        self.every("machine", f"ValveAnalogInputs_{n}", self._analog_inputs)
        self.diagnostics = Dm1Reporter(self, self.dtcs)
        self._started_s = 0.0   # when it powered up: its inputs have a stale time to appear

    def _power_up(self) -> None:
        """The state the valve boots into: the committed parameters (or the defaults), nothing else kept."""
        settings, n = self.settings, self.settings.number
        self.params = ValveParameters(self._defs, factory_defaults(self.joint))
        if settings.program is not None:
            self.params.defaults["ActiveProgram"] = self.params.values["ActiveProgram"] = settings.program
        self.service = ValveService(n, self.params, self._store, self.rng,
                                    respond=lambda name, values: self.send("machine", name, values),
                                    on_applied=self._apply_parameters, on_session=self._take_commands_from)
        self.claim = AddressClaim(settings.source_address, {
            "IdentityNumber": settings.identity, "ManufacturerCode": NAME_MANUFACTURER, "EcuInstance": 0,
            "FunctionInstance": n, "Function": NAME_FUNCTION, "Reserved": 0, "VehicleSystem": 0,
            "VehicleSystemInstance": 0,
            "IndustryGroup": NAME_INDUSTRY_GROUP, "ArbitraryAddressCapable": 0})
        self.damping = DampingUnit(self.period_s)
        self._rest_direction = 1   # the gains' direction at rest: that of the last correction
        self.scheduled_damping: dict[int, DampingGains] = {}
        self.watchdog = CommandWatchdog(self.params.values["CommandTimeout"])
        self.monitor = SpoolMonitor()
        self._apply_parameters()
        self.spool_reference = 0.0
        self.spool_position = 0.0
        self.position: float | None = None
        self.force = 0.0
        self.voltages = (0.0, 0.0)
        self.rate_estimate = 0.0
        self.state = ValveState.Blocked
        self.sequence_fault = False

    def restart(self) -> None:
        """A power cycle: what was in RAM (uncommitted parameters, damping gains, the last commands and their
        counters) is gone; the valve boots with its committed set and claims its address again."""
        super().restart()
        self._power_up()   # the service session is gone with the old service
        self._take_commands_from(None)
        for sub in self.subscriptions():
            sub.values, sub.rx_time, sub.source = None, None, None
            sub.sequences.clear()

    def _take_commands_from(self, tool: int | None) -> None:
        """Commands count from the controller, and from the service `tool` while its session lasts."""
        self._avc.sources = self._jvr.sources = frozenset({self._controller, *(() if tool is None else (tool,))})

    # -- parameters -------------------------------------------------------------

    def _apply_parameters(self) -> None:
        v = self.params.values
        compensator = DeadbandCompensator(self.params.flow_characteristic(), self.joint.rated_flow_m3s,
                                          v["HysteresisBand"])
        self.compensator = compensator
        self._rest_compensator = DeadbandCompensator(compensator.flow, compensator.rated_flow_m3s,
                                                     v["HysteresisBand"])   # its own hysteresis for damping at rest
        self.factory = FactoryProgram(compensator)
        self.joint_program = JointVelocityProgram(self.joint, compensator, v["JointKp"], v["JointKi"])
        self.program = int(v["ActiveProgram"])
        self.watchdog.timeout_s = v["CommandTimeout"]
        self.monitor.tolerance, self.monitor.time_s = v["SpoolMonitorTolerance"], v["SpoolMonitorTime"]
        self._apply_damping()

    def _apply_damping(self) -> None:
        """Run-time (scheduled) damping gains win over the parameter set's."""
        v = self.params.values
        self.damping.extend = (self.scheduled_damping.get(DampingDirection.Extend)
                               or DampingGains(v["DampGainExtend"], v["DampTauExtend"]))
        self.damping.retract = (self.scheduled_damping.get(DampingDirection.Retract)
                                or DampingGains(v["DampGainRetract"], v["DampTauRetract"]))

    def on_rejected(self, sub: Subscription, exc: ProtocolError, msg: AnyFrame) -> None:
        if sub in self._commands:
            self.watchdog.invalid()
            self.sequence_fault = True
        elif sub is self._param:
            self.service.on_rejected(exc, msg)

    def _on_damping(self, decoded: Decoded, now: float) -> None:
        v = decoded.values
        self.scheduled_damping[int(v["Direction"])] = DampingGains(v["DampGain"], v["DampTau"])
        self._apply_damping()  # the programs keep their state: scheduling must not disturb the motion

    # -- address claim ----------------------------------------------------------------

    def _send_claim(self) -> None:
        self.send("machine", "AddressClaimed", self.claim.name_fields,
                  source=self.claim.address if not self.claim.lost else NULL_ADDRESS)
        self.claim.claimed = not self.claim.lost

    def _on_claim(self, decoded: Decoded, now: float) -> None:
        was_lost = self.claim.lost
        if self.claim.contend(decoded.values, decoded.source):
            self._send_claim()
        elif self.claim.lost and not was_lost:
            self._send_claim()  # "cannot claim" from the null address, then silence

    def _on_request(self, decoded: Decoded, now: float) -> None:
        if int(decoded.values["RequestedPGN"]) == ADDRESS_CLAIMED_PGN and decoded.destination in (None, 0xFF,
                                                                                                self.claim.address):
            self._send_claim()

    def send(self, bus: str, name: str, values: dict[str, float], *, source: int | None = None,
             destination: int | None = None) -> bool:
        if self.claim.lost and bus == "machine" and source != NULL_ADDRESS:
            return False  # a node without an address stays off the machine bus (the rig's wiring stays)
        return super().send(bus, name, values, source=source, destination=destination)

    # -- inputs and control -------------------------------------------------------------

    def _on_command(self, decoded: Decoded, now: float) -> None:
        mine = self._jvr if self.program == ValveProgram.JointVelocity else self._avc
        if self.subscription("machine", decoded.name) is mine:
            self.watchdog.valid(now)
            self.sequence_fault = False
            if not self.watchdog.active:
                self.monitor.clear(self.spool_position)

    def _on_inputs(self, decoded: Decoded, now: float) -> None:
        v = decoded.values
        self.spool_position = v["SpoolPosition"]
        self.voltages = (v["AnalogInput1"], v["AnalogInput2"])
        position = self.position_scale.from_volts(v["AnalogInput1"])
        if self.position is not None:
            rate = (position - self.position) / self.period_s
            self.rate_estimate += 0.2 * (rate - self.rate_estimate)
        self.position = position
        self.force = self.force_scale.from_volts(v["AnalogInput2"])

    @property
    def voltages(self) -> tuple[float, float]:
        """The two analog inputs (V) as last received; whether both are plausible is judged as they are set."""
        return self._voltages

    @voltages.setter
    def voltages(self, volts: tuple[float, float]) -> None:
        self._voltages = volts
        self._voltages_plausible = all(analog.AnalogScale.plausible(u) for u in volts)

    @property
    def sensor_fault(self) -> bool:
        return not self._voltages_plausible or self._io.is_stale(self.now)

    def start(self, now: float) -> None:
        self._started_s = now
        self._send_claim()

    def step(self, now: float) -> None:
        commanded = self.watchdog.update(now)
        healthy = self.monitor.update(now, self.spool_reference, self.spool_position)
        needs_position = self.program == ValveProgram.JointVelocity
        if commanded and healthy and not self.claim.lost and not (needs_position and self.sensor_fault):
            if self.program == ValveProgram.JointVelocity:
                cmd = self._jvr.values
                self.state = ValveState.Blocked
                base = self.joint_program.spool_reference(cmd["JointVelocityRef"], self.position, self.period_s,
                                                          hold=int(cmd["RefMode"]) == RefMode.Hold)
            else:
                cmd = self._avc.values
                self.state = int(cmd["ValveState"])
                base = self.factory.spool_reference(cmd["PortFlowCommandExt"], self.state)
            self.spool_reference = min(max(base + self._damping_correction(base), -1.0), 1.0)
        else:
            self.factory.reset()
            self.joint_program.reset()
            self.damping.reset()
            self._rest_compensator.reset()
            failsafe_float = int(self.params.values["FailSafeState"]) == FailSafeMode.Float
            self.state = ValveState.Floating if failsafe_float else ValveState.Blocked
            self.spool_reference = 0.0
        self.diagnostics.update()

    def _damping_correction(self, base: float) -> float:
        """The damping unit's spool correction. Metering, it is added to the spool reference `base`; at rest
        (`base` 0, the spool in its dead-band, the port blocked) it is a flow demand of its own, through a
        dead-band compensator with its own hysteresis, so the valve still meters the small flows that damp the
        structure's ringing after the lever is let go. None with a faulty force input or a floating port;
        gains of zero (the factory default, and what the controller sends while it holds everything) leave the
        spool where the command puts it."""
        if self.sensor_fault or self.state == ValveState.Floating:
            self.damping.reset()
            self._rest_compensator.reset()
            return 0.0
        if base:
            self._rest_compensator.reset()
            return self.damping.output(self.force, 1 if base > 0 else -1)
        demand = self.damping.output(self.force, self._rest_direction)   # fraction of the rated flow
        self._rest_direction = 1 if demand > 0 else -1
        return self._rest_compensator.spool(demand * self._rest_compensator.rated_flow_m3s)

    @property
    def mode(self) -> int:
        """The `ValveMode`."""
        if self.monitor.faulted or self.claim.lost:
            return ValveMode.Fault
        if self.watchdog.active:
            return ValveMode.Operational
        return ValveMode.FailSafe if self.watchdog.tripped else ValveMode.Init

    def dtcs(self) -> list[dm1.Dtc]:
        out = []
        if self.watchdog.tripped:
            out.append(dm1.Dtc(dm1.SPN_COMMAND_TIMEOUT, Fmi.AbnormalUpdateRate, self.watchdog.trips))
        if self.monitor.faulted:
            out.append(dm1.Dtc(dm1.SPN_SPOOL_MONITOR, Fmi.MechanicalNotResponding, self.monitor.occurrences))
        if self.sequence_fault:
            out.append(dm1.Dtc(dm1.SPN_COMMAND_SEQUENCE, Fmi.NetworkDataError, sum(s.rejected for s in self._commands)))
        if self._io.rx_time is not None and self.sensor_fault:
            out.append(dm1.Dtc(dm1.SPN_SENSOR, Fmi.AbnormalUpdateRate if self._io.is_stale(self.now) else Fmi.Erratic))
        elif self._io.rx_time is None and self.now - self._started_s > self._io.stale_after_s:
            out.append(dm1.Dtc(dm1.SPN_SENSOR, Fmi.VoltageBelowNormal))   # never connected: at their pull-down
        if self.service.param_fault:
            out.append(dm1.Dtc(dm1.SPN_PARAMETERS, Fmi.OutOfCalibration))
        if self.foreign_recently(self.now):
            out.append(dm1.Dtc(dm1.SPN_FOREIGN_SENDER, Fmi.NetworkDataError))
        out += network_dtcs(self)
        return out

    # -- outputs ------------------------------------------------------------------

    def _pct(self, flow_m3s: float) -> float:
        return 100.0 * flow_m3s / self.joint.rated_flow_m3s

    def _estimated_flow(self, now: float) -> dict[str, float]:
        pct = self._pct(self.compensator.flow.flow(self.spool_position))
        extend_max, retract_max = self._estimated_max_pct
        return {"ExtendEstimatedFlow": round(min(max(pct, 0.0), extend_max)),
                "RetractEstimatedFlow": round(min(max(-pct, 0.0), retract_max)),
                "ValveState": self.state, "FailSafeMode": int(self.params.values["FailSafeState"]),
                "LimitStatus": LimitStatus.NotLimited}

    def _measured_flow(self, now: float) -> dict[str, float]:
        speed = self.joint.geometry.gain(self.position or 0.0) * self.rate_estimate
        pct = self._pct(speed * self.joint.areas.area(speed))
        pressure = self.force if self.force_scale is analog.PRESSURE else 0.0
        extend_max, retract_max = self._measured_max_pct
        pressure_min, pressure_max = self._pressure_range
        return {"ExtendMeasuredFlow": round(min(max(pct, 0.0), extend_max)),
                "RetractMeasuredFlow": round(min(max(-pct, 0.0), retract_max)),
                "ExtendPortPressure": min(max(pressure, pressure_min), pressure_max), "RetractPortPressure": 0.0,
                "ReturnPortPressure": 0.0, "LimitStatus": LimitStatus.NotLimited}

    def _status(self, now: float) -> dict[str, float]:
        return {
            "SpoolReference": self.spool_reference,
            "SpoolPosition": max(self._spool_range.minimum, min(self._spool_range.maximum, self.spool_position)),
            "Program": self.program, "Mode": self.mode, "FaultCommandTimeout": int(self.watchdog.tripped),
            "FaultSpoolMonitor": int(self.monitor.faulted), "FaultSequence": int(self.sequence_fault),
            "FaultSensor": int(self.sensor_fault), "FaultParameters": int(self.service.param_fault),
            "ServiceUnlocked": int(self.service.access.unlocked), "ParamSetVersion": self.params.version % 256,
        }

    def _analog_inputs(self, now: float) -> dict[str, float] | None:
        if self.position is None or not math.isfinite(self.position):
            return None
        s1, s2 = self.position_scale, self.force_scale
        (lo1, hi1), (lo2, hi2) = self._voltage_ranges
        return {"Input1Converted": min(max(self.position, s1.lo), s1.hi),
                "Input2Converted": min(max(self.force, s2.lo), s2.hi),
                "Input1Voltage": min(max(self.voltages[0], lo1), hi1),
                "Input2Voltage": min(max(self.voltages[1], lo2), hi2)}
