"""The central controller (Münzer ch. 1, 5, 6; Bak & Hansen): operator input → joint references.

Plain control laws and state (`modes`, `supervision`, `setpoint`, `manual`, `redundancy`, `flow_sharing`,
`deflection`, `gain_schedule`, `joint_loop`), and `controller_node`, which reads the machine bus,
supervises the operator, sensors and valves, runs the laws and writes the valve commands, status and DM1.
"""
