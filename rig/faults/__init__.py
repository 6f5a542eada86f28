"""Fault injection: a scenario's `[[faults]]` applied where a real fault happens, its `[[expect]]` judged.

`spec` reads and checks the faults and expectations of a scenario; `signals`
corrupts what the plant's sensors and analog wires send; `frame_gate` sits
in a node's transceiver (frames dropped, delayed, duplicated, corrupted; the
node silenced, off the bus or restarted); `babbler` is a node that floods an
identifier; `plant_faults` are the hydraulic and mechanical ones (a stuck or
slow spool, pump loss, a burst hose, a dropped load); `install` puts each on
the node it belongs to; `observer` watches the bus and `verdicts` judges
the expectations against what it saw.
"""
