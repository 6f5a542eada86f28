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

import numpy as np

from cranehil.dbc.codec import Codec
from cranehil.model import analog
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.runtime.node import Node

from .crane_plant import CranePlant
from .physics import wire_lengths
from .sensors import SensorModel

SPOOL_REF_STALE_S = 0.05
ANGLE_SENSORS = (("SlewAngle", "slew", "SlewSensor"), ("ShoulderAngle", "shoulder", "ShoulderSensor"),
                 ("ElbowAngle", "elbow", "ElbowSensor"), ("ExtensionLength", "extension", "LengthSensor"))
PRESSURE_MESSAGES = (("CylinderPressures_Shoulder", "shoulder"), ("CylinderPressures_Elbow", "elbow"),
                     ("CylinderPressures_Extension", "extension"))


class PlantNode(Node):
    period_s = 0.01

    def __init__(self, crane: CraneSpec, codecs: dict[str, Codec], initial: dict[str, float], seed: int,
                 load_kg: float = 0.0):
        super().__init__("Plant", codecs)
        self.crane = crane
        self.plant = CranePlant(crane, load_kg, tick_s=self.period_s)
        self.plant.reset(initial)
        self.rng = np.random.default_rng(seed)
        spec = self.plant.physics.sensors
        self.position_sensors = {
            j: SensorModel(spec.length_noise_m if j == "extension" else spec.angle_noise_rad, spec.offsets[i],
                           0.0 if j == "extension" else spec.angle_resolution_rad)
            for i, j in enumerate(JOINTS)}
        self.pressure_sensor = SensorModel(spec.pressure_noise_pa)
        self.strain_sensor = SensorModel(spec.strain_noise_um_m)
        self.wire_sensor = SensorModel(spec.wire_noise_m)
        self._measured: dict[str, float] = {}
        self._refs = {j: self.subscribe("rig", f"SpoolReference_{crane.joint(j).valve_number}",
                                        stale_after_s=SPOOL_REF_STALE_S) for j in JOINTS}
        sa = codecs["machine"].node_addresses
        for name, joint, sensor in ANGLE_SENSORS:
            self.every("machine", name, self._position_producer(name, joint), source=sa[sensor])
        self.every("machine", "BeamStrain", lambda now: {"BeamStrain": self._strain(), "SensorStatus": 0},
                   source=sa["StrainSensor"])
        for name, joint in PRESSURE_MESSAGES:
            self.every("machine", name, self._pressure_producer(joint), source=sa["PressureSensor"])
        for j in JOINTS:
            self.every("rig", f"ValveInputs_{crane.joint(j).valve_number}", self._inputs_producer(j))
        self.every("rig", "PlantTool", self._tool)
        self.every("rig", "PlantJoints", self._joints)
        self.every("rig", "WireTransducers", self._wires)
        self.every("rig", "PlantHydraulics", self._hydraulics)
        self.every("rig", "PlantDeflection", self._deflection)
        self.every("rig", "PlantEnergy", self._energy)

    # -- physics ----------------------------------------------------------------

    def step(self, now: float) -> None:
        refs = {j: (0.0 if sub.is_stale(now) else sub.values["SpoolReference"]) for j, sub in self._refs.items()}
        self.plant.advance(refs)
        self._measured = {j: self.position_sensors[j].measure(v, self.rng)
                          for j, v in self.plant.joint_sensors().items()}

    def tool_centre(self) -> tuple[float, float]:
        return self.plant.tool_centre()

    # -- sensors ------------------------------------------------------------------

    def _position(self, joint: str) -> float:
        if not self._measured:
            self._measured = {j: self.position_sensors[j].measure(v, self.rng)
                              for j, v in self.plant.joint_sensors().items()}
        return self._measured[joint]

    def _strain(self) -> float:
        return min(max(self.strain_sensor.measure(self.plant.strain(), self.rng), -3000.0), 3000.0)

    def _position_producer(self, name: str, joint: str):
        def produce(now: float) -> dict[str, float]:
            return {name: self._position(joint), "SensorStatus": 0}
        return produce

    def _pressure_producer(self, joint: str):
        hose = self.plant.physics.hose_pa_per_m3s

        def produce(now: float) -> dict[str, float]:
            pa, pb = self.plant.pressures(joint)
            q = self.plant.valve_flow(joint)  # + extend: into A at the valve, out of B
            values = (pa, pb, pa + hose * q, pb - hose * q)
            clipped = [min(max(self.pressure_sensor.measure(v, self.rng), 0.0), 50e6) for v in values]
            return dict(zip(("PistonPressure", "RodPressure", "PistonPressureAtValve", "RodPressureAtValve"),
                            clipped, strict=True))
        return produce

    def _inputs_producer(self, joint: str):
        position_scale = analog.LENGTH if joint == "extension" else analog.ANGLE

        def produce(now: float) -> dict[str, float]:
            if joint == "elbow":
                force = analog.STRAIN.to_volts(self._strain())
            else:
                force = analog.PRESSURE.to_volts(self.pressure_sensor.measure(self.plant.pressures(joint)[0],
                                                                              self.rng))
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
        return {"WireLength1": self.wire_sensor.measure(d1, self.rng),
                "WireLength2": self.wire_sensor.measure(d2, self.rng)}

    def _hydraulics(self, now: float) -> dict[str, float]:
        return {"PumpPressure": min(self.plant.pump_pressure, 50e6),
                "PumpFlowDelivered": min(max(self.plant.pump_flow_delivered, 0.0), 6.5e-4),
                "PumpEnergy": min(self.plant.pump_energy_j, 4294967295.0)}

    def _energy(self, now: float) -> dict[str, float]:
        return {"LoadSensingEnergy": min(self.plant.load_sensing_energy_j, 4294967295.0),
                "ActuatorWork": min(max(self.plant.actuator_energy_j, -2147483648.0), 2147483647.0)}

    def _deflection(self, now: float) -> dict[str, float]:
        return {"ElbowDeflection": self.plant.deflection(),
                "ShoulderDeflection": self.plant.shoulder_deflection(),
                "ElbowTorque": min(max(self.plant.elbow_torque(), -1e6), 1e6)}
