"""The rig's nodes by name, as `cranehil up` starts them and `cranehil node` serves one (a light module: the
commands' --help lists them without loading the rig)."""

NODE_NAMES = ("Plant", "Valve0", "Valve1", "Valve2", "Valve3", "Controller", "Operator", "Recorder")
