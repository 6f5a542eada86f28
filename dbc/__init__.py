"""The cranehil protocol: the two DBC files and the code that reads them.

`crane.dbc` is the machine bus (SAE J1939 / ISO 11783 style, 29-bit identifiers,
250 kbit/s): what exists on a real crane. `rig.dbc` is the rig I/O bus (11-bit
identifiers, 1 Mbit/s): the wires only a test rig has, plus the lockstep clock.
The DBC files are the only contract between nodes; `codec` turns frames into
signal values and back, `busload` computes the worst-case bus load and
`reference` renders the protocol reference next to the DBC.
"""

from pathlib import Path

DBC_DIR = Path(__file__).resolve().parent
MACHINE_DBC = DBC_DIR / "crane.dbc"
RIG_DBC = DBC_DIR / "rig.dbc"
