"""A run's recording file: where it goes (`out/<scenario>-seed<N>.mcap`), the partial file beside it while the
run goes on and what happens to both at the end, and what the file says about its run (metadata: versions, the
git revision, the --set overrides, the crane as built; attachments: the DBCs, the crane and scenario files, the
valves' committed sets)."""

from __future__ import annotations

import json
import os
import platform
import subprocess
from pathlib import Path

import can
import cantools
import mcap

import cranehil
from cranehil.config import ConfigError
from cranehil.dbc import MACHINE_DBC, RIG_DBC
from cranehil.rig.scenario import Scenario
from cranehil.rig.valve_store import valve_store_files
from cranehil.runtime.clock import TICK_S

from .mcap_layout import Attachment
from .recorder import RecorderNode


def git_revision() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent, capture_output=True,
                             text=True, timeout=5, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return out.stdout.strip() or "unknown"


def run_metadata(scenario: Scenario) -> dict[str, str]:
    return {"scenario": scenario.name, "seed": str(scenario.seed), "cranehil": cranehil.__version__,
            "python-can": can.__version__, "cantools": cantools.__version__, "mcap": mcap.__version__,
            "python": platform.python_version(), "git_revision": git_revision(), "tick_s": str(TICK_S),
            "overrides": json.dumps(list(scenario.overrides)),
            "as_built": json.dumps(scenario.plant.as_dict())}   # the truth the valves and controller do not know


STORE_PREFIX = "valve-store/"   # the attachments that hold the valves' committed sets and their records


def attachments(scenario: Scenario) -> list[Attachment]:
    """The protocol, the nominal crane, the scenario and what the valves believe (their committed sets)."""
    stored = [Attachment(f"{STORE_PREFIX}{path.name}", "application/json", path.read_bytes())
              for path in (valve_store_files(scenario.valve_store) if scenario.valve_store else [])]
    return [Attachment("crane.dbc", "text/plain", MACHINE_DBC.read_bytes()),
            Attachment("rig.dbc", "text/plain", RIG_DBC.read_bytes()),
            Attachment(scenario.crane.file_name, "application/toml", scenario.crane.text.encode()),
            Attachment(f"scenario-{scenario.name}.toml", "application/toml", scenario.text.encode()), *stored]


def default_out(scenario: Scenario) -> Path:
    return Path("out") / f"{scenario.name}-seed{scenario.seed}.mcap"


def partial_path(out: Path) -> Path:
    """Where a run records until it has finished: beside `out`, an MCAP name that `cranehil recover` takes."""
    return out.with_name(f"{out.stem}.partial{out.suffix or '.mcap'}")


def refuse_over_partial(out: Path) -> None:
    """Refuse to record at `out` while a run that did not finish has left its partial file there (all that is
    left of that run)."""
    if partial_path(out).exists():
        raise ConfigError(f"{partial_path(out)}: the recording of a run that did not finish; `cranehil recover` "
                          "it (or remove it) before recording there again")


def settle_recording(out: Path, recorder: RecorderNode, finished: bool) -> None:
    """Once the recorder has closed: a finished run's file replaces `out`; a run that did not finish leaves `out`
    as it was and its partial file beside it for `cranehil recover` (none if it recorded nothing)."""
    part = partial_path(out)
    if finished and recorder.error is None:
        os.replace(part, out)
    elif not any(recorder.frames.values()):
        part.unlink(missing_ok=True)
