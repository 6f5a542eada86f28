"""What a rig run recorded about itself: its scenario (attached TOML and the run's --set overrides) on the crane
file it attached, so a re-simulation rebuilds the crane the run had, whatever the file on disk says now."""

from __future__ import annotations

import json
from pathlib import Path

from mcap.reader import make_reader

from cranehil.model.crane import CraneSpec, crane_from_text, load_crane
from cranehil.rig.operator.scenario import Scenario, scenario_from_text


def recorded_scenario(path: str | Path) -> Scenario | None:
    """The scenario a rig run recorded, on its attached crane file (the file on disk for an older recording
    without one), if it recorded a scenario."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        overrides: list[str] = []
        for record in reader.iter_metadata():
            if record.name == "run" and "overrides" in record.metadata:
                overrides = json.loads(record.metadata["overrides"])
        attached = {a.name: a.data for a in reader.iter_attachments()}

    def attached_crane(name: str) -> CraneSpec:
        file_name = Path(name).name if name.endswith(".toml") else f"{name}.toml"
        if file_name not in attached:
            return load_crane(name)
        return crane_from_text(attached[file_name].decode(), f"{file_name} (attached to {path})", file_name)

    for name, data in attached.items():
        if name.startswith("scenario-") and name.endswith(".toml"):
            return scenario_from_text(data.decode(), f"{name} (attached to {path})", overrides, attached_crane)
    return None
