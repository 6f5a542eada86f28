"""A folder of the emulated valves' committed parameter sets (`valve-<joint>.json`, what each valve holds in its
EEPROM) and, beside each set a calibration wrote, its record (`valve-<joint>.calibration.json`): which crane file
(by SHA-256), which valve (joint, number, J1939 NAME) and which crane as built (scenario, seed, the as-built
deviations' SHA-256; none: the data sheet's crane) it was made on, and the parameter set version committed.

A scenario that loads a store is checked against the records before it runs: a set made on another crane file
or for another valve is refused (exit 2, the file named); one made on another crane as built (another scenario's
deviations, another seed) is loaded with a warning, since the flow it measured is that crane's; a set without a
record (written by `cranehil param`, or before records) is loaded as it is, and said so.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import cranehil
from cranehil.config import ConfigError
from cranehil.model.crane import JOINTS, CraneSpec

RECORD_FORMAT = 1
RECORD_KEYS = {"joint": (str,), "valve": (int,), "name": (str,), "crane": (str,), "crane_sha256": (str,),
               "scenario": (str, type(None)), "seed": (int,), "as_built_sha256": (str, type(None)), "version": (int,),
               "calibrated_utc": (str,)}


def valve_store_path(store: Path, joint: str) -> Path:
    """Where the valve of `joint` keeps its committed parameter set in a store folder."""
    return store / f"valve-{joint}.json"


def record_path(store: Path, joint: str) -> Path:
    """Where the record of the calibration that wrote the set of `joint` is kept."""
    return store / f"valve-{joint}.calibration.json"


def valve_store_files(store: Path) -> list[Path]:
    """The sets and records in a store, joint by joint."""
    return [p for j in JOINTS for p in (valve_store_path(store, j), record_path(store, j)) if p.exists()]


def crane_sha256(crane: CraneSpec) -> str:
    return hashlib.sha256(crane.text.encode()).hexdigest()


def as_built_sha256(as_built: dict | None) -> str | None:
    """The deviations' fingerprint (None: the data sheet's crane exactly)."""
    return None if as_built is None else hashlib.sha256(json.dumps(as_built, sort_keys=True).encode()).hexdigest()


def write_record(store: Path, joint: str, valve_number: int, name: int, crane: CraneSpec, scenario: str | None,
                 seed: int, as_built: dict | None, version: int) -> Path:
    """Record what the set of `joint` in `store` was calibrated on."""
    record = {"format": RECORD_FORMAT, "joint": joint, "valve": valve_number, "name": f"0x{name:016X}",
              "crane": crane.file_name, "crane_sha256": crane_sha256(crane), "scenario": scenario, "seed": seed,
              "as_built_sha256": as_built_sha256(as_built), "version": version,
              "calibrated_utc": datetime.now(UTC).isoformat(timespec="seconds"), "cranehil": cranehil.__version__}
    path = record_path(store, joint)
    path.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    return path


@dataclass(frozen=True)
class StoredSet:
    joint: str
    path: Path
    record: dict | None
    warning: str = ""

    def describe(self) -> str:
        if self.record is None:
            return f"{self.joint}: {self.path.name} (no calibration record: made by hand or before records)"
        made_on = f"{self.record['scenario']} seed {self.record['seed']}" if self.record["scenario"] else \
            "the data sheet's crane"
        return (f"{self.joint}: {self.path.name}, version {self.record['version']}, calibrated on {made_on} "
                f"({self.record['calibrated_utc']})" + (f"; WARNING: {self.warning}" if self.warning else ""))


def stored_sets(store: Path, valve_numbers: dict[str, int], crane: CraneSpec, scenario: str,
                seed: int, as_built: dict | None) -> list[StoredSet]:
    """The sets a run on `crane` as built (`scenario`, `seed`, `as_built`) loads from `store`, checked against their
    records; ConfigError for a set made on another crane file or for another valve."""
    out = []
    for joint in JOINTS:
        path = valve_store_path(store, joint)
        if not path.exists():
            continue
        record = _record(store, joint)
        out.append(StoredSet(joint, path, record, _check(record, record_path(store, joint), joint,
                                                         valve_numbers[joint], crane, scenario, seed, as_built)
                             if record else ""))
    return out


def _record(store: Path, joint: str) -> dict | None:
    path = record_path(store, joint)
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
        if not isinstance(record, dict) or record.get("format") != RECORD_FORMAT:
            raise ValueError(f"format {record.get('format') if isinstance(record, dict) else None!r}, expected "
                             f"{RECORD_FORMAT}")
        for key, kind in RECORD_KEYS.items():
            if not isinstance(record.get(key), kind):
                raise ValueError(f"key {key!r} missing or not {' or '.join(k.__name__ for k in kind)}")
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: not a calibration record ({exc})") from None
    return record


def _check(record: dict, where: Path, joint: str, valve_number: int, crane: CraneSpec, scenario: str, seed: int,
           as_built: dict | None) -> str:
    """The warning for a set made on another crane as built; ConfigError for another crane file or valve."""
    if record["joint"] != joint or record["valve"] != valve_number:
        raise ConfigError(f"{where}: made for the {record['joint']} valve (number {record['valve']}), not the "
                          f"{joint}'s (number {valve_number}); calibrate this valve")
    if record["crane_sha256"] != crane_sha256(crane):
        raise ConfigError(f"{where}: made on the crane file {record['crane']} (SHA-256 {record['crane_sha256'][:12]}), "
                          f"not this run's {crane.file_name} ({crane_sha256(crane)[:12]}); calibrate on this crane")
    if record["as_built_sha256"] != as_built_sha256(as_built):
        made_on = f"{record['scenario']} seed {record['seed']}" if record["scenario"] else "the data sheet's crane"
        return (f"calibrated on another crane as built ({made_on}; this run: {scenario} seed {seed}): the flow it "
                "measured is that crane's")
    return ""
