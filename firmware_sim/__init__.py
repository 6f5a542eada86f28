"""Valve-firmware emulator: one node per PVG 32-like smart valve (Münzer ch. 3).

Layers as on the real micro-controller: the high-level programs turn CAN
commands into a spool reference (`factory_program`, `joint_velocity_program`),
`command_watchdog` enforces the remote-command time-out, `damping`,
`spool_monitor`, `parameters` and `service_access` hold the rest, and
`valve_node` wires them to the machine bus and to the rig bus wires (spool and
analog inputs): it decodes, calls them and encodes, with address claim and DM1;
`valve_service` holds its parameter service and unlock exchange.
"""
