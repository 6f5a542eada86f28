"""cranehil: hardware-in-the-loop CAN gateway and test rig for electro-hydraulic mobile cranes.

The installed package maps the repository's folders into one namespace:
`cranehil.dbc` (protocol), `cranehil.firmware_sim` (valve emulator),
`cranehil.gateway` (central controller), `cranehil.rig` (plant, scenarios,
recorder), `cranehil.tools` (log tools) and `cranehil.runtime` (buses, nodes,
clocks shared by every node).
"""

__version__ = "0.1.0"
