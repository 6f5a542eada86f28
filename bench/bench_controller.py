"""The central controller's cost per 20 ms cycle (goal <= 200 µs), coordinated motion with every feature on.

Sensor and operator frames are fed into its inbox (already encoded, as a bus
delivers them); it decodes them, estimates the natural frequency, compensates
the deflection, resolves the motion (minimum-norm strategy, the costliest
after minimum force), shares the flow, closes the joint loops and sends its
commands, status and scheduled damping; the valves' status frames keep its
supervision satisfied. The baseline is a bare node that only
sends the four valve commands.
"""

import time

import can

from cranehil.dbc.codec import bus_codecs
from cranehil.gateway.controller_node import ControllerNode
from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.rig.system.buses import bus_ports
from cranehil.runtime.node import Node

CYCLES = 3000
SENSORS = (("SlewAngle", "SlewSensor", 0.0), ("ShoulderAngle", "ShoulderSensor", 0.5),
           ("ElbowAngle", "ElbowSensor", -0.9), ("ExtensionLength", "LengthSensor", 4.0))


def _frames(codec, k):
    sa = codec.node_addresses
    frames = []
    for name, sensor, value in SENSORS:
        spec = codec.message(name)
        frames.append(can.Message(arbitration_id=codec.arbitration_id(spec, sa[sensor]), is_extended_id=True,
                                  data=codec.encode(name, {name: value, "SensorStatus": 0, "Counter": k % 16})))
    for name, values in (("BeamStrain", {"BeamStrain": 300.0, "SensorStatus": 0}),):
        spec = codec.message(name)
        frames.append(can.Message(arbitration_id=codec.arbitration_id(spec, sa["StrainSensor"]), is_extended_id=True,
                                  data=codec.encode(name, {**values, "Counter": k % 16})))
    op = {"ToolVelocityX": 0.1, "ToolVelocityY": 0.05, "SlewRate": 0.0, "ShoulderThumbwheel": 0, "Mode": 2,
          "DeadMan": 1, "Counter": k % 16}
    settings = {"LoadMass": 200.0, "Strategy": 2, "DeflectionCompensation": 1, "GainScheduling": 1,
                "ValveProgram": 0, "Counter": k % 16}
    for name, values in (("OperatorCommand", op), ("OperatorSettings", settings)):
        spec = codec.message(name)
        frames.append(can.Message(arbitration_id=codec.arbitration_id(spec, sa["Operator"]), is_extended_id=True,
                                  data=codec.encode(name, values)))
    status = {"SpoolReference": 0.0, "SpoolPosition": 0.0, "Program": 0, "Mode": 1, "FaultCommandTimeout": 0,
              "FaultSpoolMonitor": 0, "FaultSequence": 0, "FaultSensor": 0, "FaultParameters": 0,
              "ServiceUnlocked": 0, "ParamSetVersion": 1, "Counter": k % 16}
    for n in range(4 if k % 5 == 0 else 0):   # the valves report healthy, every 100 ms as on the bus
        spec = codec.message(f"ValveStatus_{n}")
        frames.append(can.Message(arbitration_id=codec.arbitration_id(spec, 0x80 + n), is_extended_id=True,
                                  data=codec.encode(spec.name, status)))
    return frames


def main() -> None:
    codecs = bus_codecs()
    crane = load_crane(CRANE_DIR / "hmf680.toml")
    feeds = [_frames(codecs["machine"], k) for k in range(80)]
    ctrl = ControllerNode(crane, codecs)
    bare = Node("Controller", codecs, 0x20)
    for n in range(4):
        bare.every("machine", f"AuxValveCommand_{n}", lambda now: {"PortFlowCommand": 20.0, "ValveState": 1,
                                                                    "FailSafeMode": 0, "PortFlowCommandExt": 20.0})
    results = {}
    for name, node, feed in (("controller", ctrl, True), ("bare", bare, False)):
        with bus_ports("virtual", "virtual", f"bench-{name}") as ports:
            node.attach(ports)
            t0 = time.perf_counter()
            for k in range(CYCLES):
                if feed:
                    node.inboxes["machine"].extend(feeds[k % 80])
                    node.drain("machine")
                node.inboxes["machine"].clear()
                node.tick(k * 0.02)
            results[name] = (time.perf_counter() - t0) / CYCLES * 1e6
    assert ctrl.mode == 2, f"the controller is not in coordinated mode but in mode {ctrl.mode}: the figure is void"
    print(f"controller: {results['controller']:.0f} us per 20 ms cycle (goal <= 200 us), mode {ctrl.mode}, "
          f"f_n {ctrl.natural_frequency_hz:.2f} Hz, deflection {ctrl.theta_d * 1e3:.1f} mrad")
    print(f"baseline, bare node sending the four commands: {results['bare']:.0f} us per cycle; "
          f"controller / baseline {results['controller'] / results['bare']:.1f}x")
