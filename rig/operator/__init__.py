"""The operator: scenarios (TOML under `scenarios/`), the node that plays them to the controller, path metrics."""
