"""Engineering tools over logs and valves: replay, re-simulation, analysis, calibration (later issues)."""
