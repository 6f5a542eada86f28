"""A rig wired together: the buses with their codecs, a scenario's nodes in one process, or one per node under a
supervisor."""
