"""What identification measured on the crane, written for the controller's model: the factor between the
natural frequency the FFT of impulse tests found and the data sheet's §2.5 estimate (Münzer), fitted over the
envelope. A JSON file; a bad one is refused naming the file and the key."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from cranehil.config import ConfigError


@dataclass(frozen=True)
class IdentifiedModel:
    frequency_scale: float   # measured / estimated lowest natural frequency, geometric mean over the tests
    tests: int               # how many impulse tests it rests on
    crane: str               # the crane set's name

    def write(self, path: Path) -> None:
        path.write_text(json.dumps(asdict(self), indent=1) + "\n")


def load_identified(path: Path) -> IdentifiedModel:
    try:
        doc = json.loads(path.read_text())
        model = IdentifiedModel(float(doc["frequency_scale"]), int(doc["tests"]), str(doc["crane"]))
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the identified model: {exc.strerror or exc}") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: not an identified model (`cranehil identify --write-model`): {exc!r}") from None
    check_frequency_scale(model.frequency_scale, f"{path}: key 'frequency_scale'")
    return model


FREQUENCY_SCALE_RANGE = (0.2, 5.0)   # measured / estimated natural frequency that a controller may be given


def check_frequency_scale(value: float, where: str) -> None:
    """Refuse a frequency scale that is not a finite number within FREQUENCY_SCALE_RANGE; `where` names it."""
    low, high = FREQUENCY_SCALE_RANGE
    if not (math.isfinite(value) and low <= value <= high):
        raise ConfigError(f"{where} = {value} outside [{low:g}, {high:g}]")
