"""The bundled scenarios: the TOML files under `scenarios/`, by name, and the fault suite under `fault_suite/` (a
light module: `cranehil run --help`)."""

from __future__ import annotations

from pathlib import Path

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
SUITE_DIR = Path(__file__).resolve().parent / "fault_suite"


def bundled_scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
