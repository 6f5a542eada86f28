"""The operator: scenarios (TOML under `scenarios/`), the script it plays (`script`: timed, or seeking each leg's
end), the node that plays it to the controller, and the path metrics it judges the run by."""
