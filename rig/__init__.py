"""The rig: the plant that stands in for the crane, the scenario operator, the MCAP recorder, and running them.

Data path: the operator (`operator_node`) drives the controller over the
machine bus; valves send spool references over the rig bus to the plant
(`plant_node`, physics in `plant/`), whose sensors go back on both buses;
`recorder` writes everything to MCAP (the file's layout in `recording`,
written off the nodes' tick by `recording_process`); `assembly` wires a scenario's nodes and
runs them in one process, `node_process` and `supervisor` one per process
(`cranehil up`).
"""
