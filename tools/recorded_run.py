"""What a rig run recorded about itself: its scenario (attached TOML and the run's --set overrides) on the crane
file it attached and with the deviations its plant was built with (the `as_built` metadata; none in a
recording made before the rig had them), so a re-simulation rebuilds the crane the run had, whatever the
files on disk and the spread's table say now; the valves load the parameter sets the run's valves had
(its `valve-store/` attachments, written to a folder of their own), not what a store holds today."""

from __future__ import annotations

import dataclasses
import json
import tempfile
import tomllib
from pathlib import Path

from mcap.reader import make_reader

from cranehil.model.crane import CraneSpec, crane_from_text, load_crane
from cranehil.rig.plant.as_built import AsBuilt
from cranehil.rig.recording.run_file import STORE_PREFIX
from cranehil.rig.scenario import Scenario, scenario_from_text


def recorded_scenario(path: str | Path) -> Scenario | None:
    """The scenario a rig run recorded, on its attached crane file (the file on disk for an older recording
    without one), if it recorded a scenario."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        run: dict[str, str] = {}
        for record in reader.iter_metadata():
            if record.name == "run":
                run = record.metadata
        overrides = json.loads(run.get("overrides", "[]"))
        built = AsBuilt.from_dict(json.loads(run["as_built"])) if "as_built" in run else AsBuilt()
        attached = {a.name: a.data for a in reader.iter_attachments()}

    def attached_crane(name: str) -> CraneSpec:
        file_name = Path(name).name if name.endswith(".toml") else f"{name}.toml"
        if file_name not in attached:
            return load_crane(name)
        return crane_from_text(attached[file_name].decode(), f"{file_name} (attached to {path})", file_name)

    for name, data in attached.items():
        if name.startswith("scenario-") and name.endswith(".toml"):
            text = data.decode()
            store = _recorded_store(attached) if _names_a_store(text, overrides) else None
            sets = [*overrides, f"valve_store='{store}'"] if store is not None else overrides
            scenario = scenario_from_text(text, f"{name} (attached to {path})", sets, attached_crane)
            return dataclasses.replace(scenario, plant=built)
    return None


def _names_a_store(text: str, overrides: list[str]) -> bool:
    return "valve_store" in tomllib.loads(text) or any(o.partition("=")[0].strip() == "valve_store" for o in overrides)


def _recorded_store(attached: dict[str, bytes]) -> Path:
    """A new folder holding the valves' committed sets as the recording attached them."""
    folder = Path(tempfile.mkdtemp(prefix="cranehil-recorded-valves-"))
    for name, data in attached.items():
        if name.startswith(STORE_PREFIX):
            (folder / name[len(STORE_PREFIX):]).write_bytes(data)
    return folder
