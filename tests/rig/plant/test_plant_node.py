"""The plant on the buses: a crane built with known sensor deviations sends, on each joint's CAN sensor, its gain
times the true joint value (the rig bus's truth channel) plus the crane file's calibration offset and its own."""

import tomllib

import numpy as np
import pytest

from cranehil.dbc.vocabulary import JOINT_SENSORS
from cranehil.model.crane import CRANE_DIR, JOINTS, load_crane
from cranehil.rig.plant.as_built import AsBuilt, SensorDeviation
from cranehil.rig.plant.plant_node import PlantNode
from cranehil.runtime.node import Node
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import CODECS, private_ports

CRANE = load_crane(CRANE_DIR / "hmf680.toml")
# the crane file's calibration offsets of slew, shoulder, elbow (rad) and extension (m), read from the file
FILE_OFFSETS = dict(zip(JOINTS, tomllib.loads((CRANE_DIR / "hmf680.toml").read_text())["sensors"]["angle_offset_rad"],
                        strict=True))
# far beyond the spread (0.5 mrad, 1 mm, 0.3 %), so that either missing shows
DEVIATIONS = {"slew": SensorDeviation(0.010, 1.04), "shoulder": SensorDeviation(-0.008, 0.97),
              "elbow": SensorDeviation(0.012, 1.03), "extension": SensorDeviation(-0.030, 1.02)}
POSE = {"slew": 0.8, "shoulder": 0.5, "elbow": -0.8, "extension": 3.0}   # every joint off zero: the gains show


class Listener(Node):
    """Each joint's CAN sensor reading next to the truth the plant sent in the same tick (the rig bus's joints)."""

    def __init__(self):
        super().__init__("Operator", CODECS)   # a name the lockstep knows
        self.truth: dict[float, dict[str, float]] = {}
        self.pairs: dict[str, list[tuple[float, float]]] = {j: [] for j in JOINTS}
        self.subscribe("rig", "PlantJoints", handler=lambda d, now: self.truth.__setitem__(now, d.values))
        for joint, message in JOINT_SENSORS.items():
            self.subscribe("machine", message, handler=lambda d, now, j=joint, m=message: self.pairs[j].append(
                (d.values[m], now)))

    def readings(self, joint: str) -> tuple[np.ndarray, np.ndarray]:
        """The joint's sensor readings and the true values beside them."""
        signal = JOINT_SENSORS[joint]   # the truth channel names its joints as the sensor messages
        pairs = [(value, self.truth[t][signal]) for value, t in self.pairs[joint] if t in self.truth]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


@pytest.fixture(scope="module")
def listener():
    built = AsBuilt(sensors=DEVIATIONS)
    plant = PlantNode(CRANE, CODECS, POSE, seed=3, built=built)
    node = Listener()
    LocalRunner([plant, node], private_ports(), 0.01, clock_node=Node("RigClock", CODECS)).run_lockstep(2.0)
    return node


@pytest.mark.parametrize("joint", JOINTS)
def test_a_sensors_as_built_offset_and_gain_appear_in_its_frames(listener, joint):
    reading, truth = listener.readings(joint)
    assert len(reading) >= 35   # every 20 ms (the slew's every 50 ms) for 2 s
    assert np.ptp(truth) < 0.01   # the crane holds its pose (the valves are closed)
    dev = DEVIATIONS[joint]
    expected = dev.gain * truth + FILE_OFFSETS[joint] + dev.offset
    # noise 0.2 mrad / 0.5 mm (seeded) averages out; the truth channel resolves 0.1 mrad / 0.2 mm
    assert float(np.mean(reading - expected)) == pytest.approx(0.0, abs=5e-4)
    without_gain, without_offset = truth + FILE_OFFSETS[joint] + dev.offset, dev.gain * truth + FILE_OFFSETS[joint]
    assert abs(float(np.mean(reading - without_gain))) > 5e-3 and abs(float(np.mean(reading - without_offset))) > 5e-3
