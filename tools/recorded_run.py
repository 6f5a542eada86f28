"""What a rig run recorded about itself: its scenario (attached TOML and the run's --set overrides)."""

from __future__ import annotations

import json
from pathlib import Path

from mcap.reader import make_reader

from cranehil.rig.operator.scenario import Scenario, scenario_from_text


def recorded_scenario(path: str | Path) -> Scenario | None:
    """The scenario a rig run recorded (its attached TOML with the run's --set overrides), if it did."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        overrides: list[str] = []
        for record in reader.iter_metadata():
            if record.name == "run" and "overrides" in record.metadata:
                overrides = json.loads(record.metadata["overrides"])
        for attachment in reader.iter_attachments():
            if attachment.name.startswith("scenario-") and attachment.name.endswith(".toml"):
                return scenario_from_text(attachment.data.decode(), f"{attachment.name} (attached to {path})",
                                          overrides)
    return None
