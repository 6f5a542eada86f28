"""The rig: everything that stands in for the crane and its operator, records the run, and wires it together.

`scenario` reads a run's file (crane, as built, script, faults, bounds; `reach`
checks its path), which every part uses. The folders follow the data's path:
`operator` (the bundled scenarios, the operator node that plays them to the
controller over the machine bus, path metrics) →
the controller (`gateway/`) → the valves (`firmware_sim/`) → `plant` (the
crane's compiled physics, its node and its sensors, back on both buses);
`recording` listens to both buses and writes MCAP (and is how `tools/` reads a
recording back); `system` wires a scenario's nodes onto the buses, in one
process or one per node (`cranehil up`).
"""
