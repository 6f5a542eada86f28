"""Valve-firmware emulator: one node per PVG 32-like smart valve (Münzer ch. 3).

Layers as on the real micro-controller: the high-level programs turn CAN
commands into a spool reference (`factory_program`), `command_watchdog` enforces
the remote-command time-out, and `valve_node` is the thin adapter to the machine
bus and to the rig bus wires (spool and analog inputs).
"""
