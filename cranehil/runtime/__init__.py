"""The one runtime under every node: bus specs, bus ports, the node base class and the clocks."""
