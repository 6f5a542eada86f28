"""A rig wired together: both buses opened by name, a scenario's nodes in one process, or one per node under a
supervisor."""
