"""The operator: the bundled scenario files (TOML under `scenarios/`, the fault suite under `fault_suite/`; a file is
read by `cranehil.rig.scenario`), the script it plays (`script`: timed, or seeking each leg's end), the node that
plays it to the controller, and the path metrics it judges the run by."""
