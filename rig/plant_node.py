"""The plant on the buses: physical spools in, sensors and truth out.

Rig bus: reads each valve's spool reference (a stale reference is taken as
zero, a dead valve leaves its spool centred), sends each valve its actual spool
position and analog input voltages, the plant truth (joints, tool centre) and
the lab's wire-transducer measurement. Machine bus: emulates the CAN sensors
(joint angles, extension length, strain) with their own source addresses.
"""

from __future__ import annotations

import math

import numpy as np

from cranehil.dbc.codec import Codec
from cranehil.model import analog
from cranehil.model.crane import JOINTS, CraneSpec
from cranehil.runtime.node import Node

from .rigid_plant import PlantState, RigidCrane
from .sensors import SensorModel

WIRE_BASE_M = 10.0  # distance between the two wire transducers on the ground (Münzer app. F)
SPOOL_REF_STALE_S = 0.05


class PlantNode(Node):
    period_s = 0.01

    def __init__(self, crane: CraneSpec, codecs: dict[str, Codec], initial: dict[str, float], seed: int,
                 angle_noise_rad: float = 2e-4, length_noise_m: float = 5e-4):
        super().__init__("Plant", codecs)
        self.crane = crane
        self.model = RigidCrane(crane)
        self.state = PlantState(dict(initial))
        self.rng = np.random.default_rng(seed)
        self.angle_sensor = SensorModel(angle_noise_rad)
        self.length_sensor = SensorModel(length_noise_m)
        self._refs = {j: self.subscribe("rig", f"SpoolReference_{crane.joint(j).valve_number}",
                                        stale_after_s=SPOOL_REF_STALE_S) for j in JOINTS}
        sa = codecs["machine"].node_addresses
        for name, joint, sensor, src in (("SlewAngle", "slew", self.angle_sensor, "SlewSensor"),
                                         ("ShoulderAngle", "shoulder", self.angle_sensor, "ShoulderSensor"),
                                         ("ElbowAngle", "elbow", self.angle_sensor, "ElbowSensor"),
                                         ("ExtensionLength", "extension", self.length_sensor, "LengthSensor")):
            self.every("machine", name, self._sensor_producer(name, joint, sensor), source=sa[src])
        self.every("machine", "BeamStrain", lambda now: {"BeamStrain": 0.0, "SensorStatus": 0},
                   source=sa["StrainSensor"])
        for j in JOINTS:
            self.every("rig", f"ValveInputs_{crane.joint(j).valve_number}", self._inputs_producer(j))
        self.every("rig", "PlantTool", self._tool)
        self.every("rig", "PlantJoints", self._joints)
        self.every("rig", "WireTransducers", self._wires)

    def _sensor_producer(self, name: str, joint: str, sensor: SensorModel):
        def produce(now: float) -> dict[str, float]:
            return {name: sensor.measure(self.state.q[joint], self.rng), "SensorStatus": 0}
        return produce

    def _inputs_producer(self, joint: str):
        scale = analog.LENGTH if joint == "extension" else analog.ANGLE

        def produce(now: float) -> dict[str, float]:
            return {"SpoolPosition": self.state.spool[joint], "AnalogInput1": scale.to_volts(self.state.q[joint]),
                    "AnalogInput2": analog.PRESSURE.to_volts(0.0) if joint != "elbow" else analog.STRAIN.to_volts(0.0)}
        return produce

    def step(self, now: float) -> None:
        refs = {j: (0.0 if sub.is_stale(now) else sub.values["SpoolReference"]) for j, sub in self._refs.items()}
        self.state = self.model.advance(self.state, refs, self.period_s)

    def tool_centre(self) -> tuple[float, float]:
        return self.model.tool_centre(self.state)

    def _tool(self, now: float) -> dict[str, float]:
        x, y = self.tool_centre()
        return {"ToolX": x, "ToolY": y}

    def _joints(self, now: float) -> dict[str, float]:
        q = self.state.q
        return {"SlewAngle": q["slew"], "ShoulderAngle": q["shoulder"], "ElbowAngle": q["elbow"],
                "ExtensionLength": q["extension"]}

    def _wires(self, now: float) -> dict[str, float]:
        x, y = self.tool_centre()
        return {"WireLength1": math.hypot(x, y), "WireLength2": math.hypot(WIRE_BASE_M - x, y)}
