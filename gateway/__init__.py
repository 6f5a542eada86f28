"""The central controller (Münzer ch. 1, 5, 6; Bak & Hansen): operator input → joint references.

Plain control laws and state (`modes`, `supervision`, `setpoint`, `manual`, `redundancy`, `flow_sharing`,
`deflection`, `gain_schedule`, `joint_loop`) and the thin adapter `controller_node` that reads
the machine bus and writes valve commands.
"""
