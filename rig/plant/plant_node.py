"""The plant on the buses: physical spools in, sensors and truth out.

Rig bus: reads each valve's spool reference (a stale reference is taken as
zero: a dead valve leaves its spool centred), sends each valve its actual
spool position and its two analog input voltages (the joint's position sensor;
the piston-side pressure, or the strain gauge for the elbow), the plant truth
(tool centre, joints, deflections, supply and energy) and the lab's
wire-transducer measurement. Machine bus: emulates the CAN sensors (joint
angles, extension length, strain, cylinder pressures at the cylinder and at
the valve) with their own source addresses. Every sensor has its noise,
calibration offset and resolution from the crane file, all drawn from one
seeded generator.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cranehil.dbc.codec import Codec
from cranehil.dbc.vocabulary import JOINT_PRESSURES, JOINT_SENSORS, SensorStatus, signal_range
from cranehil.model import analog
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.runtime.node import Node

from . import dynamics
from .as_built import AsBuilt
from .crane_plant import CranePlant
from .physics import wire_lengths
from .sensors import Noise, SensorModel

if TYPE_CHECKING:
    from cranehil.rig.faults.plant_faults import PlantFaults

SPOOL_REF_STALE_S = 0.05
PRESSURE_SIGNALS = ("PistonPressure", "RodPressure", "PistonPressureAtValve", "RodPressureAtValve")


class PlantNode(Node):
    period_s = 0.01

    def __init__(self, crane: CraneSpec, codecs: dict[str, Codec], initial: dict[str, float], seed: int,
                 load_kg: float = 0.0, built: AsBuilt | None = None):
        """`crane` is the nominal data sheet; `built` how this crane differs from it (None: not at all)."""
        super().__init__("Plant", codecs)
        built = built or AsBuilt()
        self.crane = built.crane(crane)
        self.plant = CranePlant(self.crane, load_kg, physics=built.physics(self.crane), tick_s=self.period_s)
        self.plant.reset(initial)
        self.noise = Noise(np.random.default_rng(seed))
        spec = self.plant.physics.sensors
        self.position_sensors = {
            j: SensorModel(spec.length_noise_m if j == "extension" else spec.angle_noise_rad,
                           spec.offsets[i] + built.sensors[j].offset,
                           0.0 if j == "extension" else spec.angle_resolution_rad, built.sensors[j].gain)
            for i, j in enumerate(JOINTS)}
        self.pressure_sensor = SensorModel(spec.pressure_noise_pa)
        self.strain_sensor = SensorModel(spec.strain_noise_um_m)
        self.wire_sensor = SensorModel(spec.wire_noise_m)
        self._measured: dict[str, float] = {}
        self.faults: PlantFaults | None = None   # a scenario's stuck or slow spools, pump loss, burst hose, load drop
        self._refs = {j: self.subscribe("rig", f"SpoolReference_{self.crane.joint(j).valve_number}",
                                        stale_after_s=SPOOL_REF_STALE_S) for j in JOINTS}
        machine, rig = codecs["machine"], codecs["rig"]
        self._strain_range = signal_range(machine, "BeamStrain", "BeamStrain")   # µm/m
        self._pump_pressure_max_pa = signal_range(rig, "PlantHydraulics", "PumpPressure").maximum
        self._pump_flow_range = signal_range(rig, "PlantHydraulics", "PumpFlowDelivered")   # m³/s
        self._pump_energy_max_j = signal_range(rig, "PlantHydraulics", "PumpEnergy").maximum
        self._load_sensing_energy_max_j = signal_range(rig, "PlantEnergy", "LoadSensingEnergy").maximum
        self._actuator_work_range = signal_range(rig, "PlantEnergy", "ActuatorWork")   # J
        self._elbow_torque_range = signal_range(rig, "PlantDeflection", "ElbowTorque")   # N m

        def sender(message: str) -> int:
            """The source address of the sensor the DBC has sending `message`."""
            return machine.node_addresses[machine.message(message).senders[0]]

        for joint, name in JOINT_SENSORS.items():
            self.every("machine", name, self._position_producer(name, joint), source=sender(name))
        self.every("machine", "BeamStrain", lambda now: {"BeamStrain": self._strain(), "SensorStatus": SensorStatus.Ok},
                   source=sender("BeamStrain"))
        for joint, name in JOINT_PRESSURES.items():
            self.every("machine", name, self._pressure_producer(name, joint), source=sender(name))
        for j in JOINTS:
            self.every("rig", f"ValveInputs_{self.crane.joint(j).valve_number}", self._inputs_producer(j))
        self.every("rig", "PlantTool", self._tool)
        self.every("rig", "PlantJoints", self._joints)
        self.every("rig", "WireTransducers", self._wires)
        self.every("rig", "PlantHydraulics", self._hydraulics)
        self.every("rig", "PlantDeflection", self._deflection)
        self.every("rig", "PlantEnergy", self._energy)

    # -- physics ----------------------------------------------------------------

    def step(self, now: float) -> None:
        refs = {j: (0.0 if sub.is_stale(now) else sub.values["SpoolReference"]) for j, sub in self._refs.items()}
        if self.faults is not None:
            self.faults.update(self.plant, now)
            refs = self.faults.spool_references(refs, now, self.period_s)
        self.plant.advance(refs)
        self._measured = {j: self.position_sensors[j].measure(v, self.noise)
                          for j, v in self.plant.joint_sensors().items()}

    def tool_centre(self) -> tuple[float, float]:
        return self.plant.tool_centre()

    # -- sensors ------------------------------------------------------------------

    def _position(self, joint: str) -> float:
        if not self._measured:
            self._measured = {j: self.position_sensors[j].measure(v, self.noise)
                              for j, v in self.plant.joint_sensors().items()}
        return self._measured[joint]

    def _strain(self) -> float:
        lo, hi = self._strain_range
        return min(max(self.strain_sensor.measure(self.plant.strain(), self.noise), lo), hi)

    def _position_producer(self, name: str, joint: str):
        def produce(now: float) -> dict[str, float]:
            return {name: self._position(joint), "SensorStatus": SensorStatus.Ok}
        return produce

    def _pressure_producer(self, message: str, joint: str):
        hose = self.plant.physics.hose_pa_per_m3s
        tank = float(self.plant.physics.scalars[dynamics.P_TANK])
        ranges = [signal_range(self.codecs["machine"], message, s) for s in PRESSURE_SIGNALS]   # Pa

        def produce(now: float) -> dict[str, float]:
            pa, pb = self.plant.pressures(joint)
            q = self.plant.valve_flow(joint)  # + extend: into A at the valve, out of B
            burst = self.plant.burst_ports(joint)   # a burst hose's line is open to tank at the valve's end
            values = (pa, pb, tank if burst[0] else pa + hose * q, tank if burst[1] else pb - hose * q)
            clipped = [min(max(self.pressure_sensor.measure(v, self.noise), lo), hi)
                       for v, (lo, hi) in zip(values, ranges, strict=True)]
            return dict(zip(PRESSURE_SIGNALS, clipped, strict=True))
        return produce

    def _inputs_producer(self, joint: str):
        position_scale = analog.LENGTH if joint == "extension" else analog.ANGLE

        def produce(now: float) -> dict[str, float]:
            if joint == "elbow":
                force = analog.STRAIN.to_volts(self._strain())
            else:
                force = analog.PRESSURE.to_volts(self.pressure_sensor.measure(self.plant.pressures(joint)[0],
                                                                              self.noise))
            return {"SpoolPosition": self.plant.spool(joint),
                    "AnalogInput1": position_scale.to_volts(self._position(joint)), "AnalogInput2": force}
        return produce

    # -- truth ---------------------------------------------------------------------

    def _tool(self, now: float) -> dict[str, float]:
        x, y = self.tool_centre()
        return {"ToolX": x, "ToolY": y}

    def _joints(self, now: float) -> dict[str, float]:
        q = self.plant.joint_sensors()
        return {"SlewAngle": q["slew"], "ShoulderAngle": q["shoulder"], "ElbowAngle": q["elbow"],
                "ExtensionLength": q["extension"]}

    def _wires(self, now: float) -> dict[str, float]:
        d1, d2 = wire_lengths(*self.tool_centre(), self.plant.physics.sensors.wire_base_m)
        return {"WireLength1": self.wire_sensor.measure(d1, self.noise),
                "WireLength2": self.wire_sensor.measure(d2, self.noise)}

    def _hydraulics(self, now: float) -> dict[str, float]:
        flow_min, flow_max = self._pump_flow_range
        return {"PumpPressure": min(self.plant.pump_pressure, self._pump_pressure_max_pa),
                "PumpFlowDelivered": min(max(self.plant.pump_flow_delivered, flow_min), flow_max),
                "PumpEnergy": min(self.plant.pump_energy_j, self._pump_energy_max_j)}

    def _energy(self, now: float) -> dict[str, float]:
        work_min, work_max = self._actuator_work_range
        return {"LoadSensingEnergy": min(self.plant.load_sensing_energy_j, self._load_sensing_energy_max_j),
                "ActuatorWork": min(max(self.plant.actuator_energy_j, work_min), work_max)}

    def _deflection(self, now: float) -> dict[str, float]:
        return {"ElbowDeflection": self.plant.deflection(),
                "ShoulderDeflection": self.plant.shoulder_deflection(),
                "ElbowTorque": min(max(self.plant.elbow_torque(), self._elbow_torque_range.minimum),
                                   self._elbow_torque_range.maximum)}
